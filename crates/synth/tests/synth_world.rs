//! End-to-end checks of the synthetic world on tiny renders: every output read back by the
//! crate's readers with the expected counts, labels ⇔ instances ⇔ objects.json, noise-free depth
//! back-projected with the ground-truth pose landing on object surfaces to a millimetre,
//! byte-identical determinism, and the TUM replay of the real fr2_desk ground truth.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use matmap_data::detections::read_detections;
use matmap_data::frame::Camera;
use matmap_data::image_io::{read_depth16, read_gray8, read_mask, read_rgb};
use matmap_data::taxonomy::{Material, MaterialMap};
use matmap_data::trajectory::read_trajectory;
use matmap_data::tum_text::read_list;
use matmap_synth::geometry::V3;
use matmap_synth::materials::TextureLibrary;
use matmap_synth::render::render;
use matmap_synth::sequence::ObjectRecord;
use matmap_synth::{SynthConfig, SynthOptions, synthesize, world};
use nalgebra::Point3;

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The small config, made smaller still: 3 frames, one crop room, two videos.
fn tiny() -> SynthConfig {
    let mut cfg = SynthConfig::load(&workspace().join("configs/synth/small.toml")).unwrap();
    cfg.sequence.duration_s = 0.1;
    cfg.washington.rooms = 1;
    cfg.washington.elevations_deg = vec![30.0, 60.0];
    cfg.washington.width = 96;
    cfg.washington.height = 72;
    cfg.washington.focal_px = 85.5;
    cfg
}

fn opts(out: &Path, seed: u64, parts: [bool; 3]) -> SynthOptions {
    SynthOptions {
        out: out.to_path_buf(),
        seed,
        trajectory: None,
        sequence: parts[0],
        crops: parts[1],
        yolo: parts[2],
        bag: None,
    }
}

