//! TUM folder reader and writer on tiny folders built here: association quirks, depth scale,
//! camera sources, and the errors bad input must give (missing file, size mismatch, 8-bit depth,
//! no camera).

use std::path::Path;

use image::{DynamicImage, GrayImage, Luma, Rgb, RgbImage};
use matmap_data::image_io::{Depth16, write_png};
use matmap_data::inspect::{DatasetFormat, inspect};
use matmap_data::trajectory::StampedPose;
use matmap_data::tum::{CameraSource, DepthFactor, TumIndex, TumOptions, TumSequence, TumWriter};
use matmap_data::{Camera, RgbdFrame, RgbdSource};
use nalgebra::Isometry3;

const W: u32 = 8;
const H: u32 = 6;

fn camera() -> Camera {
    Camera { fx: 10.0, fy: 10.0, cx: 3.5, cy: 2.5, width: W, height: H, depth_scale: 5000.0 }
}

fn rgb(k: u8) -> RgbImage {
    RgbImage::from_fn(W, H, |x, y| Rgb([x as u8 * 30, y as u8 * 40, k]))
}

/// Raw depth: 5000 + 100·x + k, with pixel (0, 0) invalid.
fn depth(k: u16, w: u32, h: u32) -> Depth16 {
    Depth16::from_fn(w, h, |x, y| Luma([if x == 0 && y == 0 { 0 } else { 5000 + 100 * x as u16 + k }]))
}

fn png_rgb(dir: &Path, name: &str, img: RgbImage) {
    write_png(&dir.join(name), &DynamicImage::ImageRgb8(img)).unwrap();
}

fn png_depth(dir: &Path, name: &str, img: Depth16) {
    write_png(&dir.join(name), &DynamicImage::ImageLuma16(img)).unwrap();
}

/// A hand-made folder: 4 RGB and 4 depth images, lists in TUM's format with its quirks.
fn handmade(dir: &Path) {
    std::fs::create_dir_all(dir.join("rgb")).unwrap();
    std::fs::create_dir_all(dir.join("depth")).unwrap();
    for k in 0..4u8 {
        png_rgb(dir, &format!("rgb/{k}.png"), rgb(k));
        png_depth(dir, &format!("depth/{k}.png"), depth(u16::from(k), W, H));
    }
    // Commas, tabs, comments and blank lines; rgb 3 (1.5) has no depth within 0.02 s, depth 3
    // (2.0) no RGB; depth 1 (1.03) is closer to rgb 1 (1.033) than depth 0 (1.015) is to rgb 0.
    std::fs::write(
        dir.join("rgb.txt"),
        "# color images\n# file: 'x.bag'\n# timestamp filename\n1.000,rgb/0.png\n\n1.033\trgb/1.png\n  1.066 rgb/2.png\n1.5 rgb/3.png\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("depth.txt"),
        "# depth maps\n1.015 depth/0.png\n1.030,depth/1.png\n# comment in the middle\n1.07\tdepth/2.png\n2.0 depth/3.png\n",
    )
    .unwrap();
    std::fs::write(dir.join("camera.json"), serde_json::to_string(&camera()).unwrap()).unwrap();
}

#[test]
fn association_follows_associate_py() {
    let tmp = tempfile::tempdir().unwrap();
    handmade(tmp.path());
    let idx = TumIndex::read(tmp.path(), 0.02, 0.0).unwrap();
    assert_eq!((idx.rgb.len(), idx.depth.len()), (4, 4));
    let pairs: Vec<(f64, f64)> =
        idx.associated.iter().map(|p| (p.rgb_timestamp, p.depth_timestamp)).collect();
    assert_eq!(pairs, vec![(1.0, 1.015), (1.033, 1.03), (1.066, 1.07)]);
    assert!(idx.groundtruth.is_none());
    // A tighter window drops rgb 0 (15 ms away).
    assert_eq!(TumIndex::read(tmp.path(), 0.01, 0.0).unwrap().associated.len(), 2);
}

