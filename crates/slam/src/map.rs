//! The sparse map (Mur-Artal et al. 2015, §III): keyframes, map points and the covisibility
//! graph. Each map point keeps its most distinctive descriptor, mean viewing direction and the
//! distance range over which ORB can see it (its scale-invariance region, §III-C); keyframes are
//! linked by the number of map points they share.
//!
//! Erased keyframes stay in the arena (flagged `bad`) with their pose relative to their parent,
//! so frames tracked against them still get a pose in the trajectory (ORB-SLAM does the same).

use std::collections::{BTreeMap, HashMap};

use matmap_data::frame::Camera;
use nalgebra::{Isometry3, Point3, Vector3};
use serde::{Deserialize, Serialize};

use super::bow::{BowVector, FeatureVector};
use super::frame::{Frame, KeyPointGrid};
use super::geometry::{camera_centre, renormalised};
use super::orb::{Descriptor, KeyPoint, ScalePyramid, hamming};

pub type KeyframeId = usize;
pub type MapPointId = usize;

/// Saved in map files (`map_file.rs`) without the fields rebuilt on load: the keypoint grid and
/// the BoW vectors.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Keyframe {
    pub id: KeyframeId,
    pub frame_id: usize,
    pub timestamp: f64,
    /// World → camera.
    pub camera_from_world: Isometry3<f64>,
    pub camera: Camera,
    pub bf: f64,
    pub keypoints: Vec<KeyPoint>,
    pub descriptors: Vec<Descriptor>,
    pub depth: Vec<f32>,
    pub u_right: Vec<f32>,
    pub map_points: Vec<Option<MapPointId>>,
    #[serde(skip)]
    pub grid: KeyPointGrid,
    /// Covisibility weights: shared map points with each connected keyframe.
    pub covisible: HashMap<KeyframeId, usize>,
    /// Spanning-tree parent (the most covisible keyframe at insertion).
    pub parent: Option<KeyframeId>,
    pub bad: bool,
    /// For an erased keyframe: its pose relative to its parent, `T_c,parent`.
    pub t_cp: Option<Isometry3<f64>>,
    #[serde(skip)]
    pub bow: BowVector,
    #[serde(skip)]
    pub features: FeatureVector,
}

