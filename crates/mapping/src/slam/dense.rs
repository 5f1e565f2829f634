//! Dense coloured map from keyframes (issue 6): each keyframe keeps a sub-sampled set of its
//! pixels with valid depth, in its own camera frame; the world cloud is rebuilt from the
//! *current* keyframe poses and voxel-filtered. Because the points live in keyframe frames, the
//! cloud follows every bundle adjustment (and erased keyframes follow their parent), unlike
//! ORB-SLAM2's point-cloud fork, which transforms points once at insertion and never again.

use std::collections::HashMap;
use std::path::Path;

use matmap_data::frame::{Camera, RgbdFrame};
use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

use super::map::{KeyFrameId, Map};

/// Dense-map settings (`[dense]` in `configs/slam.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DenseConfig {
    /// Take every `pixel_step`-th pixel in both directions.
    pub pixel_step: usize,
    /// Ignore depth beyond this (metres): far depth is noisy.
    pub max_depth: f32,
    /// Voxel edge (metres) of the output filter; one averaged point per voxel.
    pub voxel_size: f64,
}

/// A coloured point in the map frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColouredPoint {
    pub position: Vector3<f32>,
    pub colour: [u8; 3],
}

#[derive(Debug, Clone, Default)]
pub struct DenseMap {
    clouds: Vec<(KeyFrameId, Vec<ColouredPoint>)>,
}

impl DenseMap {
    /// Stores the sub-sampled pixels of keyframe `kf`'s RGB-D frame (camera coordinates).
    pub fn add_keyframe(&mut self, kf: KeyFrameId, rgbd: &RgbdFrame, camera: &Camera, cfg: &DenseConfig) {
        let step = cfg.pixel_step.max(1);
        let mut pts = Vec::new();
        for v in (0..rgbd.height()).step_by(step) {
            for u in (0..rgbd.width()).step_by(step) {
                let Some(z) = rgbd.depth_at(u, v) else { continue };
                if z > cfg.max_depth {
                    continue;
                }
                let p = camera.back_project(u as f64, v as f64, z as f64);
                pts.push(ColouredPoint {
                    position: Vector3::new(p[0] as f32, p[1] as f32, p[2] as f32),
                    colour: rgbd.rgb.get_pixel(u, v).0,
                });
            }
        }
        self.clouds.push((kf, pts));
    }

    /// The world cloud from the map's current keyframe poses, voxel-filtered.
    pub fn cloud(&self, map: &Map, cfg: &DenseConfig) -> Vec<ColouredPoint> {
        let mut voxels: HashMap<[i64; 3], ([f64; 3], [u32; 3], u32)> = HashMap::new();
        for (kf, pts) in &self.clouds {
            let (t_rg, good) = map.resolve_reference(*kf);
            let t_wc = (t_rg * map.keyframes[good].pose).inverse();
            for p in pts {
                let w = t_wc * Point3::new(p.position.x as f64, p.position.y as f64, p.position.z as f64);
                let key = [
                    (w.x / cfg.voxel_size).floor() as i64,
                    (w.y / cfg.voxel_size).floor() as i64,
                    (w.z / cfg.voxel_size).floor() as i64,
                ];
                let e = voxels.entry(key).or_insert(([0.0; 3], [0; 3], 0));
                for k in 0..3 {
                    e.0[k] += w[k];
                    e.1[k] += p.colour[k] as u32;
                }
                e.2 += 1;
            }
        }
        let mut keys: Vec<[i64; 3]> = voxels.keys().copied().collect();
        keys.sort_unstable();
        keys.iter()
            .map(|k| {
                let (s, c, n) = voxels[k];
                let nf = n as f64;
                ColouredPoint {
                    position: Vector3::new((s[0] / nf) as f32, (s[1] / nf) as f32, (s[2] / nf) as f32),
                    colour: [(c[0] / n) as u8, (c[1] / n) as u8, (c[2] / n) as u8],
                }
            })
            .collect()
    }
}

/// Writes a cloud as binary little-endian PLY (`float x y z; uchar red green blue`), atomically.
pub fn write_ply(path: &Path, points: &[ColouredPoint]) -> matmap_data::Result<()> {
    let header = format!(
        "ply\nformat binary_little_endian 1.0\ncomment matmap slam dense keyframe cloud\nelement vertex {}\n\
         property float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\n\
         property uchar blue\nend_header\n",
        points.len()
    );
    let mut bytes = Vec::with_capacity(header.len() + points.len() * 15);
    bytes.extend_from_slice(header.as_bytes());
    for p in points {
        for v in [p.position.x, p.position.y, p.position.z] {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        bytes.extend_from_slice(&p.colour);
    }
    matmap_data::fsutil::write_atomic(path, &bytes)
}
