//! The semantic map SM (paper Algorithm 1): keyframes' coloured points, the objects seen in them,
//! and the per-point material/object labels that VOXM + MSCC + propagation give.
//!
//! Points are stored per keyframe in the camera frame, so when SLAM corrects poses (bundle
//! adjustment, loop closure) [`SemanticMap::update_poses`] moves the points of every keyframe whose
//! pose changed by more than `[propagation] pose_translation` / `pose_rotation_deg` and the labels
//! follow.
//!
//! Labelling is incremental: [`SemanticMap::update`] (once per keyframe) hands VOXM only the
//! dense-map cells that changed since the last update and the boxes that appeared or moved, and
//! MSCC only the blocks VOXM changed (see `voxm` and `mscc`); the result equals a recompute from
//! scratch ([`SemanticMap::reset_labels`] + `update`). [`SemanticMap::cloud`] expands the per-voxel
//! labels to the labelled point cloud when the map is written.

use std::collections::{BTreeMap, HashMap};
use std::time::Instant;

use rayon::prelude::*;

use matmap_data::detections::Detection;
use matmap_data::labelled_ply::{NO_TOP, TopMaterials};
use matmap_data::{Camera, Material, RgbdFrame};
use nalgebra::Isometry3;
use serde::Serialize;

use super::aabb::Aabb;
pub use super::cloud::MappedKeyframe;
use super::cloud::{BACKGROUND, KeyframeCloud, SavedCell, sample_frame};
use super::config::{LiftMethod, MappingConfig, PropagationMode};
use super::fusion::{BoxCache, FusedMaterial, ObjectTrack, Observation, associate};
use super::lift::{Lift, lift_detection};
use super::mscc::Mscc;
use super::planes::{find_planes, sample_grid};
use super::room_planes::RoomPlanes;
use super::room_planes::on_surfaces;
use super::segment::BoxContext;
use super::up::up_from_cameras;
use super::voxel::{VoxelKey, centre_of, key_of};
use super::voxm::VoxelMap;

/// One object of the finished map (`objects.json`, docs/formats.md).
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
    /// Probability of each point's label: with `evidence` propagation the share of the votes
    /// around it that went to its object (to background when it has none); 1 otherwise, where no
    /// per-point evidence is kept.
    pub confidence: Vec<f32>,
    /// Per point its three most probable materials (`map.ply`'s `top1_material` …): with
    /// `evidence` propagation, P(m) = Σ over the objects voted for around the point of their share
    /// of the votes × their fused probability of m; otherwise its object's fused distribution.
    /// Empty: each point's own material at its confidence.
    pub top: Vec<TopMaterials>,
    pub objects: Vec<MapObject>,
}

/// Milliseconds spent per stage (see `matmap_data::profile`) since the previous update: `cloud` adding
/// keyframe points to the dense map, `voxm` lifting boxes + VOXM, `propagation` associating boxes
/// with objects + MSCC + propagation.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageTimes {
    pub cloud_ms: f64,
    pub voxm_ms: f64,
    pub propagation_ms: f64,
}

/// What `map.state` keeps of a map ([`SemanticMap::restore`]).
pub struct SavedMap {
    pub keyframes: Vec<MappedKeyframe>,
    /// How many of the first keyframes have settled (they hold no points).
    pub settled_keyframes: usize,
    /// The dense map's cells, once keyframes have settled.
    pub cells: Vec<(VoxelKey, SavedCell)>,
    pub tracks: Vec<ObjectTrack>,
    pub classes: Vec<String>,
    pub room_planes: RoomPlanes,
}

