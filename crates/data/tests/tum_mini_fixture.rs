//! Generator and check of the committed fixture `tests/fixtures/tum_mini/` (the README's first
//! command, `matmap data inspect tests/fixtures/tum_mini`): 4 frames of 64×48 with `camera.json`,
//! real 16-bit depth at TUM's 5000 units per metre, and a ground truth, written by [`TumWriter`].
//!
//! `MATMAP_WRITE_FIXTURES=1 cargo test -p matmap-data --test tum_mini_fixture` rewrites the
//! fixture; without it the test checks that the committed copy decodes to exactly what the
//! generator produces.

use std::path::{Path, PathBuf};

use image::{Rgb, RgbImage};
use matmap_data::trajectory::StampedPose;
use matmap_data::tum::{TumOptions, TumSequence, TumWriter};
use matmap_data::{Camera, RgbdFrame, RgbdSource};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};

const W: u32 = 64;
const H: u32 = 48;
const T0: f64 = 1_700_000_000.0;

/// A 10× downscaled Kinect (fx 525 → 52.5).
fn camera() -> Camera {
    Camera { fx: 52.5, fy: 52.5, cx: 31.5, cy: 23.5, width: W, height: H, depth_scale: 5000.0 }
}

/// Frame `k`: a wall at 2 m with a box at 1.2 m in front of it, seen by a camera that slides
/// 1 cm per frame to the right; a strip of invalid depth along the top (as a Kinect near a window).
fn frame(k: u32) -> RgbdFrame {
    let t = T0 + f64::from(k) / 30.0;
    let shift = k as i32;
    let in_box = |x: u32, y: u32| {
        let xs = x as i32 + shift;
        (24..44).contains(&xs) && (18..40).contains(&(y as i32))
    };
    let rgb = RgbImage::from_fn(W, H, |x, y| {
        if in_box(x, y) {
            Rgb([150, 100, 50]) // cardboard brown
        } else {
            let v = 180 + ((x as i32 + shift) / 8 % 2) as u8 * 40;
            Rgb([v, v, 200])
        }
    });
    let depth = (0..W * H)
        .map(|i| {
            let (x, y) = (i % W, i / W);
            if y < 3 {
                0.0
            } else if in_box(x, y) {
                1.2
            } else {
                2.0 + 0.002 * y as f32
            }
        })
        .collect();
    RgbdFrame {
        timestamp: (t * 1e6).round() / 1e6,
        depth_timestamp: ((t + 0.004) * 1e6).round() / 1e6,
        rgb,
        depth,
    }
}

fn groundtruth() -> Vec<StampedPose> {
    (0..14i32)
        .map(|i| {
            let t = T0 + f64::from(i - 1) * 0.01;
            let x = f64::from(i - 1) * 0.003; // 100 Hz mocap, 1 cm per 30 Hz frame
            StampedPose::new(
                t,
                Isometry3::from_parts(Translation3::new(x, 0.0, 0.0), UnitQuaternion::identity()),
            )
        })
        .collect()
}

fn generate(dir: &Path) {
    let mut w = TumWriter::create(dir, camera()).unwrap();
    for k in 0..4 {
        w.write_frame(&frame(k)).unwrap();
    }
    w.finish(Some(&groundtruth())).unwrap();
}

fn fixture_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/fixtures/tum_mini")
}

#[test]
fn committed_tum_mini_matches_its_generator() {
    let committed = fixture_dir();
    if std::env::var_os("MATMAP_WRITE_FIXTURES").is_some() {
        let _ = std::fs::remove_dir_all(&committed);
        generate(&committed);
    }
    let tmp = tempfile::tempdir().unwrap();
    generate(tmp.path());
    for list in ["rgb.txt", "depth.txt", "groundtruth.txt", "camera.json"] {
        let a = std::fs::read_to_string(tmp.path().join(list)).unwrap();
        let b = std::fs::read_to_string(committed.join(list)).unwrap_or_else(|e| {
            panic!("{}: {e}: regenerate with MATMAP_WRITE_FIXTURES=1", committed.display())
        });
        assert_eq!(a, b, "{list} differs from its generator");
    }
    let mut fresh = TumSequence::open(tmp.path(), &TumOptions::default()).unwrap();
    let mut old = TumSequence::open(&committed, &TumOptions::default()).unwrap();
    assert_eq!(old.len(), 4);
    while let Some(f) = fresh.next_frame() {
        let (f, g) = (f.unwrap(), old.next_frame().unwrap().unwrap());
        assert_eq!((f.timestamp, f.depth_timestamp), (g.timestamp, g.depth_timestamp));
        assert_eq!(f.rgb, g.rgb);
        assert_eq!(f.depth, g.depth);
    }
    // Depth really is metric: box at 1.2 m (raw 6000), wall at ≥ 2 m, top rows invalid.
    let f = old.read_frame(0).unwrap();
    assert_eq!(f.depth_at(30, 30), Some(1.2));
    assert!(f.depth_at(2, 40).unwrap() > 2.0);
    assert_eq!(f.depth_at(10, 1), None);
}
