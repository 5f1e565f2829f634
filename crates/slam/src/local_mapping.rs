//! Local mapping (Mur-Artal et al. 2015, §VI): for each new keyframe, insert it into the
//! covisibility graph, cull recent map points that tracking does not find, fuse duplicate points
//! with the neighbouring keyframes, run local bundle adjustment and erase redundant keyframes.
//! It runs synchronously after each keyframe decision, or in its own thread (`mapping_thread.rs`)
//! with the same steps split around the map lock.

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

use super::local_ba::{LocalBaConfig, LocalBaReport, local_bundle_adjustment};
use super::map::{KeyframeId, Map, MapPointId};
use super::orb::hamming;
use super::orb::matcher::TH_LOW;
use super::pose_opt::{CHI2_MONO, CHI2_STEREO};

/// Local-mapping settings (`[mapping]` in `configs/slam.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LocalMappingConfig {
    /// A recent point is culled when found in fewer than this share of the frames that
    /// predicted it (ORB-SLAM: 0.25) ...
    pub culling_found_ratio: f32,
    /// ... or, two keyframes after its creation, seen by fewer keyframes than this (2: ORB-SLAM2's
    /// three observations with stereo ones counting double).
    pub culling_min_keyframes: usize,
    /// Shared points for a covisibility edge (15).
    pub covisibility_min_weight: usize,
    /// Covisible keyframes searched for duplicates to fuse (ORB-SLAM2: 10).
    pub fuse_neighbours: usize,
    /// Keyframe culling: a keyframe is redundant when this share of its close points (0.9) ...
    pub kf_redundancy: f32,
    /// ... is seen by at least this many other keyframes at the same or a finer scale (3).
    pub kf_redundant_observers: usize,
    pub local_ba: LocalBaConfig,
}

/// What one local-mapping pass did.
#[derive(Debug, Clone, Default)]
pub struct MappingReport {
    pub culled_points: usize,
    pub fused_points: usize,
    pub culled_keyframes: usize,
    pub ba: LocalBaReport,
}

/// Local mapping state: the recently created points still on probation.
#[derive(Debug, Clone, Default)]
pub struct LocalMapper {
    pub recent: Vec<MapPointId>,
}

impl LocalMapper {
    /// Processes keyframe `kf` (already in `map`, its new points in `new_points`). `close_depth`
    /// is the depth below which a point counts as close (ORB-SLAM2's `mThDepth`).
    pub fn process(
        &mut self,
        map: &mut Map,
        kf: KeyframeId,
        new_points: &[MapPointId],
        cfg: &LocalMappingConfig,
        close_depth: f64,
    ) -> MappingReport {
        let mut report =
            MappingReport { culled_points: self.insert(map, kf, new_points, cfg), ..Default::default() };
        if map.n_keyframes() > 1 {
            report.fused_points = fuse(map, kf, cfg);
            report.ba = local_bundle_adjustment(map, kf, &cfg.local_ba);
            report.culled_keyframes = cull_keyframes(map, kf, cfg, close_depth);
        }
        report
    }

    /// Keyframe insertion (§VI-A) and recent point culling (§VI-B): the points tracking matched
    /// get their observations, descriptors and normals, the covisibility graph its edges, and the
    /// new points go on probation. Returns the culled points.
    pub fn insert(
        &mut self,
        map: &mut Map,
        kf: KeyframeId,
        new_points: &[MapPointId],
        cfg: &LocalMappingConfig,
    ) -> usize {
        let matched: Vec<(usize, MapPointId)> =
            map.keyframes[kf].map_points.iter().enumerate().filter_map(|(i, m)| m.map(|m| (i, m))).collect();
        for (i, mp) in matched {
            if map.points[mp].bad {
                map.keyframes[kf].map_points[i] = None;
                continue;
            }
            if !map.points[mp].observations.contains_key(&kf) {
                map.add_observation(mp, kf, i);
                map.update_normal_and_depth(mp);
                map.compute_distinctive_descriptor(mp);
            }
        }
        map.update_connections(kf);
        let culled = self.cull_points(map, kf, cfg);
        self.recent.extend_from_slice(new_points);
        culled
    }

    /// Recent map point culling (§VI-B).
    fn cull_points(&mut self, map: &mut Map, current: KeyframeId, cfg: &LocalMappingConfig) -> usize {
        let mut culled = 0;
        let mut keep = Vec::with_capacity(self.recent.len());
        for &mp in &self.recent {
            let p = &map.points[mp];
            if p.bad {
                continue;
            }
            let age = current.saturating_sub(p.first_kf);
            if p.found_ratio() < cfg.culling_found_ratio
                || (age >= 2 && p.observations.len() < cfg.culling_min_keyframes)
            {
                map.erase_point(mp);
                culled += 1;
            } else if age < 3 {
                keep.push(mp);
            }
        }
        self.recent = keep;
        culled
    }
}

/// Fusion with the neighbours, then the covisibility edges it changed (§VI-C).
pub fn fuse(map: &mut Map, kf: KeyframeId, cfg: &LocalMappingConfig) -> usize {
    let fused = fuse_with_neighbours(map, kf, cfg.fuse_neighbours);
    map.update_connections(kf);
    fused
}

