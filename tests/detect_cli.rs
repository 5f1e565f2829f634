//! End to end: `matmap detect` and `matmap map --detector --classifier` on the committed TUM
//! fixture with tiny randomly initialised checkpoints (written by the real save functions); the
//! MCN stage gives the same probabilities as `matmap predict` on the same crop; swapped or
//! conflicting inputs give one clear error.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use burn::tensor::Device;
use image::{DynamicImage, ImageBuffer, Luma};
use matmap_data::Material;
use matmap_data::detections::{read_detections, write_detections};
use matmap_data::image_io::{read_depth16, read_rgb, write_png};
use matmap_perception::fixture::TinyCheckpoints;

const FIXTURE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/tum_mini");
const CONFIGS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/configs");

fn checkpoints(root: &Path) -> (PathBuf, PathBuf) {
    let sizes = TinyCheckpoints { input_size: 64, crop_size: 32, conf_threshold: 0.25, max_detections: 8 };
    sizes.write(root, Path::new(CONFIGS), &Device::flex()).unwrap()
}

type Arg<'a> = &'a dyn AsRef<OsStr>;

fn matmap(args: &[Arg]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_matmap")).args(args.iter().map(|a| a.as_ref())).output().unwrap()
}

fn detect(det: &Path, cls: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args: Vec<Arg> =
        vec![&"detect", &"--sequence", &FIXTURE, &"--detector", &det, &"--classifier", &cls, &"--out", &out];
    args.extend(extra.iter().map(|s| s as Arg));
    matmap(&args)
}

fn fixture_stamps(list: &str) -> Vec<(String, String)> {
    std::fs::read_to_string(format!("{FIXTURE}/{list}"))
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| {
            let mut it = l.split_whitespace();
            (it.next().unwrap().to_string(), it.next().unwrap().to_string())
        })
        .collect()
}

