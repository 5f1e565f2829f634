//! `matmap eval map DIR --ground-truth SEQUENCE`: reads a map folder (docs/formats.md), aligns it to the
//! ground truth with the ATE transform of its trajectory, and scores it ([`super::map`]).
//!
//! The ATE transform (Horn on camera positions, docs/evaluation.md) is ill-conditioned when the camera path
//! is short or nearly straight: the rotation about the path's axis is then barely constrained, and
//! a map aligned with it can miss the ground truth entirely although ATE is a few centimetres.
//! [`MapAlignment::Poses`] (our addition, an option) feeds Horn each matched pose as four points —
//! the camera centre and the tips of its three axes at [`POSE_TRIPOD_M`] — so the cameras'
//! orientations fix that rotation too. The ATE figures reported stay TUM's.

use std::collections::HashMap;
use std::path::Path;

use matmap_data::Material;
use matmap_data::trajectory::read_trajectory;
use serde::{Deserialize, Serialize};

use super::ground_truth::{GroundTruthSource, load_ground_truth};
use super::map::{EvalObject, LabelledPoint, MapScores, evaluate_map};
use super::{AteOptions, RigidAlignment, ate, horn_align};
use crate::error::{EvalError, Result};
use matmap_mapping::aabb::Aabb;
use matmap_mapping::ply::read_ply;

#[derive(Deserialize)]
struct ObjectJson {
    /// Instance id of the object's points in `map.ply` (absent in hand-written files).
    #[serde(default)]
    id: Option<i32>,
    class: String,
    material: Material,
    material_confidence: f32,
    aabb_min: [f32; 3],
    aabb_max: [f32; 3],
}

/// Map scores plus the trajectory figures they were aligned with.
#[derive(Debug, Clone, Serialize)]
pub struct MapEvaluation {
    #[serde(flatten)]
    pub scores: MapScores,
    pub ate_rmse: f64,
    pub ate_pairs: usize,
    pub gt_frames_used: usize,
    pub ground_truth: GroundTruthSource,
    pub alignment: MapAlignment,
    /// Reasons the scores may not mean what they seem (frames that disagree, maps that do not
    /// overlap); empty when none applies.
    pub warnings: Vec<String>,
    /// The transform applied to the map (estimate frame → ground-truth frame).
    #[serde(skip)]
    pub transform: nalgebra::Isometry3<f64>,
}

/// The ATE RMSE above which the map and the ground truth are taken to be in different frames:
/// twice the voxel, and at least 10 cm.
fn frame_mismatch_m(voxel: f64) -> f64 {
    (2.0 * voxel).max(0.1)
}

/// The fraction of the smaller of two axis-aligned boxes that lies inside the other.
fn overlap_fraction(a: ([f64; 3], [f64; 3]), b: ([f64; 3], [f64; 3])) -> f64 {
    let vol = |lo: [f64; 3], hi: [f64; 3]| (0..3).map(|i| (hi[i] - lo[i]).max(0.0)).product::<f64>();
    let lo = [0, 1, 2].map(|i| a.0[i].max(b.0[i]));
    let hi = [0, 1, 2].map(|i| a.1[i].min(b.1[i]));
    let smaller = vol(a.0, a.1).min(vol(b.0, b.1));
    if smaller <= 0.0 { 0.0 } else { vol(lo, hi) / smaller }
}

/// The bounding box of `points` after `transform`.
fn bounds(
    points: impl Iterator<Item = [f32; 3]>,
    transform: &nalgebra::Isometry3<f64>,
) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        let q = transform * nalgebra::Point3::new(p[0] as f64, p[1] as f64, p[2] as f64);
        for i in 0..3 {
            lo[i] = lo[i].min(q[i]);
            hi[i] = hi[i].max(q[i]);
        }
    }
    (lo, hi)
}

/// How the estimated map is brought into the ground-truth frame (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MapAlignment {
    /// The ATE transform: Horn on the matched camera positions (docs/evaluation.md).
    #[default]
    Positions,
    /// Horn on the camera centres and their axis tips: positions and orientations.
    Poses,
    /// None: the map is already in the ground truth's frame (a labelled PLY given without a
    /// trajectory).
    None,
}

/// Length of the camera axes [`MapAlignment::Poses`] adds per pose (metres): about a room
/// object's size, so orientation and position errors weigh alike.
pub const POSE_TRIPOD_M: f64 = 0.5;

