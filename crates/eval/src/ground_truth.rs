//! Ground truth for map evaluation from a synthetic sequence (docs/formats.md): per-pixel material labels
//! (`labels.txt` + `labels/<ts>.png`, 8-bit, 255 = none) and object ids (`instances.txt` +
//! `instances/<ts>.png`, 16-bit, 0 = none), back-projected with the sequence's depth and
//! ground-truth poses, plus the world-frame object boxes of `objects.json`.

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
    pub points: Vec<LabelledPoint>,
    pub objects: Vec<EvalObject>,
    pub trajectory: Vec<matmap_data::trajectory::StampedPose>,
    pub frames_used: usize,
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

/// Loads every `frame_stride`-th frame's labelled object pixels (pixel stride `pixel_stride`).
pub fn load_ground_truth(seq: &Path, frame_stride: usize, pixel_stride: u32) -> Result<GroundTruthMap> {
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
                if inst == 0 || m > 10 {
                    continue;
                }
                seen.insert(inst as u32);
                let c = cam.back_project(u as f64, v as f64, z as f64);
                let w = pose.world_from_camera * Point3::new(c[0], c[1], c[2]);
                points.push(LabelledPoint { p: [w.x as f32, w.y as f32, w.z as f32], material: m });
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
    Ok(GroundTruthMap { points, objects, trajectory: gt, frames_used })
}
