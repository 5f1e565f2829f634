//! The semantic map SM (paper Algorithm 1): keyframes' coloured points, the objects seen in them,
//! and the per-point material/object labels that VOXM + MSCC + propagation give.
//!
//! Points are stored per keyframe in the camera frame, so when SLAM corrects poses (bundle
//! adjustment, loop closure) [`SemanticMap::update_poses`] re-projects the whole map and the labels
//! follow; new keyframes are added incrementally.

use std::time::Instant;

use matmap_data::detections::Detection;
use matmap_data::{Camera, Material, RgbdFrame};
use nalgebra::Isometry3;
use serde::Serialize;

use super::aabb::Aabb;
use super::config::MappingConfig;
use super::fusion::{FusedMaterial, ObjectTrack, Observation, associate};
use super::lift::{lift_detection, transform_points};
use super::mscc::mscc;
use super::voxel::PointGrid;
use super::voxm::voxm;

#[derive(Debug, Clone)]
pub struct Keyframe {
    pub timestamp: f64,
    pub pose: Isometry3<f64>,
    pub points_cam: Vec<[f32; 3]>,
    pub colours: Vec<[u8; 3]>,
}

/// One object of the finished map (`objects.json`, SPEC §5).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct MapObject {
    pub id: i32,
    pub class: String,
    pub material: Material,
    pub material_confidence: f32,
    pub centroid: [f32; 3],
    pub aabb_min: [f32; 3],
    pub aabb_max: [f32; 3],
    /// Extent of the labelled points in metres (x, y, z).
    pub size: [f32; 3],
    pub points: usize,
    pub observations: usize,
    /// Fused distribution over the 11 labels (ten materials + other).
    pub material_distribution: Vec<f32>,
}

/// The labelled point cloud: every point with a material, an instance and a class.
#[derive(Debug, Clone, Default)]
pub struct LabelledCloud {
    pub points: Vec<[f32; 3]>,
    pub colours: Vec<[u8; 3]>,
    /// Material index per point (255 = unlabelled).
    pub material: Vec<u8>,
    /// Object id per point (0 = none).
    pub instance: Vec<i32>,
    /// Index into `classes` per point (0 = none).
    pub class: Vec<u16>,
    pub classes: Vec<String>,
    pub objects: Vec<MapObject>,
}

/// Milliseconds spent in the paper's two mapping stages for one update.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageTimes {
    pub voxm_ms: f64,
    pub propagation_ms: f64,
}

#[derive(Debug, Clone)]
pub struct SemanticMap {
    pub config: MappingConfig,
    pub camera: Camera,
    pub keyframes: Vec<Keyframe>,
    pub tracks: Vec<ObjectTrack>,
    classes: Vec<String>,
    grid: PointGrid,
}

impl SemanticMap {
    pub fn new(config: MappingConfig, camera: Camera) -> Self {
        let grid = PointGrid::new(config.cloud.point_voxel);
        SemanticMap {
            config,
            camera,
            keyframes: Vec::new(),
            tracks: Vec::new(),
            classes: vec!["none".into()],
            grid,
        }
    }

    /// Rebuilds a map from saved keyframes and objects (`--resume`).
    pub fn restore(
        config: MappingConfig,
        camera: Camera,
        keyframes: Vec<Keyframe>,
        tracks: Vec<ObjectTrack>,
        classes: Vec<String>,
    ) -> Self {
        let mut map = SemanticMap::new(config, camera);
        map.keyframes = keyframes;
        map.tracks = tracks;
        if !classes.is_empty() {
            map.classes = classes;
        }
        let poses: Vec<Isometry3<f64>> = map.keyframes.iter().map(|k| k.pose).collect();
        map.update_poses(&poses);
        map
    }

    /// Object class names; index 0 is `none`.
    pub fn classes(&self) -> &[String] {
        &self.classes
    }