/// Projects the points of `kf` into its best covisible keyframes and theirs into `kf`; a
/// projection that lands on a keypoint with a close descriptor and a small reprojection error
/// either adds an observation or merges two points (ORB-SLAM's `SearchInNeighbors`).
pub fn fuse_with_neighbours(map: &mut Map, kf: KeyframeId, n: usize) -> usize {
    let neighbours = map.best_covisibles(kf, n);
    let mut fused = 0;
    let own: Vec<MapPointId> = map.keyframes[kf].map_points.iter().flatten().copied().collect();
    for &nb in &neighbours {
        fused += fuse_into(map, nb, &own);
    }
    let mut theirs: Vec<MapPointId> = Vec::new();
    for &nb in &neighbours {
        theirs.extend(map.keyframes[nb].map_points.iter().flatten().copied());
    }
    theirs.sort_unstable();
    theirs.dedup();
    fused += fuse_into(map, kf, &theirs);
    for &m in map.keyframes[kf].map_points.clone().iter().flatten() {
        if !map.points[m].bad {
            map.compute_distinctive_descriptor(m);
            map.update_normal_and_depth(m);
        }
    }
    fused
}

fn fuse_into(map: &mut Map, target: KeyframeId, points: &[MapPointId]) -> usize {
    let mut fused = 0;
    for &mp in points {
        let p = &map.points[mp];
        if p.bad || p.observations.contains_key(&target) {
            continue;
        }
        let kf = &map.keyframes[target];
        let pc = kf.camera_from_world * Point3::from(p.position);
        if pc.z <= 0.0 {
            continue;
        }
        let Some([u, v]) = kf.camera.project([pc.x, pc.y, pc.z]) else { continue };
        if u < 0.0 || v < 0.0 || u >= kf.camera.width as f64 || v >= kf.camera.height as f64 {
            continue;
        }
        let po = p.position - kf.centre();
        let dist = po.norm();
        if dist < 0.8 * p.min_distance || dist > 1.2 * p.max_distance || po.dot(&p.normal) < 0.5 * dist {
            continue;
        }
        let level = map.predict_scale(mp, dist);
        let r = 3.0 * map.pyramid.scale[level];
        let ur = u - kf.bf / pc.z;
        let mut best = (TH_LOW + 1, usize::MAX);
        for c in kf.grid.in_area(&kf.keypoints, u as f32, v as f32, r, 0, map.pyramid.n_levels() - 1) {
            let k = &kf.keypoints[c];
            if k.level + 1 < level || k.level > level + 1 {
                continue;
            }
            let inv_s2 = 1.0 / map.pyramid.sigma2[k.level] as f64;
            let (eu, ev) = (u - k.x as f64, v - k.y as f64);
            let chi2 = if kf.u_right[c] >= 0.0 {
                let er = ur - kf.u_right[c] as f64;
                ((eu * eu + ev * ev + er * er) * inv_s2, CHI2_STEREO)
            } else {
                ((eu * eu + ev * ev) * inv_s2, CHI2_MONO)
            };
            if chi2.0 > chi2.1 {
                continue;
            }
            let d = hamming(&p.descriptor, &kf.descriptors[c]);
            if d < best.0 {
                best = (d, c);
            }
        }
        if best.1 == usize::MAX {
            continue;
        }
        match map.keyframes[target].map_points[best.1] {
            Some(other) if !map.points[other].bad => {
                if other != mp {
                    if map.points[other].observations.len() > map.points[mp].observations.len() {
                        map.replace_point(mp, other);
                    } else {
                        map.replace_point(other, mp);
                    }
                    fused += 1;
                }
            }
            _ => {
                map.add_observation(mp, target, best.1);
                fused += 1;
            }
        }
    }
    fused
}

/// Local keyframe culling (§VI-E): erases covisible keyframes whose close points are mostly seen,
/// at the same or a finer scale, by enough other keyframes. Keyframe 0 is never erased.
pub fn cull_keyframes(
    map: &mut Map,
    current: KeyframeId,
    cfg: &LocalMappingConfig,
    close_depth: f64,
) -> usize {
    let mut culled = 0;
    for k in map.best_covisibles(current, usize::MAX) {
        if k == 0 || k == current || map.keyframes[k].bad {
            continue;
        }
        let kf = &map.keyframes[k];
        let (mut n, mut redundant) = (0usize, 0usize);
        for (i, m) in kf.map_points.iter().enumerate() {
            let Some(m) = *m else { continue };
            let p = &map.points[m];
            if p.bad || kf.depth[i] <= 0.0 || kf.depth[i] as f64 > close_depth {
                continue;
            }
            n += 1;
            if p.observations.len() <= cfg.kf_redundant_observers {
                continue;
            }
            let level = kf.keypoints[i].level;
            let observers = p
                .observations
                .iter()
                .filter(|&(&o, &j)| {
                    o != k && !map.keyframes[o].bad && map.keyframes[o].keypoints[j].level <= level + 1
                })
                .count();
            if observers >= cfg.kf_redundant_observers {
                redundant += 1;
            }
        }
        if n > 0 && redundant as f32 > cfg.kf_redundancy * n as f32 && map.erase_keyframe(k) {
            culled += 1;
        }
    }
    culled
}