#[test]
fn frames_decode_lazily_with_the_depth_scale() {
    let tmp = tempfile::tempdir().unwrap();
    handmade(tmp.path());
    let mut seq = TumSequence::open(tmp.path(), &TumOptions::default()).unwrap();
    assert_eq!(seq.len_hint(), Some(3));
    assert!(matches!(seq.camera_source(), CameraSource::CameraJson(_)));
    let frames: Vec<RgbdFrame> = std::iter::from_fn(|| seq.next_frame()).map(Result::unwrap).collect();
    assert_eq!(frames.len(), 3);
    let f = &frames[1];
    assert_eq!((f.timestamp, f.depth_timestamp), (1.033, 1.03));
    assert_eq!(f.rgb.get_pixel(2, 3), &Rgb([60, 120, 1]));
    assert_eq!(f.depth_at(0, 0), None);
    assert_eq!(f.depth_at(3, 2), Some((5000.0 + 300.0 + 1.0) / 5000.0));
    // Overridden scale: same raw value, other metres.
    let seq = TumSequence::open(tmp.path(), &TumOptions { depth_scale: Some(1000.0), ..Default::default() })
        .unwrap();
    assert_eq!(seq.read_frame(1).unwrap().depth_at(3, 2), Some(5.301));
    assert!(seq.read_frame(3).unwrap_err().to_string().contains("out of range"));
}

#[test]
fn missing_depth_file_is_named() {
    let tmp = tempfile::tempdir().unwrap();
    handmade(tmp.path());
    std::fs::remove_file(tmp.path().join("depth/2.png")).unwrap();
    let e = TumSequence::open(tmp.path(), &TumOptions::default()).unwrap_err().to_string();
    assert!(e.contains("depth/2.png") && e.contains("depth.txt line 5"), "{e}");
    // An unassociated missing image is no error: it is never read.
    let tmp = tempfile::tempdir().unwrap();
    handmade(tmp.path());
    std::fs::remove_file(tmp.path().join("rgb/3.png")).unwrap();
    assert!(TumSequence::open(tmp.path(), &TumOptions::default()).is_ok());
    std::fs::remove_file(tmp.path().join("depth.txt")).unwrap();
    let e = TumSequence::open(tmp.path(), &TumOptions::default()).unwrap_err().to_string();
    assert!(e.contains("depth.txt"), "{e}");
}

#[test]
fn size_mismatch_and_eight_bit_depth_are_errors() {
    let tmp = tempfile::tempdir().unwrap();
    handmade(tmp.path());
    png_depth(tmp.path(), "depth/1.png", depth(1, W + 2, H));
    write_png(&tmp.path().join("depth/2.png"), &DynamicImage::ImageLuma8(GrayImage::new(W, H))).unwrap();
    let seq = TumSequence::open(tmp.path(), &TumOptions::default()).unwrap();
    assert!(seq.read_frame(0).is_ok());
    let e = seq.read_frame(1).unwrap_err().to_string();
    assert!(e.contains("depth/1.png") && e.contains("10x6") && e.contains("8x6"), "{e}");
    let e = seq.read_frame(2).unwrap_err().to_string();
    assert!(e.contains("depth/2.png") && e.contains("16-bit"), "{e}");
    // RGB that does not match the camera.
    std::fs::write(
        tmp.path().join("camera.json"),
        serde_json::to_string(&Camera { width: 16, ..camera() }).unwrap(),
    )
    .unwrap();
    let seq = TumSequence::open(tmp.path(), &TumOptions::default()).unwrap();
    let e = seq.read_frame(0).unwrap_err().to_string();
    assert!(e.contains("rgb/0.png") && e.contains("16x6"), "{e}");
}

