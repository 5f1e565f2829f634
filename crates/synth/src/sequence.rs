//! The synthetic sequence in TUM RGB-D layout (docs/formats.md): `rgb/`, `depth/` (16-bit, ×depth_scale),
//! `rgb.txt`, `depth.txt`, `groundtruth.txt`, `camera.json`, plus the ground truth TUM lacks:
//! `labels/` (8-bit material index, 255 none), `instances/` (16-bit object id, 0 none), `labels.txt`,
//! `instances.txt`, `objects.json` (world-frame bounds), `detections.jsonl` (boxes from the
//! instance masks) and `ground_truth.ply`: every surface the camera saw, from the renderer's
//! noise-free depth, as a labelled cloud in map.ply's layout (one vertex per
//! [`GROUND_TRUTH_CELL`] cell).

use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

use image::{DynamicImage, ImageBuffer, Luma};
use rayon::prelude::*;
use serde::Serialize;

use crate::config::SynthConfig;
use crate::noise::capture_frame;
use crate::render::Rendered;
use crate::scene::Scene;
use crate::world::{SEQUENCE_NOISE, SequenceWorld, stream};
use matmap_data::detections::{Detection, FrameDetections, write_detections};
use matmap_data::error::{DataError, Result};
use matmap_data::frame::Camera;
use matmap_data::fsutil::write_atomic;
use matmap_data::image_io::write_png_nosync as write_png;
use matmap_data::taxonomy::Material;
use matmap_data::trajectory::StampedPose;
use matmap_data::tum_text::write_list;

/// One entry of `objects.json`.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct ObjectRecord {
    pub id: u16,
    pub class: String,
    pub material: Material,
    pub aabb_min: [f64; 3],
    pub aabb_max: [f64; 3],
}

pub fn object_records(scene: &Scene) -> Vec<ObjectRecord> {
    scene
        .objects
        .iter()
        .map(|o| ObjectRecord {
            id: o.id,
            class: o.class.clone(),
            material: o.material,
            aabb_min: o.aabb.min.into(),
            aabb_max: o.aabb.max.into(),
        })
        .collect()
}

/// Ground-truth boxes from an instance mask: per visible object with at least `min_pixels`
/// pixels, `[x_min, y_min, x_max, y_max]` in full-image pixel edges (max exclusive), and the count.
pub fn instance_boxes(r: &Rendered, min_pixels: usize) -> Vec<(u16, [u32; 4], usize)> {
    let mut boxes: std::collections::BTreeMap<u16, ([u32; 4], usize)> = Default::default();
    let [x0, y0, x1, y1] = r.window;
    for y in y0..y1 {
        for x in x0..x1 {
            let id = r.at(x, y).instance;
            if id == 0 {
                continue;
            }
            let e = boxes.entry(id).or_insert(([x, y, x + 1, y + 1], 0));
            e.0 = [e.0[0].min(x), e.0[1].min(y), e.0[2].max(x + 1), e.0[3].max(y + 1)];
            e.1 += 1;
        }
    }
    boxes.into_iter().filter(|(_, (_, n))| *n >= min_pixels).map(|(id, (b, n))| (id, b, n)).collect()
}

/// Cell size (m) of `ground_truth.ply`: a fifth of the evaluation's default 5 cm voxel.
pub const GROUND_TRUTH_CELL: f64 = 0.01;

/// Pixel stride of the ground-truth sampling (at 640×480 and 1-4 m, 2 px is 3-13 mm).
const GROUND_TRUTH_PIXEL_STRIDE: u32 = 2;

/// The exact surface cells seen so far: cell → (instance, material). A cell seen as several
/// surfaces keeps an object over the room, then the lower instance id, so the result does not
/// depend on the order frames arrive in.
#[derive(Default)]
struct SurfaceCells(std::collections::HashMap<[i32; 3], (u16, u8)>);

impl SurfaceCells {
    fn insert(&mut self, key: [i32; 3], label: (u16, u8)) {
        let rank = |l: &(u16, u8)| if l.0 == 0 { u32::MAX } else { l.0 as u32 };
        self.0
            .entry(key)
            .and_modify(|e| {
                if rank(&label) < rank(e) {
                    *e = label
                }
            })
            .or_insert(label);
    }
}

