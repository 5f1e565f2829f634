//! `matmap eval map DIR --ground-truth SEQUENCE`: reads a map folder (SPEC §5), aligns it to the
//! ground truth with the ATE transform of its trajectory, and scores it ([`super::map`]).

use std::path::Path;

use matmap_data::Material;
use matmap_data::trajectory::read_trajectory;
use serde::{Deserialize, Serialize};

use super::ground_truth::load_ground_truth;
use super::map::{EvalObject, LabelledPoint, MapScores, evaluate_map};
use super::{AteOptions, ate};
use crate::error::{MappingError, Result};
use crate::semantic::aabb::Aabb;
use crate::semantic::ply::read_ply;

#[derive(Deserialize)]
struct ObjectJson {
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
}

/// Options of the ground-truth sampling: every `frame_stride`-th frame, every `pixel_stride`-th pixel.
#[derive(Debug, Clone, Copy)]
pub struct MapEvalOptions {
    pub voxel: f32,
    pub frame_stride: usize,
    pub pixel_stride: u32,
}

impl Default for MapEvalOptions {
    fn default() -> Self {
        MapEvalOptions { voxel: 0.05, frame_stride: 5, pixel_stride: 4 }
    }
}

pub fn evaluate_map_folder(dir: &Path, sequence: &Path, opts: &MapEvalOptions) -> Result<MapEvaluation> {
    let cloud = read_ply(&dir.join("map.ply"))?;
    let objects_path = dir.join("objects.json");
    let text = std::fs::read_to_string(&objects_path).map_err(|e| MappingError::io(&objects_path, e))?;
    let objs: Vec<ObjectJson> =
        serde_json::from_str(&text).map_err(|e| MappingError::invalid(&objects_path, e.to_string()))?;
    let est_traj = read_trajectory(&dir.join("trajectory.txt"))?;
    let gt = load_ground_truth(sequence, opts.frame_stride, opts.pixel_stride)?;
    let a = ate(&gt.trajectory, &est_traj, &AteOptions::default())
        .map_err(|e| MappingError::invalid(dir.join("trajectory.txt"), e.to_string()))?;
    let estimated: Vec<LabelledPoint> = cloud
        .points
        .iter()
        .zip(&cloud.material)
        .map(|(p, m)| LabelledPoint { p: *p, material: *m })
        .collect();
    let est_objects: Vec<EvalObject> = objs
        .into_iter()
        .map(|o| EvalObject {
            class: o.class,
            material: o.material,
            aabb: Aabb::new(o.aabb_min, o.aabb_max),
            score: o.material_confidence,
        })
        .collect();
    let scores =
        evaluate_map(&estimated, &est_objects, &gt.points, &gt.objects, &a.alignment.isometry(), opts.voxel);
    Ok(MapEvaluation { scores, ate_rmse: a.stats.rmse, ate_pairs: a.pairs, gt_frames_used: gt.frames_used })
}
