//! Ground truth for map evaluation (docs/evaluation.md), from one of:
//!
//! * a **labelled PLY** in `map.ply`'s layout (docs/formats.md): per vertex a material and an
//!   instance; every vertex is a surface sample (background: instance 0), objects are the
//!   instances' point sets. `matmap synth` writes one from the exact geometry
//!   (`ground_truth.ply`), and a scanned, annotated room can be given in the same format;
//! * a synthetic sequence's per-pixel labels (`labels.txt` + `labels/<ts>.png`, 8-bit, 255 = none)
//!   and object ids (`instances.txt` + `instances/<ts>.png`, 16-bit, 0 = none), back-projected with
//!   the sequence's measured depth and ground-truth poses, plus the object boxes of `objects.json`.

use std::collections::HashMap;
use std::path::Path;

use image::{DynamicImage, ImageBuffer, Luma};
use matmap_data::tum::{TumOptions, TumSequence};
use matmap_data::{DataError, Material, image_io, tum_text};
use nalgebra::Point3;
use serde::Deserialize;

use super::map::{EvalObject, LabelledPoint};
use crate::error::{EvalError, Result};
use matmap_mapping::aabb::Aabb;

#[derive(Deserialize)]
struct GtObjectJson {
    id: u32,
    class: String,
    material: Material,
    aabb_min: [f32; 3],
    aabb_max: [f32; 3],
}

pub struct GroundTruthMap {
    /// Surface samples: object points with their material, background points with
    /// [`Material::Unlabeled`].
    pub points: Vec<LabelledPoint>,
    pub objects: Vec<EvalObject>,
    pub trajectory: Vec<matmap_data::trajectory::StampedPose>,
    pub frames_used: usize,
    /// Where the points came from, for the report.
    pub source: GroundTruthSource,
}

/// Which ground truth a map was scored against.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GroundTruthSource {
    /// A labelled PLY (a sequence's `ground_truth.ply` or a file given directly).
    LabelledPly,
    /// The sequence's label images back-projected with its measured depth.
    BackProjected,
}

/// The name a sequence folder's exact-geometry ground truth has.
pub const GROUND_TRUTH_PLY: &str = "ground_truth.ply";

/// Ground truth from a labelled PLY: objects are the instances' point sets (class from the
/// `class` property, material the majority of its points).
pub fn load_ground_truth_ply(path: &Path) -> Result<(Vec<LabelledPoint>, Vec<EvalObject>)> {
    let cloud = matmap_mapping::ply::read_ply(path)?;
    let mut points = Vec::with_capacity(cloud.points.len());
    // Per instance: its points, its material votes and its class index.
    type Instance = (Vec<[f32; 3]>, [usize; 11], u16);
    let mut by_instance: std::collections::BTreeMap<i32, Instance> = Default::default();
    for i in 0..cloud.points.len() {
        let (m, inst) = (cloud.material[i], cloud.instance[i]);
        if inst > 0 && m > 10 {
            return Err(EvalError::invalid(
                path,
                format!("vertex {i}: instance {inst} has no material (255); object points need one"),
            ));
        }
        let material = if inst > 0 { m } else { Material::Unlabeled.index() };
        points.push(LabelledPoint { p: cloud.points[i], material });
        if inst > 0 {
            let e = by_instance.entry(inst).or_insert_with(|| (Vec::new(), [0; 11], cloud.class[i]));
            e.0.push(cloud.points[i]);
            e.1[m as usize] += 1;
        }
    }
    if points.is_empty() {
        return Err(EvalError::invalid(path, "the ground-truth cloud has no vertices"));
    }
    let objects = by_instance
        .into_values()
        .filter_map(|(pts, votes, class)| {
            let m = (0..11).max_by_key(|&i| (votes[i], std::cmp::Reverse(i)))?;
            Some(EvalObject {
                class: cloud.classes.get(class as usize).cloned().unwrap_or_else(|| format!("class{class}")),
                material: Material::from_index(m as u8)?,
                aabb: Aabb::from_percentiles(&pts, 0.0, 1.0)?,
                score: 1.0,
                points: Vec::new(),
            })
        })
        .collect();
    Ok((points, objects))
}

/// The ground truth of `path`: a labelled PLY file; or a sequence folder, whose
/// [`GROUND_TRUTH_PLY`] is used when present (`back_project` false) and its label images
/// otherwise. A sequence's `groundtruth.txt` is the trajectory the map is aligned with; a PLY
/// given alone has none (the map must then already be in its frame).
pub fn load_ground_truth(
    path: &Path,
    frame_stride: usize,
    pixel_stride: u32,
    back_project: bool,
) -> Result<GroundTruthMap> {
    let ply = path.join(GROUND_TRUTH_PLY);
    let (ply, trajectory) = if path.is_file() {
        (path.to_path_buf(), Vec::new())
    } else if !back_project && ply.is_file() {
        let sequence = TumSequence::open(path, &TumOptions::default())?;
        let trajectory = sequence
            .groundtruth()
            .filter(|g| !g.is_empty())
            .ok_or_else(|| {
                EvalError::invalid(path, "no groundtruth.txt: cannot align the map to the ground truth")
            })?
            .to_vec();
        (ply, trajectory)
    } else {
        return back_projected(path, frame_stride, pixel_stride);
    };
    let (points, objects) = load_ground_truth_ply(&ply)?;
    Ok(GroundTruthMap { points, objects, trajectory, frames_used: 0, source: GroundTruthSource::LabelledPly })
}