#[derive(Debug, Clone)]
pub struct SemanticMap {
    pub config: MappingConfig,
    pub camera: Camera,
    /// The keyframes' dense cloud that the labels are computed on.
    pub cloud: KeyframeCloud,
    pub tracks: Vec<ObjectTrack>,
    classes: Vec<String>,
    voxels: VoxelMap,
    mscc: Mscc,
    /// `per-box` propagation: the object of each dense-map cell inside a box.
    per_box: HashMap<VoxelKey, usize>,
    /// Dense-map cells changed since the last [`SemanticMap::update`] (with repeats: one per
    /// point added or removed; sorted and deduplicated by the update).
    changed_cells: Vec<VoxelKey>,
    /// Each track's sorted inlier points (see [`ObjectTrack::recompute_box`]).
    box_caches: Vec<BoxCache>,
    /// Time spent by `add_keyframe` since the last update, reported with it.
    pending: StageTimes,
    /// Each track's box as the last update used it (`None`: not live then).
    used_boxes: Vec<Option<Aabb>>,
    /// The floor and walls seen so far, support for every box.
    room_planes: RoomPlanes,
}

impl SemanticMap {
    pub fn new(config: MappingConfig, camera: Camera) -> Self {
        SemanticMap {
            cloud: KeyframeCloud::with_config(&config.cloud, &config.tsdf),
            voxels: VoxelMap::new(config.voxm.voxel),
            mscc: Mscc::new(&config.mscc),
            config,
            camera,
            tracks: Vec::new(),
            classes: vec!["none".into()],
            per_box: HashMap::new(),
            changed_cells: Vec::new(),
            pending: StageTimes::default(),
            box_caches: Vec::new(),
            used_boxes: Vec::new(),
            room_planes: RoomPlanes::default(),
        }
    }

    /// Rebuilds a map from saved keyframes, cells and objects (`--resume`); the next
    /// [`SemanticMap::update`] labels it from scratch.
    pub fn restore(config: MappingConfig, camera: Camera, saved: SavedMap) -> Self {
        let SavedMap { keyframes, settled_keyframes, cells, tracks, classes, room_planes } = saved;
        let mut map = SemanticMap::new(config, camera);
        map.room_planes = room_planes;
        map.cloud =
            KeyframeCloud::restore(&map.config.cloud, &map.config.tsdf, keyframes, settled_keyframes, cells);
        map.tracks = tracks;
        if !classes.is_empty() {
            map.classes = classes;
        }
        let poses = map.cloud.poses();
        for t in &mut map.tracks {
            t.recompute_box(&poses, &map.config.lift, &mut BoxCache::default());
        }
        map.reset_labels();
        map
    }

    /// Forgets every incremental result: the next [`SemanticMap::update`] recomputes VOXM, MSCC
    /// and propagation over the whole map.
    pub fn reset_labels(&mut self) {
        self.voxels = VoxelMap::new(self.config.voxm.voxel);
        self.mscc = Mscc::new(&self.config.mscc);
        self.per_box.clear();
        self.used_boxes.clear();
        self.changed_cells = self.cloud.grid.cells.keys().copied().collect();
    }

    /// Object class names; index 0 is `none`.
    pub fn classes(&self) -> &[String] {
        &self.classes
    }