#[test]
fn camera_from_folder_name_flag_or_error() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("rgbd_dataset_freiburg3_sitting_xyz");
    handmade(&dir);
    std::fs::remove_file(dir.join("camera.json")).unwrap();
    let seq = TumSequence::open(&dir, &TumOptions::default()).unwrap();
    assert_eq!((seq.camera().fx, seq.camera().width), (535.4, 640));
    assert_eq!(seq.camera_source(), &CameraSource::FolderName(3));
    // The 8x6 test images are not what a Freiburg camera takes.
    assert!(seq.read_frame(0).unwrap_err().to_string().contains("640x480"));
    // An explicit camera wins.
    let opts =
        TumOptions { camera: Some(camera()), depth_factor: DepthFactor::OrbSlam2, ..Default::default() };
    let seq = TumSequence::open(&dir, &opts).unwrap();
    assert_eq!(seq.camera_source(), &CameraSource::Given);
    assert!(seq.read_frame(0).is_ok());
    // No camera.json, no freiburg in the name: the error says what to do.
    let plain = tmp.path().join("office");
    handmade(&plain);
    std::fs::remove_file(plain.join("camera.json")).unwrap();
    let e = TumSequence::open(&plain, &TumOptions::default()).unwrap_err().to_string();
    assert!(e.contains("office") && e.contains("--camera"), "{e}");
}

#[test]
fn writer_round_trip_and_inspect() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("seq");
    let mut w = TumWriter::create(&dir, camera()).unwrap();
    let mut gt = Vec::new();
    for k in 0..3 {
        let t = 10.0 + f64::from(k) / 30.0;
        let mut d: Vec<f32> = (0..W * H).map(|i| 0.5 + i as f32 * 0.01).collect();
        d[5] = 0.0;
        d[6] = f32::NAN;
        let frame = RgbdFrame { timestamp: t, depth_timestamp: t + 0.003, rgb: rgb(k as u8), depth: d };
        w.write_frame(&frame).unwrap();
        gt.push(StampedPose::new(t, Isometry3::translation(f64::from(k), 0.0, 0.0)));
    }
    w.finish(Some(&gt)).unwrap();
    let seq = TumSequence::open(&dir, &TumOptions::default()).unwrap();
    assert_eq!(seq.len(), 3);
    assert_eq!(seq.camera(), camera());
    assert_eq!(seq.groundtruth().unwrap().len(), 3);
    let f = seq.read_frame(2).unwrap();
    assert_eq!(f.rgb, rgb(2));
    assert_eq!((f.depth[5], f.depth[6]), (0.0, 0.0));
    assert!((f.depth[7] - 0.57).abs() < 1.0 / 5000.0, "{}", f.depth[7]);

    let r = inspect(&dir, None).unwrap();
    assert_eq!(r.format, Some(DatasetFormat::Tum));
    assert_eq!((r.rgb, r.depth, r.groundtruth, r.associated), (Some(3), Some(3), Some(3), Some(3)));
    assert_eq!(r.image_sizes.as_ref().unwrap().get("8x6"), Some(&3));
    let d = r.depth_stats.unwrap();
    assert_eq!(d.frames_read, 3);
    assert!((d.invalid_fraction - 2.0 / 48.0).abs() < 1e-12);
    assert!((d.min_m - 0.5).abs() < 1e-3 && (d.max_m - 0.97).abs() < 1e-3, "{d:?}");
    assert_eq!(r.camera.unwrap()["fx"], 10.0);

    // Beyond the 16-bit range at scale 5000 (13.1 m): an error, not a wrapped value.
    let mut w = TumWriter::create(&tmp.path().join("far"), camera()).unwrap();
    let far =
        RgbdFrame { timestamp: 1.0, depth_timestamp: 1.0, rgb: rgb(0), depth: vec![20.0; (W * H) as usize] };
    assert!(w.write_frame(&far).unwrap_err().to_string().contains("16-bit range"));
}

#[test]
fn inspect_without_camera_still_counts() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("nocam");
    handmade(&dir);
    std::fs::remove_file(dir.join("camera.json")).unwrap();
    let r = inspect(&dir, None).unwrap();
    assert_eq!(r.associated, Some(3));
    assert!(r.camera.unwrap().as_str().unwrap().contains("--camera"));
}