/// The noise-free surface samples of one rendered frame within the sensor's range.
fn surface_samples(
    r: &Rendered,
    cam: &Camera,
    pose: &nalgebra::Isometry3<f64>,
    range: (f64, f64),
) -> Vec<([i32; 3], (u16, u8))> {
    let mut out = Vec::new();
    for v in (0..cam.height).step_by(GROUND_TRUTH_PIXEL_STRIDE as usize) {
        for u in (0..cam.width).step_by(GROUND_TRUTH_PIXEL_STRIDE as usize) {
            let p = r.at(u, v);
            let z = p.depth as f64;
            if !(z >= range.0 && z <= range.1) {
                continue;
            }
            let c = cam.back_project(u as f64, v as f64, z);
            let w = pose * nalgebra::Point3::new(c[0], c[1], c[2]);
            let key = [w.x, w.y, w.z].map(|x| (x / GROUND_TRUTH_CELL).floor() as i32);
            let material = if p.instance == 0 { Material::Unlabeled.index() } else { p.material };
            out.push((key, (p.instance, material)));
        }
    }
    out
}

/// Writes the surface cells as a labelled cloud (cell centres, sorted by cell).
fn write_ground_truth_ply(path: &Path, cells: SurfaceCells, scene: &Scene) -> Result<()> {
    let mut classes: Vec<String> = vec!["none".into()];
    for o in &scene.objects {
        if !classes.contains(&o.class) {
            classes.push(o.class.clone());
        }
    }
    let mut cells: Vec<([i32; 3], (u16, u8))> = cells.0.into_iter().collect();
    cells.sort_unstable_by_key(|c| c.0);
    let points: Vec<[f32; 3]> =
        cells.iter().map(|(k, _)| k.map(|i| ((i as f64 + 0.5) * GROUND_TRUTH_CELL) as f32)).collect();
    let colours = vec![[128u8, 128, 128]; cells.len()];
    let material: Vec<u8> = cells.iter().map(|c| c.1.1).collect();
    let instance: Vec<i32> = cells.iter().map(|c| c.1.0 as i32).collect();
    let class: Vec<u16> = cells
        .iter()
        .map(|c| match c.1.0 {
            0 => 0,
            id => classes.iter().position(|n| *n == scene.objects[id as usize - 1].class).unwrap_or(0) as u16,
        })
        .collect();
    matmap_data::labelled_ply::write(
        path,
        &matmap_data::labelled_ply::LabelledView {
            points: &points,
            colours: &colours,
            material: &material,
            instance: &instance,
            class: &class,
            classes: &classes,
            confidence: &vec![1.0; cells.len()],
            top: &[],
        },
    )
}

/// `{:.6}` timestamp, as TUM names its files.
pub fn stamp(t: f64) -> String {
    format!("{t:.6}")
}

/// Figures of a written sequence.
#[derive(Debug, Clone, Serialize)]
pub struct SequenceStats {
    pub frames: usize,
    pub objects: usize,
    pub detections: usize,
    /// Wall-clock seconds spent rendering, measuring and writing the frames.
    #[serde(skip)]
    pub wall_s: f64,
}

/// Depth in metres → 16-bit image at `scale` units per metre (0 stays 0; clamps at 65535).
pub fn depth_image(depth: &[f32], w: u32, h: u32, scale: f64) -> ImageBuffer<Luma<u16>, Vec<u16>> {
    let data = depth
        .iter()
        .map(|&z| if z > 0.0 { (z as f64 * scale).round().min(65535.0) as u16 } else { 0 })
        .collect();
    ImageBuffer::from_raw(w, h, data).expect("buffer size matches")
}