    /// Adds a keyframe with its pose (camera → map) and its frame's detections (Algorithm 1's
    /// loop body up to "Generate a sparse 3D point cloud"). Its time is reported by the next
    /// [`SemanticMap::update`]: the points as `cloud`, the lifting of the boxes as `voxm`, their
    /// association with the map's objects as `propagation`.
    pub fn add_keyframe(&mut self, frame: &RgbdFrame, pose: Isometry3<f64>, detections: &[Detection]) {
        let t0 = Instant::now();
        let transparent: Vec<bool> =
            detections.iter().map(|d| self.config.lift.transparent_materials.contains(&d.material)).collect();
        let see_through: Vec<[f32; 4]> =
            detections.iter().zip(&transparent).filter(|(_, t)| **t).map(|(d, _)| d.bbox).collect();
        let samples = sample_frame(frame, &self.camera, &self.config.cloud, &see_through);
        self.pending.cloud_ms += ms(t0.elapsed());
        let kf = self.cloud.keyframes.len();
        let poses: Vec<Isometry3<f64>> = self.cloud.poses().into_iter().chain([pose]).collect();
        // Support planes and lifting read only the frame: all boxes at once (rayon); association
        // is sequential.
        let t1 = Instant::now();
        let depth_range = (self.config.cloud.min_depth, self.config.cloud.max_depth);
        let planes = match self.config.lift.method {
            LiftMethod::Segment => {
                find_planes(frame, &self.camera, self.config.lift.stride, depth_range, &self.config.support)
            }
            LiftMethod::DepthMode => sample_grid(frame, &self.camera, self.config.lift.stride, depth_range),
        };
        let boxes: Vec<[f32; 4]> = detections.iter().map(|d| d.bbox).collect();
        let surfaces_before = self.room_planes.sample_surfaces(&self.config.support);
        let room =
            self.room_planes.observe(&planes, &boxes, &pose, up_from_cameras(&poses), &self.config.support);
        if self.room_planes.sample_surfaces_moved(&surfaces_before, &self.config.support) {
            self.recheck_room_surfaces();
        }
        let on_room = self.room_planes.on_room(&planes, &pose, &self.config.support);
        let lifted: Vec<Option<(Lift, Aabb)>> = detections
            .par_iter()
            .zip(&transparent)
            .map(|(d, &transparent)| {
                let ctx = BoxContext {
                    room: &room,
                    on_room: &on_room,
                    planar: self.config.support.planar_classes.contains(&d.class),
                    rgb: Some(&frame.rgb),
                    transparent,
                };
                let lift = lift_detection(&planes, d.bbox, ctx, &self.config.lift, &self.config.support)?;
                let world_box = lift.detection.world_box(&pose, &self.config.lift)?;
                Some((lift, world_box))
            })
            .collect();
        self.pending.voxm_ms += ms(t1.elapsed());
        let t2 = Instant::now();
        // (box area, track, samples) of every lifted box, for the evidence mask.
        let mut masks: Vec<(f32, usize, Vec<usize>)> = Vec::new();
        for (d, lifted) in detections.iter().zip(lifted) {
            let Some((lift, b)) = lifted else { continue };
            if !self.classes.contains(&d.class) {
                self.classes.push(d.class.clone());
            }
            let obs = Observation {
                keyframe: kf,
                lifted: lift.detection,
                score: d.score,
                material: d.material,
                probs: d.material_probs.clone(),
            };
            let track = match associate(&self.tracks, &d.class, &b, &self.config.fusion) {
                Some(i) => {
                    self.tracks[i].observations.push(obs);
                    self.box_caches.resize_with(self.tracks.len(), BoxCache::default);
                    self.tracks[i].recompute_box(&poses, &self.config.lift, &mut self.box_caches[i]);
                    i
                }
                None => {
                    let id = self.tracks.len() as i32 + 1;
                    self.tracks.push(ObjectTrack {
                        id,
                        class: d.class.clone(),
                        observations: vec![obs],
                        world_box: b,
                    });
                    self.tracks.len() - 1
                }
            };
            let area = (d.bbox[2] - d.bbox[0]) * (d.bbox[3] - d.bbox[1]);
            masks.push((area, track, lift.samples));
        }
        // Larger boxes first, so a box nested in another (a mug on a desk) paints over it.
        masks.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        let mut mask = vec![BACKGROUND; planes.points.len()];
        for (_, track, samples) in &masks {
            for &i in samples {
                mask[i] = *track as u32 + 1;
            }
        }
        let labels =
            samples.pixels.iter().map(|&[u, v]| planes.index(u, v).map_or(BACKGROUND, |i| mask[i])).collect();
        self.pending.propagation_ms += ms(t2.elapsed());
        let t3 = Instant::now();
        let keyframe = MappedKeyframe {
            timestamp: frame.timestamp,
            world_from_camera: pose,
            points_cam: samples.points,
            colours: samples.colours,
            labels,
        };
        self.cloud.add(keyframe, &mut self.changed_cells);
        if self.config.cloud.live_keyframes > 0 {
            self.cloud.settle(self.config.cloud.live_keyframes);
        }
        self.pending.cloud_ms += ms(t3.elapsed());
    }

