//! The dominant planes of one keyframe (floor, walls, table tops), found on its depth image: the
//! support surfaces that a detection's 2D box also covers (docs/mapping.md, "Support separation").
//!
//! Interpretation (the paper lifts boxes by depth alone): sequential RANSAC on the keyframe's
//! back-projected pixels on a `[lift] stride` grid, with an inlier distance that grows with depth
//! as structured-light noise does (`distance + distance_z2 · z²`); each accepted plane is refitted
//! to its inliers by least squares and split into image-connected *segments*. A segment, not a
//! whole plane, is the unit a box is tested against, so two tables at the same height stay two
//! surfaces.

use matmap_data::{Camera, RgbdFrame};

use super::config::SupportConfig;
use super::voxm::Moments;

/// No segment.
pub const NO_SEGMENT: u32 = u32::MAX;

/// A plane `n · p + d = 0` in the camera frame (`n` unit length).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    pub normal: [f32; 3],
    pub d: f32,
}

impl Plane {
    pub fn distance(&self, p: &[f32; 3]) -> f32 {
        (self.normal[0] * p[0] + self.normal[1] * p[1] + self.normal[2] * p[2] + self.d).abs()
    }

    /// The plane through three points; `None` when they are (nearly) collinear.
    fn through(a: &[f32; 3], b: &[f32; 3], c: &[f32; 3]) -> Option<Plane> {
        let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        if len.is_nan() || len <= 1e-6 {
            return None;
        }
        let normal = n.map(|x| x / len);
        Some(Plane { normal, d: -(normal[0] * a[0] + normal[1] * a[1] + normal[2] * a[2]) })
    }

    /// The least-squares plane of `points` (the covariance's smallest eigenvector).
    pub(crate) fn fit(points: &[[f32; 3]]) -> Option<Plane> {
        let mut m = Moments::default();
        points.iter().for_each(|p| m.add_point(*p));
        let normal = m.normal()?;
        let mean = m.mean();
        let d = -(normal[0] * mean[0] as f32 + normal[1] * mean[1] as f32 + normal[2] * mean[2] as f32);
        Some(Plane { normal, d })
    }
}

/// One image-connected piece of a plane's inliers.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    pub plane: usize,
    /// Grid samples in the segment.
    pub samples: usize,
}

/// A keyframe's depth samples on a regular pixel grid, their planes and segments.
#[derive(Debug, Clone)]
pub struct KeyframePlanes {
    pub stride: u32,
    pub cols: u32,
    pub rows: u32,
    /// Camera-frame point per grid sample (`None`: no valid depth).
    pub points: Vec<Option<[f32; 3]>>,
    /// Segment index per grid sample ([`NO_SEGMENT`]: on no dominant plane).
    pub segment_of: Vec<u32>,
    pub planes: Vec<Plane>,
    pub segments: Vec<Segment>,
}

impl KeyframePlanes {
    /// Grid index of pixel (u, v): the sample at or left/above of it.
    pub fn index(&self, u: u32, v: u32) -> Option<usize> {
        let (c, r) = (u / self.stride, v / self.stride);
        (c < self.cols && r < self.rows).then(|| (r * self.cols + c) as usize)
    }
}

/// SplitMix64: a seeded generator so that a keyframe's planes are the same on every run and thread
/// count (a five-line generator; pulling a crate in for it buys nothing).
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// Samples `frame` on a `stride` grid (depth in `[min_depth, max_depth]`), without planes.
pub fn sample_grid(
    frame: &RgbdFrame,
    camera: &Camera,
    stride: u32,
    depth_range: (f32, f32),
) -> KeyframePlanes {
    let stride = stride.max(1);
    let (cols, rows) = (frame.width().div_ceil(stride), frame.height().div_ceil(stride));
    let mut points = Vec::with_capacity((cols * rows) as usize);
    for r in 0..rows {
        for c in 0..cols {
            let (u, v) = (c * stride, r * stride);
            points.push(frame.depth_at(u, v).filter(|z| *z >= depth_range.0 && *z <= depth_range.1).map(
                |z| {
                    let p = camera.back_project(u as f64, v as f64, z as f64);
                    [p[0] as f32, p[1] as f32, p[2] as f32]
                },
            ));
        }
    }
    KeyframePlanes {
        stride,
        cols,
        rows,
        segment_of: vec![NO_SEGMENT; points.len()],
        points,
        planes: Vec::new(),
        segments: Vec::new(),
    }
}

