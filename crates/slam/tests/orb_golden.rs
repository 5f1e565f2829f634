//! Pins the exact ORB output (every keypoint field and descriptor bit) on fixed images, so that
//! speed work on the extractor cannot change what it computes. The digests were taken from the
//! straightforward implementation (per-pixel FAST scores, float bilinear resize, float Gaussian,
//! per-test rotation of the BRIEF pattern) before it was optimised; a deliberate change of the
//! algorithm must update them and say why.

mod support;

use matmap_data::frame::Camera;
use matmap_slam::SlamConfig;
use matmap_slam::orb::{Descriptor, GrayImage, KeyPoint, OrbConfig};
use support::room::{Room, path_pose};
use support::texture;

/// FNV-1a over the bit patterns of every keypoint field and descriptor word, in output order.
fn digest(kps: &[KeyPoint], descs: &[Descriptor]) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    let mut eat = |v: u64| {
        for b in v.to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    for (k, d) in kps.iter().zip(descs) {
        eat(k.x.to_bits() as u64);
        eat(k.y.to_bits() as u64);
        eat(k.level as u64);
        eat(k.angle.to_bits() as u64);
        eat(k.response.to_bits() as u64);
        d.iter().for_each(|&w| eat(w));
    }
    h
}

fn check(name: &str, cfg: &OrbConfig, img: &GrayImage, want: (usize, u64)) {
    let (kps, descs) = cfg.init().extract(img);
    assert_eq!(kps.len(), descs.len());
    let got = (kps.len(), digest(&kps, &descs));
    eprintln!("{name}: {} keypoints, digest {:#018x}", got.0, got.1);
    assert_eq!(got, want, "{name}: ORB output changed");
}

/// A rendered frame of the synthetic room at 640×480 (the tracking benchmark's images), given
/// with the extractor's own border and without one (both paths of the pyramid).
#[test]
fn room_frame_640x480_is_unchanged() {
    let cam =
        Camera { fx: 520.0, fy: 520.0, cx: 319.5, cy: 239.5, width: 640, height: 480, depth_scale: 5000.0 };
    let frame = Room::for_width(cam.width).render(&cam, &path_pose(17), 0.0);
    let cfg = SlamConfig::default().orb;
    let want = (1004, 0xc8af_c5bc_094a_037a);
    check("room 640x480 border 19", &cfg, &GrayImage::from_rgb(&frame.rgb, 19), want);
    check("room 640x480 border 0", &cfg, &GrayImage::from_rgb(&frame.rgb, 0), want);
}

/// A busy multi-scale texture with pixel noise: many corners at every level and threshold.
#[test]
fn noisy_texture_640x480_is_unchanged() {
    let (w, h) = (640usize, 480usize);
    let mut px = texture::render(w, h, 3, 2.0, |x, y| (x + 0.3 * y, y - 0.2 * x));
    let mut s = 99u64;
    for p in px.iter_mut() {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        *p = p.saturating_add(((s >> 59) as u8) * 2).saturating_sub(15);
    }
    let cfg = SlamConfig::default().orb;
    check("texture 640x480", &cfg, &GrayImage::from_pixels(w, h, &px, 0), (1004, 0xc1f0_187a_f4f6_b150));
}

/// 160×120 with the small-image settings (400 features, 5 levels): odd level sizes.
#[test]
fn small_texture_160x120_is_unchanged() {
    let (w, h) = (160usize, 120usize);
    let px = texture::render(w, h, 21, 1.5, |x, y| (x, y));
    let mut cfg = SlamConfig::default().orb;
    cfg.n_features = 400;
    cfg.n_levels = 5;
    check("texture 160x120", &cfg, &GrayImage::from_pixels(w, h, &px, 0), (393, 0xccfe_3900_6a3c_7121));
}
