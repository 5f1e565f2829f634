//! Guided matching by projection (Mur-Artal et al. 2015, §V-B/D; ORB-SLAM2 §III): map points are
//! projected with a predicted pose and matched to the keypoints in a window around the
//! projection, at the pyramid levels their distance predicts, by Hamming distance. For RGB-D the
//! virtual right coordinate must agree too.

use nalgebra::{Isometry3, Point3};

use super::frame::Frame;
use super::map::{Map, MapPointId};
use super::orb::hamming;
use super::orb::matcher::{RotationHistogram, TH_HIGH};

/// A map point predicted to be visible in a frame (ORB-SLAM's `isInFrustum`).
#[derive(Debug, Clone, Copy)]
pub struct Projection {
    pub u: f64,
    pub v: f64,
    pub u_right: f64,
    pub level: usize,
    pub view_cos: f64,
}

/// Projects map point `mp` into a camera at `pose`; `None` when it is behind the camera, outside
/// the image, outside its scale-invariance distance range or seen at more than 60° from its mean
/// viewing direction.
pub fn project_in_frustum(
    map: &Map,
    mp: MapPointId,
    frame: &Frame,
    pose: &Isometry3<f64>,
) -> Option<Projection> {
    let p = &map.points[mp];
    let pc = pose * Point3::from(p.position);
    if pc.z <= 0.0 {
        return None;
    }
    let [u, v] = frame.camera.project([pc.x, pc.y, pc.z])?;
    let (w, h) = (frame.camera.width as f64, frame.camera.height as f64);
    if u < 0.0 || v < 0.0 || u >= w || v >= h {
        return None;
    }
    let centre = super::geometry::camera_centre(pose);
    let po = p.position - centre;
    let dist = po.norm();
    if dist < 0.8 * p.min_distance || dist > 1.2 * p.max_distance {
        return None;
    }
    let view_cos = po.dot(&p.normal) / dist;
    if view_cos < 0.5 {
        return None;
    }
    Some(Projection { u, v, u_right: u - frame.bf / pc.z, level: map.predict_scale(mp, dist), view_cos })
}

/// Matches the map points of `last` (tracked, non-outlier) into `current` projected with
/// `current.pose`, in a window of `radius · scale(level)` pixels. Returns the number of matches.
pub fn search_from_last_frame(map: &Map, current: &mut Frame, last: &Frame, radius: f32) -> usize {
    let Some(pose) = current.camera_from_world else { return 0 };
    let mut hist = RotationHistogram::default();
    let mut matched: Vec<usize> = Vec::new();
    let n_levels = map.pyramid.n_levels();
    for (i, mp) in last.map_points.iter().enumerate() {
        let Some(mp) = *mp else { continue };
        if last.outlier[i] || map.points[mp].bad {
            continue;
        }
        let pc = pose * Point3::from(map.points[mp].position);
        if pc.z <= 0.0 {
            continue;
        }
        let Some([u, v]) = current.camera.project([pc.x, pc.y, pc.z]) else { continue };
        let level = last.keypoints[i].level;
        let r = radius * map.pyramid.scale[level];
        let lo = level.saturating_sub(1);
        let hi = (level + 1).min(n_levels - 1);
        let cands = current.grid.in_area(&current.keypoints, u as f32, v as f32, r, lo, hi);
        let ur_pred = u - current.bf / pc.z;
        let desc = &map.points[mp].descriptor;
        let mut best = (TH_HIGH + 1, usize::MAX);
        for c in cands {
            if current.map_points[c].is_some() {
                continue;
            }
            if current.u_right[c] > 0.0 && (ur_pred - current.u_right[c] as f64).abs() > r as f64 {
                continue;
            }
            let d = hamming(desc, &current.descriptors[c]);
            if d < best.0 {
                best = (d, c);
            }
        }
        if best.0 <= TH_HIGH {
            current.map_points[best.1] = Some(mp);
            current.outlier[best.1] = false;
            hist.add(best.1, last.keypoints[i].angle, current.keypoints[best.1].angle);
            matched.push(best.1);
        }
    }
    for c in hist.rejected() {
        current.map_points[c] = None;
    }
    matched.len() - matched.iter().filter(|&&c| current.map_points[c].is_none()).count()
}

/// Matches local map points (already checked by [`project_in_frustum`]) into `frame` with a ratio
/// test between the best and second-best candidate; `th` scales the window (ORB-SLAM: 1, or 3
/// right after relocalisation). Returns the number of new matches.
pub fn search_local_points(
    map: &Map,
    frame: &mut Frame,
    points: &[(MapPointId, Projection)],
    th: f32,
) -> usize {
    let mut n = 0;
    let n_levels = map.pyramid.n_levels();
    for &(mp, proj) in points {
        let base = if proj.view_cos > 0.998 { 2.5 } else { 4.0 };
        let r = th * base * map.pyramid.scale[proj.level];
        let lo = proj.level.saturating_sub(1);
        let hi = proj.level.min(n_levels - 1);
        let cands = frame.grid.in_area(&frame.keypoints, proj.u as f32, proj.v as f32, r, lo, hi);
        let desc = &map.points[mp].descriptor;
        let (mut b1, mut b2, mut bi, mut l1, mut l2) = (u32::MAX, u32::MAX, usize::MAX, 0usize, 0usize);
        for c in cands {
            if let Some(m) = frame.map_points[c]
                && !map.points[m].observations.is_empty()
            {
                continue;
            }
            if frame.u_right[c] > 0.0 && (proj.u_right - frame.u_right[c] as f64).abs() > r as f64 {
                continue;
            }
            let d = hamming(desc, &frame.descriptors[c]);
            if d < b1 {
                b2 = b1;
                l2 = l1;
                b1 = d;
                l1 = frame.keypoints[c].level;
                bi = c;
            } else if d < b2 {
                b2 = d;
                l2 = frame.keypoints[c].level;
            }
        }
        if bi == usize::MAX || b1 > TH_HIGH {
            continue;
        }
        // Ratio test only between candidates of the same level (ORB-SLAM's nnratio 0.8).
        if l1 == l2 && (b1 as f32) > 0.8 * b2 as f32 {
            continue;
        }
        frame.map_points[bi] = Some(mp);
        frame.outlier[bi] = false;
        n += 1;
    }
    n
}