    /// The keyframes taken before a room surface was known saw it inside boxes without knowing it
    /// for support (the floor is found only once the camera poses say where up is): their points
    /// on it that carried an object label become background, and their observations lose the
    /// points on it (an observation left with fewer than `[lift] min_points` keeps its own).
    fn recheck_room_surfaces(&mut self) {
        let surfaces = self.room_planes.sample_surfaces(&self.config.support);
        if surfaces.is_empty() {
            return;
        }
        for i in 0..self.cloud.keyframes.len() {
            let k = &self.cloud.keyframes[i];
            let on = on_surfaces(&surfaces, &k.world_from_camera, &self.config.support);
            let labels: Vec<u32> = k
                .labels
                .iter()
                .zip(&k.points_cam)
                .map(|(&l, p)| if l != BACKGROUND && on(p) { BACKGROUND } else { l })
                .collect();
            if labels != k.labels {
                self.cloud.relabel(i, labels, &mut self.changed_cells);
            }
        }
        let poses = self.cloud.poses();
        self.box_caches.resize_with(self.tracks.len(), BoxCache::default);
        for (t, cache) in self.tracks.iter_mut().zip(&mut self.box_caches) {
            let mut changed = false;
            for o in &mut t.observations {
                let on = on_surfaces(&surfaces, &poses[o.keyframe], &self.config.support);
                let kept: Vec<[f32; 3]> = o.lifted.points_cam.iter().copied().filter(|p| !on(p)).collect();
                if kept.len() < o.lifted.points_cam.len() && kept.len() >= self.config.lift.min_points {
                    o.lifted.points_cam = kept;
                    changed = true;
                }
            }
            if changed {
                *cache = BoxCache::default();
                t.recompute_box(&poses, &self.config.lift, cache);
            }
        }
    }

    /// Replaces keyframe poses after SLAM optimised them: the points of every keyframe whose pose
    /// moved by at least the `[propagation]` thresholds leave their old cells for new ones, and
    /// the boxes of the objects seen from those keyframes are recomputed.
    pub fn update_poses(&mut self, poses: &[Isometry3<f64>]) {
        // Re-placing points is work on the cloud: reported as `cloud` by the next update.
        let t0 = Instant::now();
        self.replace_points(poses);
        self.pending.cloud_ms += ms(t0.elapsed());
    }

    fn replace_points(&mut self, poses: &[Isometry3<f64>]) {
        let cfg = &self.config.propagation;
        let moved = self.cloud.move_keyframes(
            poses,
            cfg.pose_translation,
            cfg.pose_rotation_deg,
            &mut self.changed_cells,
        );
        if moved.is_empty() {
            return;
        }
        let all = self.cloud.poses();
        self.box_caches.resize_with(self.tracks.len(), BoxCache::default);
        for (t, cache) in self.tracks.iter_mut().zip(&mut self.box_caches) {
            if t.observations.iter().any(|o| moved.contains(&o.keyframe)) {
                t.recompute_box(&all, &self.config.lift, cache);
            }
        }
    }

    pub fn num_points(&self) -> usize {
        self.cloud.len()
    }

    /// The floor and walls found so far (saved with `map.state`).
    pub fn room_planes(&self) -> &RoomPlanes {
        &self.room_planes
    }

    /// The keyframes taken so far, with their points and current poses.
    pub fn keyframes(&self) -> &[MappedKeyframe] {
        &self.cloud.keyframes
    }

    /// Whether points or boxes changed since the last [`SemanticMap::update`].
    pub fn has_pending_changes(&self) -> bool {
        !self.changed_cells.is_empty() || self.used_boxes.len() != self.tracks.len()
    }

    fn is_live(&self, t: &ObjectTrack) -> bool {
        t.observations.len() >= self.config.fusion.min_observations
    }