    /// Adds a keyframe with its pose (camera → map) and its frame's detections (Algorithm 1's
    /// loop body up to "Generate a sparse 3D point cloud").
    pub fn add_keyframe(&mut self, frame: &RgbdFrame, pose: Isometry3<f64>, detections: &[Detection]) {
        let c = &self.config.cloud;
        let (mut pts, mut cols) = (Vec::new(), Vec::new());
        for v in (0..frame.height()).step_by(c.pixel_stride as usize) {
            for u in (0..frame.width()).step_by(c.pixel_stride as usize) {
                if let Some(z) = frame.depth_at(u, v).filter(|z| *z >= c.min_depth && *z <= c.max_depth) {
                    let p = self.camera.back_project(u as f64, v as f64, z as f64);
                    pts.push([p[0] as f32, p[1] as f32, p[2] as f32]);
                    cols.push(frame.rgb.get_pixel(u, v).0);
                }
            }
        }
        for (p, col) in transform_points(&pts, &pose).into_iter().zip(&cols) {
            self.grid.insert(p, *col);
        }
        let kf = self.keyframes.len();
        self.keyframes.push(Keyframe { timestamp: frame.timestamp, pose, points_cam: pts, colours: cols });
        let poses: Vec<Isometry3<f64>> = self.keyframes.iter().map(|k| k.pose).collect();
        for d in detections {
            let Some(lifted) = lift_detection(frame, &self.camera, d.bbox, &self.config.lift) else {
                continue;
            };
            let Some(b) = lifted.world_box(&pose, &self.config.lift) else { continue };
            if !self.classes.contains(&d.class) {
                self.classes.push(d.class.clone());
            }
            let obs = Observation {
                keyframe: kf,
                lifted,
                score: d.score,
                material: d.material,
                probs: d.material_probs.clone(),
            };
            match associate(&self.tracks, &d.class, &b, &self.config.fusion) {
                Some(i) => {
                    self.tracks[i].observations.push(obs);
                    self.tracks[i].recompute_box(&poses, &self.config.lift);
                }
                None => {
                    let id = self.tracks.len() as i32 + 1;
                    self.tracks.push(ObjectTrack {
                        id,
                        class: d.class.clone(),
                        observations: vec![obs],
                        world_box: b,
                    });
                }
            }
        }
    }

    /// Replaces keyframe poses after SLAM optimised them and re-projects points and boxes.
    pub fn update_poses(&mut self, poses: &[Isometry3<f64>]) {
        for (k, p) in self.keyframes.iter_mut().zip(poses) {
            k.pose = *p;
        }
        self.grid = PointGrid::new(self.config.cloud.point_voxel);
        for k in &self.keyframes {
            for (p, c) in transform_points(&k.points_cam, &k.pose).into_iter().zip(&k.colours) {
                self.grid.insert(p, *c);
            }
        }
        let all: Vec<Isometry3<f64>> = self.keyframes.iter().map(|k| k.pose).collect();
        for t in &mut self.tracks {
            t.recompute_box(&all, &self.config.lift);
        }
    }

    pub fn num_points(&self) -> usize {
        self.grid.len()
    }

    /// Runs VOXM, MSCC and label propagation over the current map.
    pub fn label(&self) -> (LabelledCloud, StageTimes) {
        let t0 = Instant::now();
        let (points, colours) = self.grid.points();
        let live: Vec<&ObjectTrack> = self
            .tracks
            .iter()
            .filter(|t| t.observations.len() >= self.config.fusion.min_observations)
            .collect();
        let boxes: Vec<(usize, Aabb)> = live.iter().enumerate().map(|(i, t)| (i, t.world_box)).collect();
        let vm = voxm(&points, &colours, &boxes, &self.config.voxm);
        let t1 = Instant::now();
        let (cluster, object) = mscc(&vm, &self.config.mscc);
        let fused: Vec<FusedMaterial> = live.iter().map(|t| t.fuse(&self.config.fusion)).collect();
        let n = points.len();
        let mut cloud = LabelledCloud {
            material: vec![Material::Unlabeled.index(); n],
            instance: vec![0; n],
            class: vec![0; n],
            classes: self.classes.clone(),
            ..Default::default()
        };
        for (v, &c) in vm.voxels.iter().zip(&cluster) {
            if let Some(o) = object[c] {
                let class = self.classes.iter().position(|x| *x == live[o].class).unwrap_or(0) as u16;
                for &i in &v.points {
                    cloud.material[i] = fused[o].material.index();
                    cloud.instance[i] = live[o].id;
                    cloud.class[i] = class;
                }
            }
        }
        cloud.objects = live
            .iter()
            .zip(&fused)
            .filter_map(|(t, f)| {
                let pts: Vec<[f32; 3]> =
                    (0..n).filter(|&i| cloud.instance[i] == t.id).map(|i| points[i]).collect();
                let b = Aabb::from_percentiles(&pts, 0.0, 1.0)?;
                let centroid =
                    std::array::from_fn(|k| pts.iter().map(|p| p[k]).sum::<f32>() / pts.len() as f32);
                Some(MapObject {
                    id: t.id,
                    class: t.class.clone(),
                    material: f.material,
                    material_confidence: f.confidence,
                    centroid,
                    aabb_min: b.min,
                    aabb_max: b.max,
                    size: b.size(),
                    points: pts.len(),
                    observations: t.observations.len(),
                    material_distribution: f.distribution.to_vec(),
                })
            })
            .collect();
        cloud.points = points;
        cloud.colours = colours;
        let t2 = Instant::now();
        (cloud, StageTimes { voxm_ms: ms(t1 - t0), propagation_ms: ms(t2 - t1) })
    }
}

fn ms(d: std::time::Duration) -> f64 {
    d.as_secs_f64() * 1e3
}