/// Options of the ground-truth sampling (every `frame_stride`-th frame, every `pixel_stride`-th
/// pixel) and of the alignment.
#[derive(Debug, Clone, Copy)]
pub struct MapEvalOptions {
    pub voxel: f32,
    pub frame_stride: usize,
    pub pixel_stride: u32,
    pub align: MapAlignment,
    /// Score against the sequence's back-projected label images even when it has a
    /// `ground_truth.ply`.
    pub back_project: bool,
}

impl Default for MapEvalOptions {
    fn default() -> Self {
        MapEvalOptions {
            voxel: 0.05,
            frame_stride: 5,
            pixel_stride: 4,
            align: MapAlignment::Positions,
            back_project: false,
        }
    }
}

/// Horn on matched poses, each as its centre and three axis tips (see [`MapAlignment::Poses`]).
pub fn pose_alignment(
    ground_truth: &[matmap_data::trajectory::StampedPose],
    estimate: &[matmap_data::trajectory::StampedPose],
    matches: &[(f64, f64, f64)],
) -> Option<RigidAlignment> {
    let find = |poses: &[matmap_data::trajectory::StampedPose], t: f64| {
        poses.iter().find(|p| p.timestamp == t).map(|p| p.world_from_camera)
    };
    let (mut model, mut data) = (Vec::new(), Vec::new());
    for &(tg, te, _) in matches {
        let (Some(g), Some(e)) = (find(ground_truth, tg), find(estimate, te)) else { continue };
        for tip in [
            nalgebra::Vector3::zeros(),
            nalgebra::Vector3::x(),
            nalgebra::Vector3::y(),
            nalgebra::Vector3::z(),
        ] {
            let local = nalgebra::Point3::from(tip * POSE_TRIPOD_M);
            model.push((e * local).coords);
            data.push((g * local).coords);
        }
    }
    horn_align(&model, &data)
}

pub fn evaluate_map_folder(dir: &Path, sequence: &Path, opts: &MapEvalOptions) -> Result<MapEvaluation> {
    // One complete set of outputs, not a mix left by a killed run.
    matmap_data::manifest::verify(dir, matmap_mapping::pipeline::MAP_FOLDER_FORMAT)?;
    let cloud = read_ply(&dir.join("map.ply"))?;
    let objects_path = dir.join("objects.json");
    let text = std::fs::read_to_string(&objects_path).map_err(|e| EvalError::io(&objects_path, e))?;
    let objs: Vec<ObjectJson> =
        serde_json::from_str(&text).map_err(|e| EvalError::invalid(&objects_path, e.to_string()))?;
    let est_traj = read_trajectory(&dir.join("trajectory.txt"))?;
    let gt = load_ground_truth(sequence, opts.frame_stride, opts.pixel_stride, opts.back_project)?;
    let align = if gt.trajectory.is_empty() { MapAlignment::None } else { opts.align };
    let (alignment, ate_rmse, ate_pairs) = if align == MapAlignment::None {
        (nalgebra::Isometry3::identity(), f64::NAN, 0)
    } else {
        let a = ate(&gt.trajectory, &est_traj, &AteOptions::default())
            .map_err(|e| EvalError::invalid(dir.join("trajectory.txt"), e.to_string()))?;
        let alignment = match align {
            MapAlignment::Poses => {
                pose_alignment(&gt.trajectory, &est_traj, &a.matches).ok_or_else(|| {
                    EvalError::invalid(
                        dir.join("trajectory.txt"),
                        "the pose alignment's SVD did not converge",
                    )
                })?
            }
            _ => a.alignment,
        };
        (alignment.isometry(), a.stats.rmse, a.pairs)
    };
    let estimated: Vec<LabelledPoint> = cloud
        .points
        .iter()
        .zip(&cloud.material)
        .map(|(p, m)| LabelledPoint { p: *p, material: *m })
        .collect();
    // Each object's points, by instance id, so that its box can be re-made in the ground-truth frame.
    let mut by_instance: HashMap<i32, Vec<[f32; 3]>> = HashMap::new();
    for (p, &id) in cloud.points.iter().zip(&cloud.instance) {
        if id > 0 {
            by_instance.entry(id).or_default().push(*p);
        }
    }
    let est_objects: Vec<EvalObject> = objs
        .into_iter()
        .map(|o| EvalObject {
            points: o.id.and_then(|id| by_instance.remove(&id)).unwrap_or_default(),
            class: o.class,
            material: o.material,
            aabb: Aabb::new(o.aabb_min, o.aabb_max),
            score: o.material_confidence,
        })
        .collect();
    let mut warnings = Vec::new();
    if align != MapAlignment::None && ate_rmse > frame_mismatch_m(opts.voxel as f64) {
        warnings.push(format!(
            "the map's trajectory and the ground truth disagree after alignment (ATE RMSE {ate_rmse:.3} m over \
             {ate_pairs} pairs): the scores compare a map and a ground truth that are not in one frame"
        ));
    }
    if !estimated.is_empty() && !gt.points.is_empty() {
        let map_box = bounds(estimated.iter().map(|p| p.p), &alignment);
        let gt_box = bounds(gt.points.iter().map(|p| p.p), &nalgebra::Isometry3::identity());
        let overlap = overlap_fraction(map_box, gt_box);
        if overlap < 0.1 {
            warnings.push(format!(
                "the map and the ground truth barely overlap ({:.0} % of the smaller bounding box){}: \
                 they are probably in different frames",
                100.0 * overlap,
                if align == MapAlignment::None { ", and no trajectory aligned them" } else { "" }
            ));
        }
    }
    let scores = evaluate_map(&estimated, &est_objects, &gt.points, &gt.objects, &alignment, opts.voxel);
    Ok(MapEvaluation {
        warnings,
        scores,
        ate_rmse,
        ate_pairs,
        gt_frames_used: gt.frames_used,
        ground_truth: gt.source,
        alignment: align,
        transform: alignment,
    })
}