    /// VOXM, MSCC and label propagation for what changed since the last call (paper §III-D, once
    /// per keyframe); returns the time of the paper's two stages.
    pub fn update(&mut self) -> StageTimes {
        let t0 = Instant::now();
        let boxes: Vec<(usize, Aabb)> = (0..self.tracks.len())
            .filter(|&i| self.is_live(&self.tracks[i]))
            .map(|i| (i, self.tracks[i].world_box))
            .collect();
        self.used_boxes.resize(self.tracks.len(), None);
        let mut regions = Vec::new();
        let mut now: Vec<Option<Aabb>> = vec![None; self.tracks.len()];
        for (i, b) in &boxes {
            now[*i] = Some(*b);
        }
        for (used, now) in self.used_boxes.iter_mut().zip(now) {
            if *used != now {
                regions.extend(*used);
                regions.extend(now);
                *used = now;
            }
        }
        let pending = std::mem::take(&mut self.pending);
        let mut cells: Vec<VoxelKey> = std::mem::take(&mut self.changed_cells);
        cells.sort_unstable();
        cells.dedup();
        match self.config.propagation.mode {
            PropagationMode::Mscc => {
                let change =
                    self.voxels.update(&self.cloud.grid, &cells, &boxes, &regions, &self.config.voxm);
                let t1 = Instant::now();
                self.mscc.update(&self.voxels, &change, &self.config.mscc);
                let t2 = Instant::now();
                StageTimes {
                    cloud_ms: pending.cloud_ms,
                    voxm_ms: pending.voxm_ms + ms(t1 - t0),
                    propagation_ms: pending.propagation_ms + ms(t2 - t1),
                }
            }
            PropagationMode::Evidence => {
                // The votes are kept up to date by the cloud; a cell's label is read from them
                // when the map is written.
                StageTimes {
                    cloud_ms: pending.cloud_ms,
                    voxm_ms: pending.voxm_ms,
                    propagation_ms: pending.propagation_ms + ms(t0.elapsed()),
                }
            }
            PropagationMode::PerBox => {
                // No voxels and no clusters: every point inside a box takes the smallest such box.
                self.per_box = self
                    .cloud
                    .grid
                    .cells
                    .iter()
                    .filter_map(|(k, c)| {
                        let p = c.mean();
                        boxes
                            .iter()
                            .filter(|(_, b)| b.contains(p))
                            .min_by(|a, b| a.1.volume().total_cmp(&b.1.volume()).then(a.0.cmp(&b.0)))
                            .map(|(i, _)| (*k, *i))
                    })
                    .collect();
                StageTimes {
                    cloud_ms: pending.cloud_ms,
                    voxm_ms: pending.voxm_ms,
                    propagation_ms: pending.propagation_ms + ms(t0.elapsed()),
                }
            }
        }
    }

    /// The object (track index) the last update gave to the dense-map cell `cell`, the
    /// probability of that label (of background when there is no object), and the cell's material
    /// probabilities over [`Material::WITH_OTHER`] (see [`LabelledCloud::top`]; `fused` per track).
    fn object_of_cell(
        &self,
        cell: &VoxelKey,
        fused: &[Option<FusedMaterial>],
    ) -> (Option<usize>, f32, [f32; 11]) {
        let own = |object: Option<usize>| {
            object.and_then(|o| fused.get(o).cloned().flatten()).map_or([0.0; 11], |f| f.distribution)
        };
        match self.config.propagation.mode {
            PropagationMode::Mscc => {
                let key = key_of(centre_of(*cell, self.cloud.grid.size), self.voxels.size);
                let object = self
                    .voxels
                    .index
                    .get(&key)
                    .and_then(|&vi| self.mscc.voxel_object.get(vi).copied().flatten());
                (object, 1.0, own(object))
            }
            PropagationMode::PerBox => {
                let object = self.per_box.get(cell).copied();
                (object, 1.0, own(object))
            }
            PropagationMode::Evidence => {
                let votes = self.cloud.votes_near(cell, self.config.propagation.evidence_radius);
                let object = votes.winner(self.config.propagation.background_weight, |t| {
                    self.tracks.get(t).is_some_and(|t| self.is_live(t))
                });
                let p = match object {
                    Some(o) => votes.share(o),
                    None if votes.is_empty() => 1.0,
                    None => votes.background_share(),
                };
                let mut materials = [0f32; 11];
                for &(label, _) in &votes.objects {
                    let track = label as usize - 1;
                    if let Some(Some(f)) = fused.get(track) {
                        let share = votes.share(track);
                        for (m, q) in materials.iter_mut().zip(f.distribution) {
                            *m += share * q;
                        }
                    }
                }
                (object, p, materials)
            }
        }
    }