#[test]
fn detect_writes_one_line_per_frame_that_predict_and_map_agree_with() {
    let dir = tempfile::tempdir().unwrap();
    let (det, cls) = checkpoints(dir.path());
    let out = dir.path().join("detections.jsonl");
    let o = detect(&det, &cls, &out, &["--conf", "0.0", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!((summary["frames"].as_u64(), summary["detected_frames"].as_u64()), (Some(4), Some(4)));
    assert!(summary["obj_ms"]["mean"].as_f64().unwrap() > 0.0, "{summary}");

    let frames = read_detections(&out).unwrap();
    let rgb = fixture_stamps("rgb.txt");
    assert_eq!(frames.len(), rgb.len());
    for (f, (ts, _)) in frames.iter().zip(&rgb) {
        assert!((f.timestamp - ts.parse::<f64>().unwrap()).abs() < 1e-6);
        assert!(!f.detections.is_empty() && f.detections.len() <= 8);
        for d in &f.detections {
            let [x0, y0, x1, y1] = d.bbox;
            assert!(0.0 <= x0 && x0 < x1 && x1 <= 64.0 && 0.0 <= y0 && y0 < y1 && y1 <= 48.0, "{:?}", d.bbox);
            let p = d.material_probs.as_ref().unwrap();
            assert!((p.iter().sum::<f32>() - 1.0).abs() < 1e-4, "{p:?}");
            assert_eq!(d.material, matmap_data::taxonomy::decide(p, 0.5));
        }
    }

    // The MCN stage is `matmap predict` on the same crop: cut the first box out of frame 0 as
    // FrameCrop does (every pixel the box touches) and compare the probabilities.
    let d = &frames[0].detections[0];
    let image = read_rgb(&Path::new(FIXTURE).join(&rgb[0].1)).unwrap();
    let depth = read_depth16(&Path::new(FIXTURE).join(&fixture_stamps("depth.txt")[0].1)).unwrap();
    let (x0, y0) = (d.bbox[0].floor() as u32, d.bbox[1].floor() as u32);
    let (w, h) = (d.bbox[2].ceil() as u32 - x0, d.bbox[3].ceil() as u32 - y0);
    let crop = image::imageops::crop_imm(&image, x0, y0, w, h).to_image();
    // TUM depth is 5000 units per metre; the checkpoint's Washington-layout depth is millimetres.
    let mm = ImageBuffer::<Luma<u16>, Vec<u16>>::from_fn(w, h, |x, y| {
        Luma([(depth.get_pixel(x0 + x, y0 + y).0[0] as f32 / 5.0).round() as u16])
    });
    let (crop_rgb, crop_depth) = (dir.path().join("crop.png"), dir.path().join("crop_depth.png"));
    write_png(&crop_rgb, &DynamicImage::ImageRgb8(crop)).unwrap();
    write_png(&crop_depth, &DynamicImage::ImageLuma16(mm)).unwrap();
    let o =
        matmap(&[&"predict", &"--json", &"--checkpoint", &cls, &"--rgb", &crop_rgb, &"--depth", &crop_depth]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let predicted: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let p = d.material_probs.as_ref().unwrap();
    for m in Material::CLASSES {
        let q = predicted["probabilities"][m.name()].as_f64().unwrap() as f32;
        assert!(
            (q - p[m.index() as usize]).abs() < 1e-3,
            "{m:?}: predict {q}, detect {}",
            p[m.index() as usize]
        );
    }
    assert_eq!(predicted["material"], d.material.name());
    // The CAFN reads depth: without the depth crop it would classify zeros, so it refuses.
    let o = matmap(&[&"predict", &"--checkpoint", &cls, &"--rgb", &crop_rgb]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && stderr.contains("--depth"), "{stderr}");

    // The file drives the mapper, and so do the checkpoints themselves.
    let by_file: Vec<Arg> = vec![&"--detections", &out];
    let by_checkpoints: Vec<Arg> = vec![&"--detector", &det, &"--classifier", &cls, &"--conf", &"0.0"];
    for (name, args) in [("from_file", by_file), ("from_checkpoints", by_checkpoints)] {
        let map_dir = dir.path().join(name);
        let mut all: Vec<Arg> = vec![&"map", &"--poses", &"groundtruth", &"--json", &"--sequence", &FIXTURE];
        all.extend(args);
        all.extend([&"--out" as Arg, &map_dir]);
        let o = matmap(&all);
        assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stderr));
        let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(j["frames"], 4, "{j}");
        for f in ["map.ply", "objects.json", "trajectory.txt", "profile.json"] {
            assert!(map_dir.join(f).is_file(), "{name}: {f}");
        }
        let obj = j["profile"]["obj"]["mean"].as_f64().unwrap();
        assert_eq!(obj > 0.0, name == "from_checkpoints", "{name}: {j}");
    }

    // `--detections FILE --classifier DIR` keeps the file's boxes and takes the classifier's
    // materials: the same boxes with their materials erased map to the same objects as the
    // detect run's own file.
    let mut erased = frames.clone();
    for d in erased.iter_mut().flat_map(|f| f.detections.iter_mut()) {
        d.material = Material::Rubber;
        d.material_probs = None;
    }
    let erased_file = dir.path().join("erased.jsonl");
    write_detections(&erased_file, &erased).unwrap();
    let map_dir = dir.path().join("reclassified");
    let o = matmap(&[
        &"map",
        &"--poses",
        &"groundtruth",
        &"--json",
        &"--sequence",
        &FIXTURE,
        &"--detections",
        &erased_file,
        &"--classifier",
        &cls,
        &"--out",
        &map_dir,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(j["profile"]["mcn"]["mean"].as_f64().unwrap() > 0.0, "{j}");
    let objects = |d: &Path| -> Vec<(String, String)> {
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("objects.json")).unwrap()).unwrap();
        v.as_array().unwrap().iter().map(|o| (o["class"].to_string(), o["material"].to_string())).collect()
    };
    let reference = objects(&dir.path().join("from_file"));
    assert!(!reference.is_empty());
    assert_eq!(objects(&map_dir), reference);
}

#[test]
fn swapped_checkpoints_and_conflicting_inputs_are_one_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let (det, cls) = checkpoints(dir.path());
    let out = dir.path().join("detections.jsonl");
    let o = detect(&cls, &det, &out, &[]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains(&cls.display().to_string()) && err.contains("material classifier checkpoint"),
        "{err}"
    );
    assert_eq!(err.lines().filter(|l| l.starts_with("error:")).count(), 1, "{err}");
    assert!(!out.exists());
    let o = detect(&det, &det, &out, &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains(&det.display().to_string()) && err.contains("detector"),
        "{err}"
    );
    assert!(!out.exists());

    let map_dir = dir.path().join("map");
    let base: Vec<Arg> = vec![&"map", &"--poses", &"groundtruth", &"--sequence", &FIXTURE];
    let both: Vec<Arg> = vec![&"--detections", &out, &"--detector", &det, &"--classifier", &cls];
    let classifier_only: Vec<Arg> = vec![&"--classifier", &cls];
    for (extra, needle) in
        [(both, "cannot be used with"), (classifier_only, "--detector"), (vec![], "--detections")]
    {
        let mut args = base.clone();
        args.extend(extra);
        args.extend([&"--out" as Arg, &map_dir]);
        let o = matmap(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(needle), "{needle}: {err}");
        assert!(!map_dir.exists());
    }
}