#[cfg(test)]
mod tests {
    use matmap_data::trajectory::StampedPose;
    use nalgebra::{Isometry3, Point3, Vector3};

    use super::*;

    #[test]
    fn pose_alignment_recovers_the_rotation_about_a_straight_path() {
        // Ground truth: a camera moving straight along x, turning; the estimate is the same
        // path in a frame rotated by 40 degrees about x (the path's own axis) and shifted.
        let truth = Isometry3::new(Vector3::new(0.3, -1.0, 2.0), Vector3::x() * 40f64.to_radians());
        let (mut gt, mut est) = (Vec::new(), Vec::new());
        for i in 0..20 {
            let t = i as f64 * 0.1;
            let pose = Isometry3::new(Vector3::new(t, 0.0, 0.0), Vector3::y() * 0.05 * t);
            gt.push(StampedPose { timestamp: t, world_from_camera: truth * pose });
            est.push(StampedPose { timestamp: t, world_from_camera: pose });
        }
        let a = ate(&gt, &est, &AteOptions::default()).unwrap();
        let p = pose_alignment(&gt, &est, &a.matches).unwrap().isometry();
        let q = Point3::new(0.5, 0.7, -0.4); // a map point off the path
        assert!(((p * q) - (truth * q)).norm() < 1e-6, "poses: {:?}", p * q);
        // The positions alone leave the rotation about the path free: the same point lands
        // somewhere else (that is why the demo aligns by poses).
        let by_positions = a.alignment.isometry() * q;
        assert!((by_positions - (truth * q)).norm() > 0.05, "positions: {by_positions:?}");
    }

    #[test]
    fn overlap_of_boxes_and_the_frame_mismatch_bound() {
        let unit = ([0.0; 3], [1.0; 3]);
        assert_eq!(overlap_fraction(unit, unit), 1.0);
        assert!((overlap_fraction(unit, ([0.5, 0.0, 0.0], [1.5, 1.0, 1.0])) - 0.5).abs() < 1e-12);
        assert_eq!(overlap_fraction(unit, ([2.0; 3], [3.0; 3])), 0.0);
        // A small box inside a large one overlaps fully.
        assert_eq!(overlap_fraction(([0.2; 3], [0.4; 3]), ([-5.0; 3], [5.0; 3])), 1.0);
        let shifted = nalgebra::Isometry3::translation(10.0, 0.0, 0.0);
        let b = bounds([[0.0f32, 0.0, 0.0], [1.0, 1.0, 1.0]].into_iter(), &shifted);
        assert_eq!(b, ([10.0, 0.0, 0.0], [11.0, 1.0, 1.0]));
        assert_eq!(frame_mismatch_m(0.05), 0.1);
        assert_eq!(frame_mismatch_m(0.2), 0.4);
    }
}
