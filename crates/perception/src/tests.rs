use std::path::{Path, PathBuf};

use burn::tensor::Device;
use image::{Rgb, RgbImage};
use matmap_data::crops::FrameCrop;
use matmap_data::{Camera, Material, RgbdFrame, RgbdSource};

use super::fixture::TinyCheckpoints;
use super::*;

fn configs() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs")
}

fn tiny(root: &Path) -> (PathBuf, PathBuf) {
    let sizes = TinyCheckpoints { input_size: 64, crop_size: 32, conf_threshold: 0.25, max_detections: 6 };
    sizes.write(root, &configs(), &Device::flex()).unwrap()
}

fn camera() -> Camera {
    Camera { fx: 70.0, fy: 70.0, cx: 39.5, cy: 29.5, width: 80, height: 60, depth_scale: 5000.0 }
}

fn frame(t: f64) -> RgbdFrame {
    RgbdFrame {
        timestamp: t,
        depth_timestamp: t,
        rgb: RgbImage::from_fn(80, 60, |x, y| Rgb([(x * 3) as u8, (y * 4) as u8, ((x ^ y) * 5) as u8])),
        // A slanted plane 1–2 m away with a hole of missing depth.
        depth: (0..80 * 60).map(|i| if (i % 80) < 6 { 0.0 } else { 1.0 + (i / 80) as f32 / 60.0 }).collect(),
    }
}

fn open(det: &Path, cls: &Path, conf: Option<f32>) -> Result<CheckpointDetections> {
    CheckpointDetections::open(det, cls, &DetectorOptions { conf_threshold: conf }, camera(), &Device::flex())
}

#[test]
fn boxes_are_in_the_frame_and_materials_follow_the_other_rule() {
    let dir = tempfile::tempdir().unwrap();
    let (det, cls) = tiny(dir.path());
    let provider = open(&det, &cls, Some(0.0)).unwrap();
    let f = frame(1.5);
    let r = provider.detect_frame(&f).unwrap();
    assert!(!r.detections.is_empty() && r.detections.len() <= 6, "{}", r.detections.len());
    assert!(r.obj_ms > 0.0 && r.mcn_ms > 0.0, "{} {}", r.obj_ms, r.mcn_ms);
    let classes = &provider.detector().meta().classes;
    for d in &r.detections {
        let [x0, y0, x1, y1] = d.bbox;
        assert!(0.0 <= x0 && x0 < x1 && x1 <= 80.0 && 0.0 <= y0 && y0 < y1 && y1 <= 60.0, "{:?}", d.bbox);
        assert!(classes.contains(&d.class), "{}", d.class);
        assert!((0.0..=1.0).contains(&d.score));
        let p = d.material_probs.as_ref().unwrap();
        assert_eq!(p.len(), 11);
        assert!(p.iter().all(|v| (0.0..=1.0).contains(v)));
        assert!((p.iter().sum::<f32>() - 1.0).abs() < 1e-4, "{p:?}");
        assert_eq!(p[Material::Other.index() as usize], 0.0);
        assert_eq!(d.material, matmap_data::taxonomy::decide(p, 0.5), "{p:?}");
    }
    // A higher threshold keeps a subset: every score above it.
    let strict = open(&det, &cls, Some(0.6)).unwrap().detect_frame(&f).unwrap();
    assert!(strict.detections.iter().all(|d| d.score > 0.6));
}

#[test]
fn one_batched_forward_equals_one_forward_per_crop() {
    let dir = tempfile::tempdir().unwrap();
    let (_, cls) = tiny(dir.path());
    let device = Device::flex();
    let classifier = MaterialClassifier::open(&cls, &device).unwrap();
    let f = frame(0.0);
    let crops: Vec<FrameCrop> = [[2.0, 3.0, 30.0, 40.0], [40.5, 10.2, 79.0, 59.0], [10.0, 10.0, 22.0, 18.0]]
        .iter()
        .map(|b| FrameCrop::cut(&f, &camera(), *b).unwrap())
        .collect();
    let origin = Path::new("frame 0");
    let batched = classifier.classify(&crops, origin, &device).unwrap();
    assert_eq!(batched.len(), 3);
    for (crop, b) in crops.iter().zip(&batched) {
        let single = classifier.classify(std::slice::from_ref(crop), origin, &device).unwrap();
        for (x, y) in single[0].probs.iter().zip(&b.probs) {
            assert!((x - y).abs() < 1e-5, "{:?} vs {:?}", single[0].probs, b.probs);
        }
    }
    // Different crops give different distributions (the crops really reach the network).
    assert_ne!(batched[0].probs, batched[1].probs);
    assert!(classifier.classify(&[], origin, &device).unwrap().is_empty());
}

#[test]
fn swapped_or_missing_checkpoints_are_one_error_naming_the_folder() {
    let dir = tempfile::tempdir().unwrap();
    let (det, cls) = tiny(dir.path());
    let err = open(&cls, &det, None).err().unwrap().to_string();
    assert!(
        err.contains(&cls.display().to_string()) && err.contains("material classifier checkpoint"),
        "{err}"
    );
    let device = Device::flex();
    let err = MaterialClassifier::open(&det, &device).err().unwrap().to_string();
    assert!(err.contains(&det.display().to_string()) && err.contains("detector"), "{err}");
    let missing = dir.path().join("nowhere");
    let err = open(&det, &missing, None).err().unwrap().to_string();
    assert!(err.contains("nowhere") && err.contains("not a folder"), "{err}");
    let err = open(&det, &cls, Some(1.5)).err().unwrap().to_string();
    assert!(err.contains("conf_threshold"), "{err}");
    // A classifier whose model.json lost its training preprocessing cannot be used.
    let meta = cls.join("model.json");
    let text = std::fs::read_to_string(&meta).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["training"] = serde_json::json!({});
    std::fs::write(&meta, v.to_string()).unwrap();
    let err = MaterialClassifier::open(&cls, &device).err().unwrap().to_string();
    assert!(err.contains("model.json") && err.contains("training.crops"), "{err}");
}

struct Frames(Vec<RgbdFrame>);

impl RgbdSource for Frames {
    fn camera(&self) -> Camera {
        camera()
    }
    fn len_hint(&self) -> Option<usize> {
        Some(self.0.len())
    }
    fn next_frame(&mut self) -> Option<matmap_data::Result<RgbdFrame>> {
        (!self.0.is_empty()).then(|| Ok(self.0.remove(0)))
    }
}

#[test]
fn run_detection_writes_a_line_per_detected_frame() {
    let dir = tempfile::tempdir().unwrap();
    let (det, cls) = tiny(dir.path());
    let mut provider = open(&det, &cls, Some(0.0)).unwrap();
    let mut source = Frames((0..5).map(|i| frame(10.0 + i as f64)).collect());
    let mut calls = Vec::new();
    let run = run_detection(&mut source, &mut provider, 2, |i, n| calls.push((i, n))).unwrap();
    assert_eq!(run.frames_read, 5);
    let stamps: Vec<f64> = run.frames.iter().map(|f| f.timestamp).collect();
    assert_eq!(stamps, [10.0, 12.0, 14.0]);
    assert_eq!(run.profile.keyframes, 3);
    assert!(run.profile.obj.mean > 0.0 && run.profile.mcn.mean > 0.0);
    assert_eq!(calls.last(), Some(&(5, Some(5))));
    assert!(run_detection(&mut Frames(vec![]), &mut provider, 0, |_, _| ()).is_err());
    let err = run_detection(&mut Frames(vec![]), &mut provider, 1, |_, _| ()).err().unwrap().to_string();
    assert!(err.contains("no frames"), "{err}");
}