impl Keyframe {
    pub fn centre(&self) -> Vector3<f64> {
        camera_centre(&self.camera_from_world)
    }
    /// Keypoint `i` in world coordinates, when it has depth.
    pub fn point_world(&self, i: usize) -> Option<Vector3<f64>> {
        let z = self.depth[i] as f64;
        (z > 0.0).then(|| {
            let k = &self.keypoints[i];
            let pc = Point3::from(self.camera.back_project(k.x as f64, k.y as f64, z));
            self.camera_from_world.inverse_transform_point(&pc).coords
        })
    }
    pub fn n_tracked(&self, map: &Map, min_obs: usize) -> usize {
        self.map_points
            .iter()
            .flatten()
            .filter(|&&m| !map.points[m].bad && map.points[m].observations.len() >= min_obs)
            .count()
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MapPoint {
    pub id: MapPointId,
    pub position: Vector3<f64>,
    pub descriptor: Descriptor,
    /// Mean unit viewing direction (point minus camera centre) over its observations.
    pub normal: Vector3<f64>,
    pub min_distance: f64,
    pub max_distance: f64,
    /// Keyframe → keypoint index.
    pub observations: BTreeMap<KeyframeId, usize>,
    pub ref_kf: KeyframeId,
    pub first_kf: KeyframeId,
    /// Frames in whose frustum it was predicted to be, and frames where it was matched.
    pub visible: u32,
    pub found: u32,
    pub bad: bool,
}

impl MapPoint {
    pub fn found_ratio(&self) -> f32 {
        self.found as f32 / self.visible.max(1) as f32
    }
}

/// Keyframes, map points and the scale pyramid shared by all of them.
#[derive(Debug, Clone)]
pub struct Map {
    pub keyframes: Vec<Keyframe>,
    pub points: Vec<MapPoint>,
    pub pyramid: ScalePyramid,
    /// Shared points needed for a covisibility edge (ORB-SLAM: 15).
    pub covisibility_min_weight: usize,
    /// Keyframe pairs joined by loop closures (edges of the essential graph, §VII-D).
    pub loop_edges: Vec<(KeyframeId, KeyframeId)>,
}

impl Map {
    pub fn new(pyramid: ScalePyramid, covisibility_min_weight: usize) -> Map {
        Map {
            keyframes: Vec::new(),
            points: Vec::new(),
            pyramid,
            covisibility_min_weight,
            loop_edges: Vec::new(),
        }
    }

    pub fn n_keyframes(&self) -> usize {
        self.keyframes.iter().filter(|k| !k.bad).count()
    }
    pub fn n_points(&self) -> usize {
        self.points.iter().filter(|p| !p.bad).count()
    }

    /// Turns a tracked frame into a keyframe (its map-point matches become observations).
    pub fn add_keyframe(&mut self, frame: &Frame) -> KeyframeId {
        let id = self.keyframes.len();
        let pose = frame.camera_from_world.unwrap_or_else(Isometry3::identity);
        let map_points = frame
            .map_points
            .iter()
            .zip(&frame.outlier)
            .map(|(m, &o)| m.filter(|&m| !o && !self.points[m].bad))
            .collect();
        self.keyframes.push(Keyframe {
            id,
            frame_id: frame.id,
            timestamp: frame.timestamp,
            camera_from_world: pose,
            camera: frame.camera,
            bf: frame.bf,
            keypoints: frame.keypoints.clone(),
            descriptors: frame.descriptors.clone(),
            depth: frame.depth.clone(),
            u_right: frame.u_right.clone(),
            map_points,
            grid: frame.grid.clone(),
            covisible: HashMap::new(),
            parent: None,
            bad: false,
            t_cp: None,
            bow: frame.bow.clone(),
            features: frame.features.clone(),
        });
        id
    }

    /// A new map point at `position`, first seen by keypoint `idx` of keyframe `kf`.
    pub fn add_point(&mut self, position: Vector3<f64>, kf: KeyframeId, idx: usize) -> MapPointId {
        let id = self.points.len();
        self.points.push(MapPoint {
            id,
            position,
            descriptor: self.keyframes[kf].descriptors[idx],
            normal: Vector3::z(),
            min_distance: 0.0,
            max_distance: f64::INFINITY,
            observations: BTreeMap::new(),
            ref_kf: kf,
            first_kf: kf,
            visible: 1,
            found: 1,
            bad: false,
        });
        self.add_observation(id, kf, idx);
        self.update_normal_and_depth(id);
        id
    }

    pub fn add_observation(&mut self, mp: MapPointId, kf: KeyframeId, idx: usize) {
        if let Some(old) = self.points[mp].observations.insert(kf, idx)
            && old != idx
        {
            self.keyframes[kf].map_points[old] = None;
        }
        self.keyframes[kf].map_points[idx] = Some(mp);
    }

    /// Removes keyframe `kf`'s observation of `mp`; a point left unobserved becomes bad.
    pub fn erase_observation(&mut self, mp: MapPointId, kf: KeyframeId) {
        if let Some(idx) = self.points[mp].observations.remove(&kf) {
            if self.keyframes[kf].map_points[idx] == Some(mp) {
                self.keyframes[kf].map_points[idx] = None;
            }
            let p = &mut self.points[mp];
            if p.observations.is_empty() {
                p.bad = true;
            } else if p.ref_kf == kf {
                p.ref_kf = *p.observations.keys().next().expect("non-empty");
            }
        }
    }

    /// Marks a point bad and removes it from every keyframe that observes it.
    pub fn erase_point(&mut self, mp: MapPointId) {
        let obs = std::mem::take(&mut self.points[mp].observations);
        for (kf, idx) in obs {
            if self.keyframes[kf].map_points[idx] == Some(mp) {
                self.keyframes[kf].map_points[idx] = None;
            }
        }
        self.points[mp].bad = true;
    }

    /// Merges `old` into `new` (duplicate points found by fusion).
    pub fn replace_point(&mut self, old: MapPointId, new: MapPointId) {
        if old == new {
            return;
        }
        let obs = std::mem::take(&mut self.points[old].observations);
        for (kf, idx) in obs {
            if self.points[new].observations.contains_key(&kf) {
                self.keyframes[kf].map_points[idx] = None;
            } else {
                self.add_observation(new, kf, idx);
            }
        }
        self.points[new].visible += self.points[old].visible;
        self.points[new].found += self.points[old].found;
        self.points[old].bad = true;
        self.compute_distinctive_descriptor(new);
    }

    /// The observation descriptor with the least median distance to the others (§III-C).
    pub fn compute_distinctive_descriptor(&mut self, mp: MapPointId) {
        let descs: Vec<Descriptor> = self.points[mp]
            .observations
            .iter()
            .filter(|&(&kf, _)| !self.keyframes[kf].bad)
            .map(|(&kf, &i)| self.keyframes[kf].descriptors[i])
            .collect();
        if descs.is_empty() {
            return;
        }
        let mut best = (u32::MAX, 0usize);
        for (i, a) in descs.iter().enumerate() {
            let mut d: Vec<u32> = descs.iter().map(|b| hamming(a, b)).collect();
            d.sort_unstable();
            let median = d[(d.len() - 1) / 2];
            if median < best.0 {
                best = (median, i);
            }
        }
        self.points[mp].descriptor = descs[best.1];
    }

    /// Mean viewing direction and the distance range `[d_min, d_max]` over which the point can be
    /// detected, from the reference keyframe's distance and keypoint level (§III-C).
    pub fn update_normal_and_depth(&mut self, mp: MapPointId) {
        let p = &self.points[mp];
        if p.bad || p.observations.is_empty() {
            return;
        }
        let pos = p.position;
        let mut normal = Vector3::zeros();
        for &kf in p.observations.keys() {
            let n = pos - self.keyframes[kf].centre();
            if n.norm() > 0.0 {
                normal += n.normalize();
            }
        }
        let r = &self.keyframes[p.ref_kf];
        let idx = p.observations[&p.ref_kf];
        let dist = (pos - r.centre()).norm();
        let level = r.keypoints[idx].level;
        let last = self.pyramid.n_levels() - 1;
        let max_distance = dist * self.pyramid.scale[level] as f64;
        let min_distance = max_distance / self.pyramid.scale[last] as f64;
        let p = &mut self.points[mp];
        if normal.norm() > 0.0 {
            p.normal = normal.normalize();
        }
        p.max_distance = max_distance;
        p.min_distance = min_distance;
    }

    /// Pyramid level at which a point at distance `dist` should be detected.
    pub fn predict_scale(&self, mp: MapPointId, dist: f64) -> usize {
        let ratio = self.points[mp].max_distance / dist.max(1e-9);
        let l = (ratio.ln() / (self.pyramid.scale_factor as f64).ln()).ceil();
        l.clamp(0.0, (self.pyramid.n_levels() - 1) as f64) as usize
    }

    /// Recomputes keyframe `kf`'s covisibility edges (both directions) and, on first call, its
    /// spanning-tree parent (§III-D).
    pub fn update_connections(&mut self, kf: KeyframeId) {
        let mut counts: HashMap<KeyframeId, usize> = HashMap::new();
        for &mp in self.keyframes[kf].map_points.iter().flatten() {
            let p = &self.points[mp];
            if p.bad {
                continue;
            }
            for &other in p.observations.keys() {
                if other != kf && !self.keyframes[other].bad {
                    *counts.entry(other).or_default() += 1;
                }
            }
        }
        let old: Vec<KeyframeId> = self.keyframes[kf].covisible.keys().copied().collect();
        for o in old {
            self.keyframes[o].covisible.remove(&kf);
        }
        let mut edges: HashMap<KeyframeId, usize> = counts
            .iter()
            .filter(|&(_, &w)| w >= self.covisibility_min_weight)
            .map(|(&k, &w)| (k, w))
            .collect();
        let best = counts.iter().max_by_key(|&(&k, &w)| (w, std::cmp::Reverse(k))).map(|(&k, &w)| (k, w));
        if edges.is_empty()
            && let Some((k, w)) = best
        {
            edges.insert(k, w);
        }
        for (&o, &w) in &edges {
            self.keyframes[o].covisible.insert(kf, w);
        }
        self.keyframes[kf].covisible = edges;
        if self.keyframes[kf].parent.is_none()
            && kf != 0
            && let Some((k, _)) = best
        {
            self.keyframes[kf].parent = Some(k);
        }
    }

    /// Up to `n` covisible keyframes, strongest first.
    pub fn best_covisibles(&self, kf: KeyframeId, n: usize) -> Vec<KeyframeId> {
        let mut v: Vec<(KeyframeId, usize)> = self.keyframes[kf]
            .covisible
            .iter()
            .filter(|&(&k, _)| !self.keyframes[k].bad)
            .map(|(&k, &w)| (k, w))
            .collect();
        v.sort_by_key(|&(k, w)| (std::cmp::Reverse(w), k));
        v.into_iter().take(n).map(|(k, _)| k).collect()
    }

    /// Erases keyframe `kf` (keyframe culling): removes its observations, reparents its children
    /// to its parent and remembers its pose relative to that parent.
    /// Returns false (and changes nothing) for a keyframe without parent (the first one).
    pub fn erase_keyframe(&mut self, kf: KeyframeId) -> bool {
        let Some(parent) = self.keyframes[kf].parent else { return false };
        let mps: Vec<(usize, MapPointId)> =
            self.keyframes[kf].map_points.iter().enumerate().filter_map(|(i, m)| m.map(|m| (i, m))).collect();
        for (_, mp) in mps {
            self.erase_observation(mp, kf);
        }
        let conns: Vec<KeyframeId> = self.keyframes[kf].covisible.keys().copied().collect();
        for o in conns {
            self.keyframes[o].covisible.remove(&kf);
        }
        self.keyframes[kf].covisible.clear();
        // Only good children move up the tree: an erased child keeps `kf` as its parent because
        // its stored `t_cp` is relative to `kf` (re-parenting it would chain `T_child,kf` onto
        // the grandparent's pose and misplace every frame that references it).
        for k in 0..self.keyframes.len() {
            if self.keyframes[k].parent == Some(kf) && !self.keyframes[k].bad {
                self.keyframes[k].parent = Some(parent);
            }
        }
        let t_cp = renormalised(
            &(self.keyframes[kf].camera_from_world * self.keyframes[parent].camera_from_world.inverse()),
        );
        let k = &mut self.keyframes[kf];
        k.t_cp = Some(t_cp);
        k.bad = true;
        true
    }

    /// `T_c,kf'` where kf' is the first good keyframe up the spanning tree from `kf`.
    pub fn resolve_reference(&self, mut kf: KeyframeId) -> (Isometry3<f64>, KeyframeId) {
        let mut t = Isometry3::identity();
        while self.keyframes[kf].bad {
            let k = &self.keyframes[kf];
            match (k.t_cp, k.parent) {
                (Some(tcp), Some(p)) => {
                    t *= tcp;
                    kf = p;
                }
                _ => break,
            }
        }
        (t, kf)
    }
}