/// Samples `frame` on a `stride` grid (depth in `[min_depth, max_depth]`) and finds its planes.
pub fn find_planes(
    frame: &RgbdFrame,
    camera: &Camera,
    stride: u32,
    depth_range: (f32, f32),
    cfg: &SupportConfig,
) -> KeyframePlanes {
    let mut out = sample_grid(frame, camera, stride, depth_range);
    let threshold = |p: &[f32; 3]| cfg.inlier_distance(p[2]);
    let valid: Vec<usize> = (0..out.points.len()).filter(|&i| out.points[i].is_some()).collect();
    let min_inliers = ((valid.len() as f32 * cfg.min_fraction).ceil() as usize).max(cfg.min_segment).max(3);
    // Which samples a plane already took.
    let mut taken = vec![false; out.points.len()];
    let mut rng = SplitMix(0x5EED_0F91_A4E5);
    for _ in 0..cfg.max_planes {
        let free: Vec<usize> = valid.iter().copied().filter(|&i| !taken[i]).collect();
        if free.len() < min_inliers {
            break;
        }
        // Hypotheses are scored on an evenly spread subset; the winner is refitted on all.
        let step = (free.len() / cfg.score_samples.max(1)).max(1);
        let subset: Vec<[f32; 3]> =
            free.iter().step_by(step).map(|&i| out.points[i].expect("valid")).collect();
        let mut best: Option<(usize, Plane)> = None;
        for _ in 0..cfg.iterations {
            let pick = |rng: &mut SplitMix| out.points[free[rng.below(free.len())]].expect("valid");
            let (a, b, c) = (pick(&mut rng), pick(&mut rng), pick(&mut rng));
            let Some(plane) = Plane::through(&a, &b, &c) else { continue };
            let score = subset.iter().filter(|p| plane.distance(p) <= threshold(p)).count();
            if best.is_none_or(|(s, _)| score > s) {
                best = Some((score, plane));
            }
        }
        let Some((_, mut plane)) = best else { break };
        let mut inliers: Vec<usize> = Vec::new();
        for _ in 0..2 {
            inliers = free
                .iter()
                .copied()
                .filter(|&i| {
                    let p = out.points[i].expect("valid");
                    plane.distance(&p) <= threshold(&p)
                })
                .collect();
            let pts: Vec<[f32; 3]> = inliers.iter().map(|&i| out.points[i].expect("valid")).collect();
            match Plane::fit(&pts) {
                Some(p) => plane = p,
                None => break,
            }
        }
        if inliers.len() < min_inliers {
            break;
        }
        let plane_index = out.planes.len();
        out.planes.push(plane);
        for &i in &inliers {
            taken[i] = true;
        }
        label_segments(&mut out, &inliers, plane_index, cfg.min_segment);
    }
    out
}

