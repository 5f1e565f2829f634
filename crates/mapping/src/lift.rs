//! Lifting a 2D detection to 3D (paper §III-D: "uses the depth information ... to estimate the 3D
//! coordinates of the bounding boxes").
//!
//! A 2D box also covers background. Interpretation: the object is the depth-histogram mode (bins of
//! `depth_bin`) holding the median depth of the box's central half, grown over neighbouring bins
//! holding at least `mode_keep` of that bin; those pixels, back-projected and moved to the map frame, are the
//! observation's inlier points, and their robust per-axis percentiles give the 3D box.

use matmap_data::{Camera, RgbdFrame};
use nalgebra::{Isometry3, Point3};

use super::aabb::Aabb;
use super::config::LiftConfig;

/// Inlier points of one detection, in the camera frame (kept so the box follows pose corrections).
#[derive(Debug, Clone)]
pub struct LiftedDetection {
    pub points_cam: Vec<[f32; 3]>,
}

impl LiftedDetection {
    /// The 3D box in the map frame for camera pose `pose` (camera → map).
    pub fn world_box(&self, pose: &Isometry3<f64>, cfg: &LiftConfig) -> Option<Aabb> {
        let pts = transform_points(&self.points_cam, pose);
        Aabb::from_percentiles(&pts, cfg.percentile_low, cfg.percentile_high)
    }
}

pub fn transform_points(points: &[[f32; 3]], pose: &Isometry3<f64>) -> Vec<[f32; 3]> {
    points.iter().map(|p| transform_point(p, pose)).collect()
}

pub fn transform_point(p: &[f32; 3], pose: &Isometry3<f64>) -> [f32; 3] {
    let w = pose * Point3::new(p[0] as f64, p[1] as f64, p[2] as f64);
    [w.x as f32, w.y as f32, w.z as f32]
}

/// Lifts `bbox` (`[x_min, y_min, x_max, y_max]`, pixels) of `frame`; `None` when the box has too
/// little valid depth to say where the object is.
pub fn lift_detection(
    frame: &RgbdFrame,
    cam: &Camera,
    bbox: [f32; 4],
    cfg: &LiftConfig,
) -> Option<LiftedDetection> {
    let (w, h) = (frame.width() as f32, frame.height() as f32);
    let (bw, bh) = (bbox[2] - bbox[0], bbox[3] - bbox[1]);
    let x0 = (bbox[0] + cfg.shrink * bw).max(0.0) as u32;
    let y0 = (bbox[1] + cfg.shrink * bh).max(0.0) as u32;
    let x1 = ((bbox[2] - cfg.shrink * bw).min(w - 1.0)).max(0.0) as u32;
    let y1 = ((bbox[3] - cfg.shrink * bh).min(h - 1.0)).max(0.0) as u32;
    let mut samples: Vec<(u32, u32, f32)> = Vec::new();
    let mut v = y0;
    while v <= y1 {
        let mut u = x0;
        while u <= x1 {
            if let Some(z) = frame.depth_at(u, v) {
                samples.push((u, v, z));
            }
            u += cfg.stride;
        }
        v += cfg.stride;
    }
    if samples.len() < cfg.min_points {
        return None;
    }
    let zmin = samples.iter().map(|s| s.2).fold(f32::INFINITY, f32::min);
    let zmax = samples.iter().map(|s| s.2).fold(0.0f32, f32::max);
    let nbins = (((zmax - zmin) / cfg.depth_bin) as usize + 1).min(4096);
    let bin = |z: f32| (((z - zmin) / cfg.depth_bin) as usize).min(nbins - 1);
    let mut hist = vec![0usize; nbins];
    for s in &samples {
        hist[bin(s.2)] += 1;
    }
    // Seed: the median depth of the box's central half, where the object is most likely to be
    // (a mug in front of a wall, a desk top seen from above); fall back to the fullest bin.
    let (cx0, cx1) = (x0 + (x1 - x0) / 4, x1 - (x1 - x0) / 4);
    let (cy0, cy1) = (y0 + (y1 - y0) / 4, y1 - (y1 - y0) / 4);
    let mut central: Vec<f32> = samples
        .iter()
        .filter(|s| (cx0..=cx1).contains(&s.0) && (cy0..=cy1).contains(&s.1))
        .map(|s| s.2)
        .collect();
    let peak = if central.len() >= cfg.min_points / 2 {
        // The median by selection: the value a full sort puts there.
        let mid = central.len() / 2;
        bin(*central.select_nth_unstable_by(mid, f32::total_cmp).1)
    } else {
        hist.iter().enumerate().max_by_key(|(i, c)| (**c, std::cmp::Reverse(*i)))?.0
    };
    let keep = ((hist[peak] as f32) * cfg.mode_keep).max(1.0) as usize;
    let (mut lo, mut hi) = (peak, peak);
    while lo > 0 && hist[lo - 1] >= keep {
        lo -= 1;
    }
    while hi + 1 < nbins && hist[hi + 1] >= keep {
        hi += 1;
    }
    let mut points_cam: Vec<[f32; 3]> = samples
        .iter()
        .filter(|s| (lo..=hi).contains(&bin(s.2)))
        .map(|&(u, v, z)| {
            let p = cam.back_project(u as f64, v as f64, z as f64);
            [p[0] as f32, p[1] as f32, p[2] as f32]
        })
        .collect();
    if points_cam.len() < cfg.min_points {
        return None;
    }
    if points_cam.len() > cfg.max_points {
        let step = points_cam.len() as f32 / cfg.max_points as f32;
        points_cam = (0..cfg.max_points).map(|i| points_cam[(i as f32 * step) as usize]).collect();
    }
    Some(LiftedDetection { points_cam })
}