fn files(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.insert(p.strip_prefix(dir).unwrap().to_path_buf(), std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

#[test]
fn sequence_reads_back_and_labels_agree_with_instances_and_objects() {
    let cfg = tiny();
    let dir = tempfile::tempdir().unwrap();
    let summary =
        synthesize(&cfg, &opts(dir.path(), 7, [true, false, false]), &matmap_data::progress::NoProgress)
            .unwrap();
    let seq = dir.path().join("sequence");
    let n = summary.sequence.as_ref().unwrap().frames;
    assert_eq!(n, 3);
    let rgb = read_list(&seq.join("rgb.txt")).unwrap();
    let depth = read_list(&seq.join("depth.txt")).unwrap();
    let labels = read_list(&seq.join("labels.txt")).unwrap();
    let instances = read_list(&seq.join("instances.txt")).unwrap();
    assert!([rgb.len(), depth.len(), labels.len(), instances.len()].iter().all(|&k| k == n));
    let gt = read_trajectory(&seq.join("groundtruth.txt")).unwrap();
    assert_eq!(gt.len(), n);
    assert!(((gt[1].timestamp - gt[0].timestamp) - 1.0 / cfg.sequence.fps).abs() < 1e-6);
    assert_eq!(Camera::load(&seq.join("camera.json")).unwrap(), cfg.camera);
    let objects: Vec<ObjectRecord> =
        serde_json::from_str(&std::fs::read_to_string(seq.join("objects.json")).unwrap()).unwrap();
    assert!(objects.len() > cfg.room.objects[0], "{} objects", objects.len());
    let dets = read_detections(&seq.join("detections.jsonl")).unwrap();
    assert_eq!(dets.len(), n);
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(seq.join("synth.json")).unwrap()).unwrap();
    assert_eq!(meta["seed"], 7);
    assert!(meta["textures_used"].as_object().unwrap().len() >= 3);
    let (w, h) = (cfg.camera.width, cfg.camera.height);
    let mut object_pixels = 0;
    for k in 0..n {
        assert_eq!(rgb[k].timestamp, depth[k].timestamp);
        let im = read_rgb(&seq.join(&rgb[k].fields[0])).unwrap();
        let d = read_depth16(&seq.join(&depth[k].fields[0])).unwrap();
        let l = read_gray8(&seq.join(&labels[k].fields[0])).unwrap();
        let ins = read_depth16(&seq.join(&instances[k].fields[0])).unwrap();
        assert_eq!((im.width(), im.height(), d.width(), l.height(), ins.width()), (w, h, w, h, w));
        assert!(
            d.pixels().any(|p| p[0] > 0) && d.pixels().any(|p| p[0] == 0),
            "depth must have returns and holes"
        );
        let mut boxes: BTreeMap<u16, [u32; 4]> = BTreeMap::new();
        for (x, y, p) in ins.enumerate_pixels() {
            let id = p[0];
            let lab = l.get_pixel(x, y)[0];
            if id == 0 {
                assert_eq!(lab, 255, "unlabelled structure at ({x},{y})");
                continue;
            }
            object_pixels += 1;
            let o = objects.iter().find(|o| o.id == id).expect("instance id in objects.json");
            assert_eq!(lab, o.material.index(), "label/instance mismatch at ({x},{y})");
            let b = boxes.entry(id).or_insert([x, y, x + 1, y + 1]);
            *b = [b[0].min(x), b[1].min(y), b[2].max(x + 1), b[3].max(y + 1)];
        }
        // Every ground-truth box is the bounding box of its instance mask, with its class and material.
        assert_eq!(dets[k].timestamp, rgb[k].timestamp);
        for det in &dets[k].detections {
            let (id, b) =
                boxes.iter().find(|(_, b)| det.bbox == b.map(|v| v as f32)).expect("box of some instance");
            let o = objects.iter().find(|o| o.id == *id).unwrap();
            assert_eq!((det.class.as_str(), det.material), (o.class.as_str(), o.material));
            assert!(b[2] > b[0]);
        }
    }
    assert!(object_pixels as f64 > 0.2 * (n as f64 * (w * h) as f64), "camera must look at the objects");
}

#[test]
fn noise_free_depth_back_projects_onto_object_surfaces() {
    let cfg = tiny();
    let dir = tempfile::tempdir().unwrap();
    synthesize(&cfg, &opts(dir.path(), 11, [true, false, false]), &matmap_data::progress::NoProgress)
        .unwrap();
    let seq = dir.path().join("sequence");
    let gt = read_trajectory(&seq.join("groundtruth.txt")).unwrap();
    let objects: Vec<ObjectRecord> =
        serde_json::from_str(&std::fs::read_to_string(seq.join("objects.json")).unwrap()).unwrap();
    let cam = Camera::load(&seq.join("camera.json")).unwrap();
    // The same world, rebuilt from seed and config, rendered without the sensor model.
    let lib = TextureLibrary::load(&cfg);
    let w = world::sequence_world(&cfg, &lib, 11, None).unwrap();
    let mut checked = 0;
    let mut noisy_err = Vec::new();
    let depth_list = read_list(&seq.join("depth.txt")).unwrap();
    for (k, sp) in gt.iter().enumerate() {
        let r = render(&w.scene, &cfg.render, &cam, &sp.world_from_camera, [0, 0, cam.width, cam.height]);
        let measured = read_depth16(&seq.join(&depth_list[k].fields[0])).unwrap();
        for v in 0..cam.height {
            for u in 0..cam.width {
                let px = r.at(u, v);
                if px.instance == 0 || px.depth <= 0.0 {
                    continue;
                }
                let pc = cam.back_project(u as f64, v as f64, px.depth as f64);
                let pw = sp.world_from_camera * Point3::new(pc[0], pc[1], pc[2]);
                let rec = objects.iter().find(|o| o.id == px.instance).unwrap();
                let inside =
                    (0..3).all(|a| pw[a] >= rec.aabb_min[a] - 1e-3 && pw[a] <= rec.aabb_max[a] + 1e-3);
                assert!(inside, "pixel ({u},{v}) lands at {pw} outside {rec:?}");
                let d =
                    w.scene.objects[px.instance as usize - 1].surface_distance(&V3::new(pw.x, pw.y, pw.z));
                assert!(d < 1e-3, "pixel ({u},{v}) is {d} m off the surface of object {}", px.instance);
                checked += 1;
                let m = measured.get_pixel(u, v)[0];
                if m > 0 && px.material != Material::Glass.index() {
                    noisy_err.push((m as f64 / cam.depth_scale - px.depth as f64).abs());
                }
            }
        }
    }
    assert!(checked > 500, "only {checked} object pixels");
    // ground_truth.ply: every object vertex (a 1 cm cell centre) lies on its object's surface
    // (within the cell's half diagonal), carries its material and class, and the room is there
    // as background.
    let gt_cloud = matmap_data::labelled_ply::read(&seq.join("ground_truth.ply")).unwrap();
    let (mut on_objects, mut background) = (0, 0);
    for i in 0..gt_cloud.points.len() {
        let id = gt_cloud.instance[i];
        if id == 0 {
            assert_eq!(gt_cloud.material[i], 255);
            background += 1;
            continue;
        }
        let p = gt_cloud.points[i];
        let o = &w.scene.objects[id as usize - 1];
        let d = o.surface_distance(&V3::new(p[0] as f64, p[1] as f64, p[2] as f64));
        assert!(d <= 0.0087, "vertex {i} is {d} m off object {id}");
        assert_eq!(gt_cloud.material[i], o.material.index());
        assert_eq!(gt_cloud.classes[gt_cloud.class[i] as usize], o.class);
        on_objects += 1;
    }
    assert!(on_objects > 200 && background > 200, "{on_objects} object and {background} room vertices");
    noisy_err.sort_by(f64::total_cmp);
    let median = noisy_err[noisy_err.len() / 2];
    assert!(median > 1e-4 && median < 0.02, "median |measured − true| depth = {median} m");
}

#[test]
fn same_seed_is_byte_identical_and_another_seed_differs() {
    let mut cfg = tiny();
    cfg.washington.frames_per_video = 1;
    cfg.washington.elevations_deg = vec![45.0];
    cfg.yolo.views_per_room = 1;
    let (a, b, c) =
        (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    synthesize(&cfg, &opts(a.path(), 3, [true, true, true]), &matmap_data::progress::NoProgress).unwrap();
    // The second run on one thread: the output must not depend on the thread count or order.
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    pool.install(|| {
        synthesize(&cfg, &opts(b.path(), 3, [true, true, true]), &matmap_data::progress::NoProgress)
    })
    .unwrap();
    let (fa, fb) = (files(a.path()), files(b.path()));
    assert!(fa.len() > 20);
    assert_eq!(fa.keys().collect::<Vec<_>>(), fb.keys().collect::<Vec<_>>());
    for (k, v) in &fa {
        assert!(v == &fb[k], "{} differs between runs", k.display());
    }
    synthesize(&cfg, &opts(c.path(), 4, [true, false, false]), &matmap_data::progress::NoProgress).unwrap();
    let fc = files(c.path());
    let gt = PathBuf::from("sequence/groundtruth.txt");
    assert_ne!(fa[&gt], fc[&gt]);
}

#[test]
fn crop_datasets_have_the_washington_and_minc_layouts() {
    let cfg = tiny();
    let dir = tempfile::tempdir().unwrap();
    let s = synthesize(&cfg, &opts(dir.path(), 5, [false, true, false]), &matmap_data::progress::NoProgress)
        .unwrap();
    let crops = s.crops.unwrap();
    assert!(crops.views > 10 && crops.instances >= 5, "{crops:?}");
    // Washington: complete groups of four files, 16-bit depth in mm, 1-based loc inside the frame.
    let root = dir.path().join("washington");
    let map = MaterialMap::load(&root.join("materials.toml")).unwrap();
    let mut groups = 0;
    let mut instances = std::collections::BTreeSet::new();
    for cat in std::fs::read_dir(root.join("rgbd-dataset")).unwrap() {
        let cat = cat.unwrap().path();
        let cname = cat.file_name().unwrap().to_string_lossy().to_string();
        let material = map.material(&cname).expect("category mapped");
        assert!(cname.starts_with(material.name()));
        for inst in std::fs::read_dir(&cat).unwrap() {
            let inst = inst.unwrap().path();
            instances.insert(inst.file_name().unwrap().to_string_lossy().to_string());
            for f in std::fs::read_dir(&inst).unwrap() {
                let f = f.unwrap().path();
                let name = f.file_name().unwrap().to_string_lossy().to_string();
                let Some(stem) =
                    name.strip_suffix("crop.png").filter(|s| !s.ends_with("depth") && !s.ends_with("mask"))
                else {
                    continue;
                };
                let rgb = read_rgb(&f).unwrap();
                let d = read_depth16(&inst.join(format!("{stem}depthcrop.png"))).unwrap();
                let m = read_mask(&inst.join(format!("{stem}maskcrop.png")), 127).unwrap();
                assert_eq!((rgb.dimensions(), d.dimensions()), (m.dimensions(), m.dimensions()));
                let fg: Vec<u16> = m
                    .enumerate_pixels()
                    .filter(|p| p.2[0] > 0)
                    .map(|(x, y, _)| d.get_pixel(x, y)[0])
                    .collect();
                assert!(fg.len() >= cfg.washington.min_pixels);
                let valid: Vec<u16> = fg.iter().copied().filter(|&z| z > 0).collect();
                assert!(!valid.is_empty() && valid.iter().all(|&z| (400..6000).contains(&z)), "depth in mm");
                let loc = std::fs::read_to_string(inst.join(format!("{stem}loc.txt"))).unwrap();
                let (x, y) = loc.trim().split_once(',').unwrap();
                let (x, y): (u32, u32) = (x.parse().unwrap(), y.parse().unwrap());
                assert!(
                    x >= 1
                        && y >= 1
                        && x - 1 + rgb.width() <= cfg.washington.width
                        && y - 1 + rgb.height() <= cfg.washington.height
                );
                groups += 1;
            }
        }
    }
    assert_eq!(groups, crops.views);
    assert_eq!(instances.len(), crops.instances);
    let trials = std::fs::read_to_string(root.join("testinstance_ids.txt")).unwrap();
    assert_eq!(trials.lines().filter(|l| l.starts_with("******trial")).count(), 10);
    for l in trials.lines().filter(|l| !l.is_empty() && !l.starts_with('*')) {
        assert!(instances.contains(l), "trial names missing instance {l}");
    }
    // MINC: categories = taxonomy names; the splits partition the images, 85:5:10-ish.
    let minc = dir.path().join("minc");
    let cats: Vec<String> =
        std::fs::read_to_string(minc.join("categories.txt")).unwrap().lines().map(String::from).collect();
    assert!(cats.iter().all(|c| c.parse::<Material>().is_ok()) && cats.len() >= 3);
    let total: usize = crops.minc.values().sum();
    assert_eq!(total, crops.views);
    for split in 1..=5 {
        let mut all = Vec::new();
        for part in ["train", "validate", "test"] {
            let text = std::fs::read_to_string(minc.join(format!("labels/{part}{split}.txt"))).unwrap();
            for line in text.lines() {
                let cat = line.split('/').nth(1).unwrap();
                assert!(cats.iter().any(|c| c == cat));
                let img = read_rgb(&minc.join(line)).unwrap();
                assert_eq!(img.dimensions(), (cfg.minc.patch, cfg.minc.patch));
                all.push(line.to_string());
            }
        }
        let n = all.len();
        all.sort();
        all.dedup();
        assert_eq!((all.len(), n), (total, total), "split {split} must partition the patches");
    }
}

#[test]
fn yolo_layout_has_normalised_boxes_and_class_names() {
    let cfg = tiny();
    let dir = tempfile::tempdir().unwrap();
    let s = synthesize(&cfg, &opts(dir.path(), 9, [false, false, true]), &matmap_data::progress::NoProgress)
        .unwrap();
    let y = s.yolo.unwrap();
    let root = dir.path().join("yolo");
    let classes: Vec<String> =
        std::fs::read_to_string(root.join("classes.txt")).unwrap().lines().map(String::from).collect();
    assert_eq!(classes.len(), cfg.classes.len());
    assert!(std::fs::read_to_string(root.join("data.yaml")).unwrap().contains("train: images/train"));
    let mut images = 0;
    let mut boxes = 0;
    for split in ["train", "val"] {
        let Ok(rd) = std::fs::read_dir(root.join("images").join(split)) else { continue };
        for e in rd {
            let p = e.unwrap().path();
            let stem = p.file_stem().unwrap().to_string_lossy().to_string();
            let img = read_rgb(&p).unwrap();
            assert_eq!(img.dimensions(), (cfg.camera.width, cfg.camera.height));
            let text = std::fs::read_to_string(root.join(format!("labels/{split}/{stem}.txt"))).unwrap();
            for line in text.lines() {
                let v: Vec<f64> = line.split(' ').map(|f| f.parse().unwrap()).collect();
                assert_eq!(v.len(), 5);
                assert!(
                    (v[0] as usize) < classes.len()
                        && v[1..].iter().all(|x| (0.0..=1.0).contains(x))
                        && v[3] > 0.0
                );
                boxes += 1;
            }
            images += 1;
        }
    }
    assert_eq!(images, y.train_images + y.val_images);
    assert!(images >= 1 && boxes == y.boxes && boxes > 0);
}

fn evo_dir() -> PathBuf {
    let dir = std::env::var_os("MATMAP_EVO_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace().join(".cache/evo/evo-1.38.1"));
    assert!(
        dir.is_dir(),
        "evo test data not found at {}: run scripts/fetch-evo.sh (or set MATMAP_EVO_DIR)",
        dir.display()
    );
    dir
}

#[test]
fn replays_fr2_desk_and_places_the_scene_where_the_camera_looks() {
    let gt_path = evo_dir().join("test/data/fr2_desk_groundtruth.txt");
    let mut cfg = tiny();
    cfg.sequence.duration_s = 0.2;
    let dir = tempfile::tempdir().unwrap();
    let mut o = opts(dir.path(), 1, [true, false, false]);
    o.trajectory = Some(gt_path.clone());
    let s = synthesize(&cfg, &o, &matmap_data::progress::NoProgress).unwrap();
    assert!(s.path.as_ref().unwrap().kind.starts_with("replay:"));
    let seq = dir.path().join("sequence");
    let out = read_trajectory(&seq.join("groundtruth.txt")).unwrap();
    let src = read_trajectory(&gt_path).unwrap();
    assert_eq!(out.len(), 6);
    assert!(
        (out[0].timestamp - src[0].timestamp).abs() < 1e-6,
        "frames start at the trajectory's first stamp"
    );
    // A rigid re-expression: the camera's motion between frames is the real one.
    let interp = matmap_synth::path::interpolate(&src, &out.iter().map(|p| p.timestamp).collect::<Vec<_>>());
    for k in 1..out.len() {
        let a = (out[k].world_from_camera.inverse() * out[k - 1].world_from_camera).translation.vector;
        let b = (interp[k].world_from_camera.inverse() * interp[k - 1].world_from_camera).translation.vector;
        assert!((a - b).norm() < 1e-6, "relative motion changed at frame {k}");
    }
    let instances = read_list(&seq.join("instances.txt")).unwrap();
    let mut on_objects = 0usize;
    let mut all = 0usize;
    for e in &instances {
        let ins = read_depth16(&seq.join(&e.fields[0])).unwrap();
        on_objects += ins.pixels().filter(|p| p[0] > 0).count();
        all += ins.pixels().count();
    }
    assert!(on_objects as f64 > 0.2 * all as f64, "only {on_objects}/{all} pixels see objects");
}

#[test]
fn bad_inputs_are_errors_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.toml");
    std::fs::write(&p, "name = \"x\"\nbogus = 1\n").unwrap();
    let e = SynthConfig::load(&p).unwrap_err().to_string();
    assert!(e.contains("bad.toml"), "{e}");
    // An overlay of the shipped small world with one bad value.
    let small = workspace().join("configs/synth/small.toml").canonicalize().unwrap();
    std::fs::write(
        &p,
        format!("extends = {:?}\n[trajectory]\nkind = \"drone\"\n", small.display().to_string()),
    )
    .unwrap();
    let e = SynthConfig::load(&p).unwrap_err().to_string();
    assert!(e.contains("bad.toml") && e.contains("drone"), "{e}");
    let mut o = opts(dir.path(), 1, [true, false, false]);
    o.trajectory = Some(dir.path().join("missing_groundtruth.txt"));
    let e = synthesize(&tiny(), &o, &matmap_data::progress::NoProgress).unwrap_err().to_string();
    assert!(e.contains("missing_groundtruth.txt"), "{e}");
    std::fs::write(dir.path().join("one.txt"), "1.0 0 0 0 0 0 0 1\n").unwrap();
    o.trajectory = Some(dir.path().join("one.txt"));
    let e = synthesize(&tiny(), &o, &matmap_data::progress::NoProgress).unwrap_err().to_string();
    assert!(e.contains("one.txt") && e.contains("two poses"), "{e}");
}

#[test]
fn contact_sheet_reads_the_sequence_back() {
    let cfg = tiny();
    let dir = tempfile::tempdir().unwrap();
    synthesize(&cfg, &opts(dir.path(), 2, [true, false, false]), &matmap_data::progress::NoProgress).unwrap();
    let sheet = matmap_synth::contact::contact_sheet(&dir.path().join("sequence"), 2, 64).unwrap();
    assert_eq!(sheet.width(), 3 * 64 + 16);
    assert_eq!(sheet.height(), 2 * (48 + 4) + 4);
}

/// One bag record: op, header fields, data.
type BagRecord = (u8, BTreeMap<String, Vec<u8>>, Vec<u8>);

/// Walks a bag's records.
fn bag_records(bytes: &[u8], mut pos: usize, end: usize) -> Vec<BagRecord> {
    let u32_at = |b: &[u8], p: usize| u32::from_le_bytes(b[p..p + 4].try_into().unwrap()) as usize;
    let mut out = Vec::new();
    while pos < end {
        let hl = u32_at(bytes, pos);
        let header = &bytes[pos + 4..pos + 4 + hl];
        let dl = u32_at(bytes, pos + 4 + hl);
        let data = bytes[pos + 8 + hl..pos + 8 + hl + dl].to_vec();
        let mut fields = BTreeMap::new();
        let mut q = 0;
        while q < header.len() {
            let fl = u32_at(header, q);
            let f = &header[q + 4..q + 4 + fl];
            let eq = f.iter().position(|&c| c == b'=').unwrap();
            fields.insert(String::from_utf8(f[..eq].to_vec()).unwrap(), f[eq + 1..].to_vec());
            q += 4 + fl;
        }
        out.push((fields["op"][0], fields, data));
        pos += 8 + hl + dl;
    }
    out
}

#[test]
fn bag_of_the_sequence_has_indexed_chunks_of_images_and_camera_info() {
    let cfg = tiny();
    let dir = tempfile::tempdir().unwrap();
    let mut o = opts(dir.path(), 6, [true, false, false]);
    o.bag = Some(matmap_synth::rosbag::BagCompression::Lz4);
    let s = synthesize(&cfg, &o, &matmap_data::progress::NoProgress).unwrap();
    assert_eq!(s.bag_frames, Some(3));
    let bytes = std::fs::read(dir.path().join("sequence.bag")).unwrap();
    assert_eq!(&bytes[..13], b"#ROSBAG V2.0\n");
    let head = &bag_records(&bytes, 13, 13 + 4096)[0];
    assert_eq!(head.0, 0x03);
    let index_pos = u64::from_le_bytes(head.1["index_pos"].clone().try_into().unwrap()) as usize;
    let chunk_count = u32::from_le_bytes(head.1["chunk_count"].clone().try_into().unwrap());
    assert_eq!((chunk_count, u32::from_le_bytes(head.1["conn_count"].clone().try_into().unwrap())), (3, 3));
    let body = bag_records(&bytes, 13 + 4096, index_pos);
    let chunks: Vec<_> = body.iter().filter(|r| r.0 == 0x05).collect();
    assert_eq!(chunks.len(), 3);
    assert_eq!(body.iter().filter(|r| r.0 == 0x04).count(), 9);
    let mut messages = 0;
    for c in &chunks {
        assert_eq!(c.1["compression"], b"lz4");
        let mut raw = Vec::new();
        std::io::Read::read_to_end(&mut lz4_flex::frame::FrameDecoder::new(&c.2[..]), &mut raw).unwrap();
        assert_eq!(raw.len(), u32::from_le_bytes(c.1["size"].clone().try_into().unwrap()) as usize);
        let recs = bag_records(&raw, 0, raw.len());
        for r in recs.iter().filter(|r| r.0 == 0x02) {
            // Image: header(seq, stamp, frame_id) then height, width.
            let conn = u32::from_le_bytes(r.1["conn"].clone().try_into().unwrap());
            let fl = u32::from_le_bytes(r.2[12..16].try_into().unwrap()) as usize;
            let (h, w) = (
                u32::from_le_bytes(r.2[16 + fl..20 + fl].try_into().unwrap()),
                u32::from_le_bytes(r.2[20 + fl..24 + fl].try_into().unwrap()),
            );
            assert_eq!((w, h), (cfg.camera.width, cfg.camera.height), "connection {conn}");
            messages += 1;
        }
    }
    assert_eq!(messages, 9);
    let tail = bag_records(&bytes, index_pos, bytes.len());
    assert_eq!(tail.iter().filter(|r| r.0 == 0x07).count(), 3);
    assert_eq!(tail.iter().filter(|r| r.0 == 0x06).count(), 3);
}