    /// Per-voxel object labels of the last update, keyed by voxel (for comparing two maps).
    pub fn voxel_objects(&self) -> BTreeMap<VoxelKey, usize> {
        self.voxels
            .voxels
            .iter()
            .zip(&self.mscc.voxel_object)
            .filter_map(|(v, o)| o.map(|o| (v.key, o)))
            .collect()
    }

    /// The labelled point cloud and its objects, from the last [`SemanticMap::update`].
    pub fn cloud(&self) -> LabelledCloud {
        let keys = self.cloud.grid.sorted_keys();
        let n = keys.len();
        let fused: Vec<Option<FusedMaterial>> =
            self.tracks.iter().map(|t| self.is_live(t).then(|| t.fuse(&self.config.fusion))).collect();
        let class_of: Vec<u16> = self
            .tracks
            .iter()
            .map(|t| self.classes.iter().position(|x| *x == t.class).unwrap_or(0) as u16)
            .collect();
        let mut cloud = LabelledCloud {
            points: Vec::with_capacity(n),
            colours: Vec::with_capacity(n),
            material: vec![Material::Unlabeled.index(); n],
            instance: vec![0; n],
            class: vec![0; n],
            classes: self.classes.clone(),
            confidence: vec![1.0; n],
            top: vec![NO_TOP; n],
            objects: Vec::new(),
        };
        let mut members: Vec<Vec<usize>> = vec![Vec::new(); self.tracks.len()];
        for (i, k) in keys.iter().enumerate() {
            let cell = &self.cloud.grid.cells[k];
            cloud.points.push(cell.mean());
            cloud.colours.push(cell.colour());
            let (object, p, materials) = self.object_of_cell(k, &fused);
            cloud.confidence[i] = p;
            cloud.top[i] = top_materials(&materials);
            if let Some(o) = object
                && let Some(f) = &fused[o]
            {
                cloud.material[i] = f.material.index();
                cloud.instance[i] = self.tracks[o].id;
                cloud.class[i] = class_of[o];
                members[o].push(i);
            }
        }
        for (o, t) in self.tracks.iter().enumerate() {
            let Some(f) = &fused[o] else { continue };
            let pts: Vec<[f32; 3]> = members[o].iter().map(|&i| cloud.points[i]).collect();
            let Some(b) = Aabb::from_percentiles(&pts, 0.0, 1.0) else { continue };
            let centroid = std::array::from_fn(|k| pts.iter().map(|p| p[k]).sum::<f32>() / pts.len() as f32);
            cloud.objects.push(MapObject {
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
            });
        }
        cloud
    }

    /// [`SemanticMap::update`] then [`SemanticMap::cloud`].
    pub fn label(&mut self) -> (LabelledCloud, StageTimes) {
        let times = self.update();
        (self.cloud(), times)
    }
}

/// The three most probable of `p` (over [`Material::WITH_OTHER`]), most probable first (ties: the
/// lower index); zero probabilities are left out.
fn top_materials(p: &[f32; 11]) -> TopMaterials {
    let mut order: Vec<usize> = (0..p.len()).filter(|&m| p[m] > 0.0).collect();
    order.sort_by(|&a, &b| p[b].total_cmp(&p[a]).then(a.cmp(&b)));
    let mut top = NO_TOP;
    for (slot, &m) in top.iter_mut().zip(&order) {
        *slot = (Material::WITH_OTHER[m].index(), p[m].clamp(0.0, 1.0));
    }
    top
}

fn ms(d: std::time::Duration) -> f64 {
    d.as_secs_f64() * 1e3
}
