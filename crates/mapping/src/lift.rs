//! Lifting a 2D detection to 3D (paper §III-D: "uses the depth information ... to estimate the 3D
//! coordinates of the bounding boxes").
//!
//! A 2D box also covers background. The keyframe's pixels on the `[lift] stride` grid inside the box
//! (with `depth-mode`, shrunk by `shrink` per side) are the candidates; `[lift] method` says which are the object:
//! `segment` separates it from its support planes and by depth discontinuities
//! ([`super::segment`]); `depth-mode` (the earlier interpretation, kept as an ablation) takes the
//! depth-histogram mode (bins of `depth_bin`) holding the median depth of the box's central half,
//! grown over neighbouring bins holding at least `mode_keep` of that bin. The object's samples,
//! back-projected, are the observation's inlier points, and their robust per-axis percentiles give
//! the 3D box.

use nalgebra::{Isometry3, Point3};

use super::aabb::Aabb;
use super::config::{LiftConfig, LiftMethod, SupportConfig};
use super::planes::KeyframePlanes;
use super::segment::{BoxContext, box_samples, central_half, segment_object};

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

/// A lifted detection and the keyframe grid samples it covers (its evidence mask).
#[derive(Debug, Clone)]
pub struct Lift {
    pub detection: LiftedDetection,
    /// Indices into the keyframe's [`KeyframePlanes::points`] of the samples that are the object.
    pub samples: Vec<usize>,
}

/// Lifts `bbox` (`[x_min, y_min, x_max, y_max]`, pixels) of the keyframe sampled in `grid`;
/// `None` when the box has too little valid depth to say where the object is.
pub fn lift_detection(
    grid: &KeyframePlanes,
    bbox: [f32; 4],
    ctx: BoxContext<'_>,
    cfg: &LiftConfig,
    support: &SupportConfig,
) -> Option<Lift> {
    // Segmentation takes the whole box: its edges are where an object's thin outer parts are (a
    // desk's legs); the depth-histogram lift keeps the box's background out by shrinking it.
    let shrink = match cfg.method {
        LiftMethod::DepthMode => cfg.shrink,
        LiftMethod::Segment => 0.0,
    };
    let inside = box_samples(grid, bbox, shrink);
    if inside.len() < cfg.min_points {
        return None;
    }
    let samples = match cfg.method {
        LiftMethod::DepthMode => depth_mode(grid, &inside, cfg)?,
        LiftMethod::Segment => segment_object(grid, &inside, ctx, cfg, support),
    };
    let min_points = if ctx.transparent { cfg.transparent_min_points } else { cfg.min_points };
    if samples.len() < min_points {
        return None;
    }
    let mut points_cam: Vec<[f32; 3]> = samples.iter().map(|&i| grid.points[i].expect("valid")).collect();
    if points_cam.len() > cfg.max_points {
        let step = points_cam.len() as f32 / cfg.max_points as f32;
        points_cam = (0..cfg.max_points).map(|i| points_cam[(i as f32 * step) as usize]).collect();
    }
    Some(Lift { detection: LiftedDetection { points_cam }, samples })
}

/// The depth-histogram mode holding the median depth of the box's central half, grown over
/// neighbouring bins holding at least `mode_keep` of its count.
fn depth_mode(grid: &KeyframePlanes, inside: &[usize], cfg: &LiftConfig) -> Option<Vec<usize>> {
    let z = |i: usize| grid.points[i].expect("valid")[2];
    let zmin = inside.iter().map(|&i| z(i)).fold(f32::INFINITY, f32::min);
    let zmax = inside.iter().map(|&i| z(i)).fold(0.0f32, f32::max);
    let nbins = (((zmax - zmin) / cfg.depth_bin) as usize + 1).min(4096);
    let bin = |z: f32| (((z - zmin) / cfg.depth_bin) as usize).min(nbins - 1);
    let mut hist = vec![0usize; nbins];
    for &i in inside {
        hist[bin(z(i))] += 1;
    }
    // Seed: the median depth of the box's central half, where the object is most likely to be
    // (a mug in front of a wall, a desk top seen from above); fall back to the fullest bin.
    let in_centre = central_half(grid, inside);
    let mut central: Vec<f32> = inside.iter().filter(|&&i| in_centre(i)).map(|&i| z(i)).collect();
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
    Some(inside.iter().copied().filter(|&i| (lo..=hi).contains(&bin(z(i)))).collect())
}
