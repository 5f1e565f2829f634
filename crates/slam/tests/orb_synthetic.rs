//! ORB on synthetic images with known geometry: keypoint repeatability and descriptor matching
//! accuracy under rotation, scale and shift (Rublee et al. 2011 evaluate the same way, §5).

mod support;

use matmap_slam::SlamConfig;
use matmap_slam::orb::matcher::{TH_HIGH, match_brute_force};
use matmap_slam::orb::{GrayImage, OrbExtractor};
use support::texture;

const W: usize = 320;
const H: usize = 240;

/// Similarity about the image centre: q = c + s·R(θ)·(p − c) + t.
#[derive(Clone, Copy)]
struct Similarity {
    theta: f64,
    scale: f64,
    t: (f64, f64),
}

impl Similarity {
    fn apply(&self, p: (f64, f64)) -> (f64, f64) {
        let (c, s) = (self.theta.cos(), self.theta.sin());
        let (cx, cy) = (W as f64 / 2.0, H as f64 / 2.0);
        let (dx, dy) = (p.0 - cx, p.1 - cy);
        (cx + self.scale * (c * dx - s * dy) + self.t.0, cy + self.scale * (s * dx + c * dy) + self.t.1)
    }
    fn inverse(&self, q: (f64, f64)) -> (f64, f64) {
        let (c, s) = (self.theta.cos(), self.theta.sin());
        let (cx, cy) = (W as f64 / 2.0, H as f64 / 2.0);
        let (dx, dy) = ((q.0 - cx - self.t.0) / self.scale, (q.1 - cy - self.t.1) / self.scale);
        (cx + c * dx + s * dy, cy - s * dx + c * dy)
    }
}

fn extractor() -> OrbExtractor {
    let mut cfg = SlamConfig::default().orb;
    cfg.n_features = 500;
    cfg.init()
}

fn image(map: impl Fn(f64, f64) -> (f64, f64)) -> GrayImage {
    GrayImage::from_pixels(W, H, &texture::render(W, H, 7, 3.0, map), 0)
}

fn check(sim: Similarity, min_repeat: f64, min_correct: f64) {
    let orb = extractor();
    let img1 = image(|x, y| (x, y));
    let img2 = image(|x, y| sim.inverse((x, y)));
    let (k1, d1) = orb.extract(&img1);
    let (k2, d2) = orb.extract(&img2);
    assert!(k1.len() > 300 && k2.len() > 300, "{} / {} keypoints", k1.len(), k2.len());

    // Repeatability: keypoints of image 1 that land inside image 2 and find a keypoint of
    // image 2 within 3 level-0 pixels (scaled by the keypoint's level).
    let (mut inside, mut repeated) = (0usize, 0usize);
    for kp in &k1 {
        let q = sim.apply((kp.x as f64, kp.y as f64));
        if q.0 < 20.0 || q.1 < 20.0 || q.0 > W as f64 - 20.0 || q.1 > H as f64 - 20.0 {
            continue;
        }
        inside += 1;
        let r = 3.0 * orb.pyramid.scale[kp.level] as f64;
        if k2.iter().any(|o| ((o.x as f64 - q.0).powi(2) + (o.y as f64 - q.1).powi(2)).sqrt() < r) {
            repeated += 1;
        }
    }
    let repeat = repeated as f64 / inside as f64;

    let matches = match_brute_force((&k1, &d1), (&k2, &d2), 0.8, TH_HIGH, true);
    let correct = matches
        .iter()
        .filter(|m| {
            let (a, b) = (k1[m.query], k2[m.train]);
            let q = sim.apply((a.x as f64, a.y as f64));
            ((b.x as f64 - q.0).powi(2) + (b.y as f64 - q.1).powi(2)).sqrt()
                < 4.0 * orb.pyramid.scale[a.level.max(b.level)] as f64
        })
        .count();
    let accuracy = correct as f64 / matches.len().max(1) as f64;
    eprintln!(
        "θ={:.0}° s={} repeatability {repeat:.2} ({repeated}/{inside}), matches {} correct {accuracy:.3}",
        sim.theta.to_degrees(),
        sim.scale,
        matches.len()
    );
    assert!(repeat >= min_repeat, "repeatability {repeat:.2} < {min_repeat}");
    assert!(matches.len() >= 80, "only {} matches", matches.len());
    assert!(accuracy >= min_correct, "match accuracy {accuracy:.3} < {min_correct}");
}

#[test]
fn shift_only_is_highly_repeatable() {
    check(Similarity { theta: 0.0, scale: 1.0, t: (7.0, -5.0) }, 0.7, 0.95);
}

#[test]
fn rotation_scale_shift() {
    check(Similarity { theta: 25f64.to_radians(), scale: 1.15, t: (6.0, 4.0) }, 0.45, 0.85);
}

#[test]
fn large_rotation_is_handled_by_steering() {
    check(Similarity { theta: 90f64.to_radians(), scale: 1.0, t: (0.0, 0.0) }, 0.5, 0.85);
}

#[test]
fn features_spread_over_levels_and_image() {
    let orb = extractor();
    let (kps, _) = orb.extract(&image(|x, y| (x, y)));
    let levels: std::collections::BTreeSet<usize> = kps.iter().map(|k| k.level).collect();
    assert!(levels.len() >= 5, "levels used: {levels:?}");
    // Each quarter of the image holds at least 10% of the keypoints.
    for (qx, qy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
        let n = kps
            .iter()
            .filter(|k| (k.x >= (W / 2) as f32) == (qx == 1) && (k.y >= (H / 2) as f32) == (qy == 1))
            .count();
        assert!(n * 10 >= kps.len(), "quadrant ({qx},{qy}) has {n} of {}", kps.len());
    }
    assert!(kps.len() <= 500 + 60, "{} keypoints for 500 wanted", kps.len());
}