/// Splits a plane's inliers into 4-connected grid components; components of at least
/// `min_segment` samples become segments.
fn label_segments(out: &mut KeyframePlanes, inliers: &[usize], plane: usize, min_segment: usize) {
    const PENDING: u32 = u32::MAX - 1;
    for &i in inliers {
        out.segment_of[i] = PENDING;
    }
    let (cols, rows) = (out.cols as usize, out.rows as usize);
    let mut stack = Vec::new();
    let mut members = Vec::new();
    for &start in inliers {
        if out.segment_of[start] != PENDING {
            continue;
        }
        let id = out.segments.len() as u32;
        out.segment_of[start] = id;
        stack.push(start);
        members.clear();
        while let Some(i) = stack.pop() {
            members.push(i);
            let (c, r) = (i % cols, i / cols);
            let mut visit = |j: usize| {
                if out.segment_of[j] == PENDING {
                    out.segment_of[j] = id;
                    stack.push(j);
                }
            };
            if c > 0 {
                visit(i - 1);
            }
            if c + 1 < cols {
                visit(i + 1);
            }
            if r > 0 {
                visit(i - cols);
            }
            if r + 1 < rows {
                visit(i + cols);
            }
        }
        if members.len() >= min_segment {
            out.segments.push(Segment { plane, samples: members.len() });
        } else {
            for &i in &members {
                out.segment_of[i] = NO_SEGMENT;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::RgbImage;

    fn cfg() -> SupportConfig {
        SupportConfig {
            distance: 0.01,
            distance_z2: 0.004,
            max_planes: 6,
            iterations: 200,
            score_samples: 2000,
            min_fraction: 0.03,
            min_segment: 20,
            outside_min: 0.25,
            planar_keep: 0.15,
            ..crate::config::MappingConfig::default().support
        }
    }

    fn camera() -> Camera {
        Camera { fx: 100.0, fy: 100.0, cx: 40.0, cy: 30.0, width: 80, height: 60, depth_scale: 5000.0 }
    }

    /// A frame seeing a floor (lower half, tilted away) and a wall at 3 m (upper half), with a box
    /// standing on the floor in front of the wall.
    fn scene() -> RgbdFrame {
        let cam = camera();
        let mut depth = vec![0f32; 80 * 60];
        for v in 0..60u32 {
            for u in 0..80u32 {
                // Ray direction; floor is y = 0.3 (camera 0.3 m above it, y down), wall z = 3.
                let y = (v as f32 - cam.cy as f32) / 100.0;
                let mut z = 3.0f32;
                if y > 0.0 {
                    z = z.min(0.3 / y);
                }
                if (30..50).contains(&u) && (20..40).contains(&v) {
                    z = 1.8;
                }
                depth[(v * 80 + u) as usize] = z;
            }
        }
        RgbdFrame { timestamp: 0.0, depth_timestamp: 0.0, rgb: RgbImage::new(80, 60), depth }
    }

    #[test]
    fn finds_the_floor_and_the_wall_and_not_the_small_box() {
        let planes = find_planes(&scene(), &camera(), 1, (0.1, 10.0), &cfg());
        assert!(planes.planes.len() >= 2, "{:?}", planes.planes);
        let normals: Vec<[f32; 3]> = planes.planes.iter().map(|p| p.normal).collect();
        assert!(normals.iter().any(|n| n[1].abs() > 0.99), "a floor (y normal): {normals:?}");
        assert!(normals.iter().any(|n| n[2].abs() > 0.99), "a wall (z normal): {normals:?}");
        let floor = planes.index(10, 55).unwrap();
        let wall = planes.index(10, 5).unwrap();
        assert_ne!(planes.segment_of[floor], NO_SEGMENT);
        assert_ne!(planes.segment_of[wall], NO_SEGMENT);
        assert_ne!(planes.segment_of[floor], planes.segment_of[wall]);
        // The box face (20×20 samples of 4800, below min_fraction) is no dominant plane: it is
        // parallel to the wall but 1.2 m in front of it.
        let face = planes.index(40, 30).unwrap();
        let seg = planes.segment_of[face];
        assert!(
            seg == NO_SEGMENT
                || planes.segments[seg as usize].plane
                    != planes.segments[planes.segment_of[wall] as usize].plane
        );
    }

    #[test]
    fn is_deterministic() {
        let a = find_planes(&scene(), &camera(), 2, (0.1, 10.0), &cfg());
        let b = find_planes(&scene(), &camera(), 2, (0.1, 10.0), &cfg());
        assert_eq!(a.planes, b.planes);
        assert_eq!(a.segment_of, b.segment_of);
    }
}