/// Renders and writes the sequence into `dir`. `progress(done, total)` is called after each frame.
pub fn write_sequence(
    cfg: &SynthConfig,
    world: &SequenceWorld,
    dir: &Path,
    seed: u64,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<SequenceStats> {
    let started = std::time::Instant::now();
    let cam: Camera = cfg.camera;
    for sub in ["rgb", "depth", "labels", "instances"] {
        std::fs::create_dir_all(dir.join(sub)).map_err(|e| DataError::io(dir.join(sub), e))?;
    }
    let noise_seed = {
        use rand::RngExt;
        stream(seed, SEQUENCE_NOISE).random::<u64>()
    };
    let scene = &world.scene;
    let done = AtomicUsize::new(0);
    let total = world.poses.len();
    let surfaces = std::sync::Mutex::new(SurfaceCells::default());
    let range = (cfg.sensor.min_range_m, cfg.sensor.max_range_m);
    let frames: Vec<FrameDetections> = world
        .poses
        .par_iter()
        .enumerate()
        .map(|(k, sp)| {
            let (r, m) = capture_frame(
                cfg,
                scene,
                &sp.world_from_camera,
                noise_seed ^ (k as u64).wrapping_mul(0xD6E8_FEB8_6659_FD93),
            );
            let samples = surface_samples(&r, &cam, &sp.world_from_camera, range);
            {
                let mut cells = surfaces.lock().expect("no panic while holding the lock");
                for (key, label) in samples {
                    cells.insert(key, label);
                }
            }
            let ts = stamp(sp.timestamp);
            write_png(&dir.join(format!("rgb/{ts}.png")), &DynamicImage::ImageRgb8(m.rgb))?;
            let d = depth_image(&m.depth, cam.width, cam.height, cam.depth_scale);
            write_png(&dir.join(format!("depth/{ts}.png")), &DynamicImage::ImageLuma16(d))?;
            let labels: Vec<u8> = r.pixels.iter().map(|p| p.material).collect();
            let lab = ImageBuffer::<Luma<u8>, _>::from_raw(cam.width, cam.height, labels).expect("size");
            write_png(&dir.join(format!("labels/{ts}.png")), &DynamicImage::ImageLuma8(lab))?;
            let inst: Vec<u16> = r.pixels.iter().map(|p| p.instance).collect();
            let ins = ImageBuffer::<Luma<u16>, _>::from_raw(cam.width, cam.height, inst).expect("size");
            write_png(&dir.join(format!("instances/{ts}.png")), &DynamicImage::ImageLuma16(ins))?;
            let detections = instance_boxes(&r, cfg.yolo.min_pixels)
                .into_iter()
                .map(|(id, b, _)| {
                    let o = &scene.objects[id as usize - 1];
                    Detection {
                        bbox: [b[0] as f32, b[1] as f32, b[2] as f32, b[3] as f32],
                        class: o.class.clone(),
                        score: 1.0,
                        material: o.material,
                        material_probs: None,
                    }
                })
                .collect();
            progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
            Ok(FrameDetections { timestamp: sp.timestamp, detections })
        })
        .collect::<Result<_>>()?;
    let header = |what: &str| [what.to_string(), "file: 'matmap synth'".into(), "timestamp filename".into()];
    for (list, sub, what) in [
        ("rgb.txt", "rgb", "color images"),
        ("depth.txt", "depth", "depth maps"),
        ("labels.txt", "labels", "material labels (8-bit index, 255 = none)"),
        ("instances.txt", "instances", "object instances (16-bit id, 0 = none)"),
    ] {
        let h = header(what);
        let hr: Vec<&str> = h.iter().map(String::as_str).collect();
        let rows = world.poses.iter().map(|p| (p.timestamp, format!("{sub}/{}.png", stamp(p.timestamp))));
        write_list(&dir.join(list), &hr, rows)?;
    }
    write_groundtruth(&dir.join("groundtruth.txt"), &world.poses)?;
    let cam_json = serde_json::to_string_pretty(&cam).map_err(|e| DataError::parse(dir, e.to_string()))?;
    write_atomic(&dir.join("camera.json"), cam_json.as_bytes())?;
    let objects = object_records(scene);
    let obj_json =
        serde_json::to_string_pretty(&objects).map_err(|e| DataError::parse(dir, e.to_string()))?;
    write_atomic(&dir.join("objects.json"), obj_json.as_bytes())?;
    write_detections(&dir.join("detections.jsonl"), &frames)?;
    let cells = surfaces.into_inner().expect("no panic while holding the lock");
    write_ground_truth_ply(&dir.join("ground_truth.ply"), cells, scene)?;
    Ok(SequenceStats {
        frames: frames.len(),
        objects: objects.len(),
        detections: frames.iter().map(|f| f.detections.len()).sum(),
        wall_s: started.elapsed().as_secs_f64(),
    })
}

/// `groundtruth.txt` with TUM's three header lines.
pub fn write_groundtruth(path: &Path, poses: &[StampedPose]) -> Result<()> {
    let rows = poses.iter().map(|p| {
        let t = p.world_from_camera.translation.vector;
        let q = p.world_from_camera.rotation.quaternion();
        (p.timestamp, format!("{:.9} {:.9} {:.9} {:.9} {:.9} {:.9} {:.9}", t.x, t.y, t.z, q.i, q.j, q.k, q.w))
    });
    write_list(
        path,
        &["ground truth trajectory", "file: 'matmap synth'", "timestamp tx ty tz qx qy qz qw"],
        rows,
    )
}