fn list_by_stamp(path: &Path) -> Result<HashMap<i64, std::path::PathBuf>> {
    let root = path.parent().unwrap_or(Path::new("."));
    let mut out = HashMap::new();
    for e in tum_text::read_list(path)? {
        let f = e
            .fields
            .first()
            .ok_or_else(|| EvalError::invalid(path, format!("line {}: no file name", e.line)))?;
        out.insert(stamp_key(e.timestamp), root.join(f));
    }
    Ok(out)
}

/// Stamps are written with 6 decimals: key them at microseconds.
fn stamp_key(t: f64) -> i64 {
    (t * 1e6).round() as i64
}

fn read_instances(path: &Path) -> Result<ImageBuffer<Luma<u16>, Vec<u16>>> {
    let bytes = std::fs::read(path).map_err(|e| EvalError::io(path, e))?;
    match image_io::decode(&bytes, path)? {
        DynamicImage::ImageLuma16(i) => Ok(i),
        other => Err(DataError::image(
            path,
            format!("expected a 16-bit instance image, found {:?}", other.color()),
        )
        .into()),
    }
}

/// Every `frame_stride`-th frame's labelled pixels (pixel stride `pixel_stride`), back-projected
/// with the measured depth.
fn back_projected(seq: &Path, frame_stride: usize, pixel_stride: u32) -> Result<GroundTruthMap> {
    let sequence = TumSequence::open(seq, &TumOptions::default())?;
    let cam = matmap_data::RgbdSource::camera(&sequence);
    let gt = sequence
        .groundtruth()
        .filter(|g| !g.is_empty())
        .ok_or_else(|| {
            EvalError::invalid(seq, "no groundtruth.txt: cannot evaluate a map without ground-truth poses")
        })?
        .to_vec();
    let labels = list_by_stamp(&seq.join("labels.txt"))?;
    let instances = list_by_stamp(&seq.join("instances.txt"))?;
    let objects_path = seq.join("objects.json");
    let text = std::fs::read_to_string(&objects_path).map_err(|e| EvalError::io(&objects_path, e))?;
    let objs: Vec<GtObjectJson> =
        serde_json::from_str(&text).map_err(|e| EvalError::invalid(&objects_path, e.to_string()))?;
    let mut seen = std::collections::HashSet::new();
    let mut gt_sorted = gt.clone();
    gt_sorted.sort_by(|a, b| a.timestamp.total_cmp(&b.timestamp));
    let mut points = Vec::new();
    let mut frames_used = 0;
    for i in (0..sequence.len()).step_by(frame_stride.max(1)) {
        let frame = sequence.read_frame(i)?;
        let key = stamp_key(frame.timestamp);
        let (Some(lp), Some(ip)) = (labels.get(&key), instances.get(&key)) else { continue };
        let j = gt_sorted.partition_point(|p| p.timestamp < frame.timestamp);
        let pose = [j.checked_sub(1), (j < gt_sorted.len()).then_some(j)]
            .into_iter()
            .flatten()
            .map(|k| &gt_sorted[k])
            .filter(|p| (p.timestamp - frame.timestamp).abs() <= 0.02)
            .min_by(|a, b| {
                (a.timestamp - frame.timestamp).abs().total_cmp(&(b.timestamp - frame.timestamp).abs())
            });
        let Some(pose) = pose else { continue };
        let lab = image_io::read_gray8(lp)?;
        let ins = read_instances(ip)?;
        if lab.dimensions() != (frame.width(), frame.height()) || ins.dimensions() != lab.dimensions() {
            return Err(EvalError::invalid(lp, "label/instance image size differs from the RGB frame"));
        }
        frames_used += 1;
        for v in (0..frame.height()).step_by(pixel_stride as usize) {
            for u in (0..frame.width()).step_by(pixel_stride as usize) {
                let (inst, m) = (ins.get_pixel(u, v)[0], lab.get_pixel(u, v)[0]);
                let Some(z) = frame.depth_at(u, v) else { continue };
                let material = if inst == 0 || m > 10 { Material::Unlabeled.index() } else { m };
                if inst != 0 {
                    seen.insert(inst as u32);
                }
                let c = cam.back_project(u as f64, v as f64, z as f64);
                let w = pose.world_from_camera * Point3::new(c[0], c[1], c[2]);
                points.push(LabelledPoint { p: [w.x as f32, w.y as f32, w.z as f32], material });
            }
        }
    }
    if frames_used == 0 {
        return Err(EvalError::invalid(seq, "no frame has labels, instances and a ground-truth pose"));
    }
    // Only objects the camera saw count: the others cannot be mapped.
    let objects = objs
        .into_iter()
        .filter(|o| seen.contains(&o.id))
        .map(|o| EvalObject {
            class: o.class,
            material: o.material,
            aabb: Aabb::new(o.aabb_min, o.aabb_max),
            score: 1.0,
            points: Vec::new(),
        })
        .collect();
    Ok(GroundTruthMap {
        points,
        objects,
        trajectory: gt,
        frames_used,
        source: GroundTruthSource::BackProjected,
    })
}
