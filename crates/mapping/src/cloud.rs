//! The dense cloud of the keyframes, the one dense cloud of matmap: every keyframe keeps a
//! sub-sampled set of its pixels with valid depth in its own camera frame, placed in the map by
//! its current `world_from_camera` and averaged into cells of `[cloud] point_voxel`. Because the
//! points live in keyframe frames, the cloud follows every pose correction SLAM makes
//! ([`KeyframeCloud::move_keyframes`]); the semantic map labels it and `matmap slam --cloud`
//! writes it.

use std::collections::HashSet;

use matmap_data::{Camera, RgbdFrame};
use nalgebra::Isometry3;

use super::config::CloudConfig;
use super::lift::transform_points;
use super::voxel::{PointGrid, VoxelKey};

/// One keyframe's points, in its camera frame, and its pose.
#[derive(Debug, Clone)]
pub struct MappedKeyframe {
    pub timestamp: f64,
    pub world_from_camera: Isometry3<f64>,
    pub points_cam: Vec<[f32; 3]>,
    pub colours: Vec<[u8; 3]>,
}

/// The keyframes' points and the cell grid they are averaged into.
#[derive(Debug, Clone)]
pub struct KeyframeCloud {
    pub keyframes: Vec<MappedKeyframe>,
    pub grid: PointGrid,
}

/// Every `pixel_stride`-th pixel (in both directions) with depth in `[min_depth, max_depth]`,
/// back-projected into the camera frame, with its colour.
pub fn sample_frame(frame: &RgbdFrame, camera: &Camera, cfg: &CloudConfig) -> (Vec<[f32; 3]>, Vec<[u8; 3]>) {
    let (mut pts, mut cols) = (Vec::new(), Vec::new());
    for v in (0..frame.height()).step_by(cfg.pixel_stride as usize) {
        for u in (0..frame.width()).step_by(cfg.pixel_stride as usize) {
            if let Some(z) = frame.depth_at(u, v).filter(|z| *z >= cfg.min_depth && *z <= cfg.max_depth) {
                let p = camera.back_project(u as f64, v as f64, z as f64);
                pts.push([p[0] as f32, p[1] as f32, p[2] as f32]);
                cols.push(frame.rgb.get_pixel(u, v).0);
            }
        }
    }
    (pts, cols)
}

impl KeyframeCloud {
    pub fn new(point_voxel: f32) -> Self {
        KeyframeCloud { keyframes: Vec::new(), grid: PointGrid::new(point_voxel) }
    }

    /// The cloud of saved keyframes (a resumed map).
    pub fn restore(point_voxel: f32, keyframes: Vec<MappedKeyframe>) -> Self {
        let mut cloud = KeyframeCloud::new(point_voxel);
        let mut changed = Vec::new();
        for k in keyframes {
            cloud.add(k, &mut changed);
        }
        cloud
    }

    /// Adds a keyframe; the cells its points fall into are appended to `changed`. Returns its
    /// index.
    pub fn add(&mut self, keyframe: MappedKeyframe, changed: &mut Vec<VoxelKey>) -> usize {
        changed.reserve(keyframe.points_cam.len());
        for (p, c) in transform_points(&keyframe.points_cam, &keyframe.world_from_camera)
            .into_iter()
            .zip(&keyframe.colours)
        {
            changed.push(self.grid.insert(p, *c));
        }
        self.keyframes.push(keyframe);
        self.keyframes.len() - 1
    }

    /// Gives the keyframes the poses `poses` (one per keyframe, in order): the points of every
    /// keyframe whose pose moved by at least `min_translation` metres or `min_rotation_deg`
    /// degrees leave their old cells for new ones (both appended to `changed`). Returns the
    /// indices of the keyframes that moved.
    pub fn move_keyframes(
        &mut self,
        poses: &[Isometry3<f64>],
        min_translation: f64,
        min_rotation_deg: f64,
        changed: &mut Vec<VoxelKey>,
    ) -> HashSet<usize> {
        let mut moved = HashSet::new();
        for (i, (k, p)) in self.keyframes.iter_mut().zip(poses).enumerate() {
            let d = k.world_from_camera.inverse() * p;
            if d.translation.vector.norm() < min_translation
                && d.rotation.angle().to_degrees() < min_rotation_deg
            {
                continue;
            }
            for (q, c) in transform_points(&k.points_cam, &k.world_from_camera).into_iter().zip(&k.colours) {
                changed.push(self.grid.remove(q, *c));
            }
            k.world_from_camera = *p;
            for (q, c) in transform_points(&k.points_cam, &k.world_from_camera).into_iter().zip(&k.colours) {
                changed.push(self.grid.insert(q, *c));
            }
            moved.insert(i);
        }
        moved
    }

    /// Each keyframe's current pose.
    pub fn poses(&self) -> Vec<Isometry3<f64>> {
        self.keyframes.iter().map(|k| k.world_from_camera).collect()
    }

    /// Number of occupied cells (points of the written cloud).
    pub fn len(&self) -> usize {
        self.grid.len()
    }

    pub fn is_empty(&self) -> bool {
        self.grid.is_empty()
    }
}
