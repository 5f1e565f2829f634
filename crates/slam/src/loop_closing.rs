//! Loop closing (Mur-Artal et al. 2015, §VII), for RGB-D with SE(3) instead of Sim(3) (depth
//! fixes the scale, ORB-SLAM2 §III-E). For each new keyframe:
//! 1. **Candidates** (§VII-A): keyframes of the BoW database, not covisible with it, scoring at
//!    least the lowest score of the keyframe against its covisible keyframes; a candidate is kept
//!    once its covisibility group was a candidate for `consistency` consecutive keyframes.
//! 2. **Geometric verification** (§VII-B): BoW-restricted matches between the keyframe's
//!    keypoints with depth and the candidate's map points, a 3D–3D RANSAC for the keyframe's pose
//!    in the candidate's frame, more matches by projecting the candidate's neighbourhood, and a
//!    pose optimisation that must keep `min_total_inliers`.
//! 3. **Correction** (§VII-C/D): the keyframe and its covisible keyframes are moved rigidly to the
//!    verified pose with their map points, duplicated points are fused with the loop side, the
//!    essential graph (spanning tree, covisibility edges of weight ≥ `strong_covisibility`, loop
//!    edges) is optimised with the loop keyframe fixed, and every map point follows its reference
//!    keyframe. Frames are stored relative to their reference keyframes, so their poses (and the
//!    dense cloud built from them) follow.
//!
//! It runs after local mapping of each keyframe: in the tracking thread (synchronous mode) or in
//! the local-mapping thread, where detection and verification only read the map and the
//! correction holds the write lock. The global bundle adjustment ORB-SLAM2 runs after a loop in
//! a further thread is not done.

use std::collections::{BTreeSet, HashMap, HashSet};

use nalgebra::{Isometry3, Point3};
use serde::{Deserialize, Serialize};

use super::bow::matching::{BowSide, search_by_bow};
use super::bow::{KeyframeDatabase, score};
use super::geometry::renormalised;
use super::map::{KeyframeId, Map, MapPointId};
use super::orb::hamming;
use super::orb::matcher::TH_LOW;
use super::pose_graph::{PoseEdge, optimize_pose_graph};
use super::pose_opt::{Observation, optimize_pose};
use super::ransac::{Correspondence, ransac_pose};

/// Loop-closing settings (`[loop_closing]` in `configs/slam.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoopClosingConfig {
    /// Detect and close loops (relocalisation uses the vocabulary either way).
    pub enabled: bool,
    /// Depth of the vocabulary nodes that group features for BoW matching (the direct index).
    pub direct_level: usize,
    /// Keyframes in the map, and keyframes since the last loop, before detection (ORB-SLAM: 10).
    pub min_keyframes: usize,
    /// Consecutive keyframes whose candidate groups must agree (ORB-SLAM: 3).
    pub consistency: usize,
    /// Hamming distance a BoW or projection match may have, at most (ORB-SLAM: 50 for BoW, 100
    /// for the projection search; RANSAC and the pose optimisation reject the wrong ones).
    pub max_match_distance: u32,
    /// BoW matches needed to try RANSAC (20), RANSAC iterations, and inliers it must reach (20).
    pub min_bow_matches: usize,
    pub ransac_iterations: usize,
    pub min_ransac_inliers: usize,
    /// Inliers after the projection search and pose optimisation (ORB-SLAM: 40).
    pub min_total_inliers: usize,
    /// Covisibility weight of essential-graph edges (ORB-SLAM: 100).
    pub strong_covisibility: usize,
    pub pose_graph_iterations: usize,
}

/// A verified loop match: keypoint of the current keyframe, map point of the loop side.
pub type LoopMatch = (usize, MapPointId);

/// What a closed loop did.
#[derive(Debug, Clone, Default, Serialize)]
pub struct LoopReport {
    pub keyframe: KeyframeId,
    pub loop_keyframe: KeyframeId,
    pub inliers: usize,
    pub fused_points: usize,
    /// Camera-centre displacement of the keyframe by the correction (metres).
    pub correction_m: f64,
}

/// Loop-closing state: the covisibility groups of the last keyframe's candidates and how many
/// consecutive keyframes each has been consistent for.
#[derive(Debug, Clone, Default)]
pub struct LoopCloser {
    groups: Vec<(HashSet<KeyframeId>, usize)>,
    last_loop_kf: Option<KeyframeId>,
}

/// A candidate that passed geometric verification, not yet corrected.
#[derive(Debug, Clone)]
pub struct VerifiedLoop {
    pub keyframe: KeyframeId,
    pub loop_keyframe: KeyframeId,
    /// The keyframe's pose from the loop side's points.
    pub camera_from_world: Isometry3<f64>,
    pub matches: Vec<LoopMatch>,
}

impl LoopCloser {
    /// Runs detection, verification and correction for new keyframe `kf` (already in `db`).
    pub fn process(
        &mut self,
        map: &mut Map,
        db: &KeyframeDatabase,
        kf: KeyframeId,
        cfg: &LoopClosingConfig,
    ) -> Option<LoopReport> {
        let found = self.find(map, db, kf, cfg)?;
        Some(self.close(map, &found, cfg))
    }

    /// Detection and verification only (reads the map): the first candidate of `kf` that is
    /// consistent and geometrically verified.
    pub fn find(
        &mut self,
        map: &Map,
        db: &KeyframeDatabase,
        kf: KeyframeId,
        cfg: &LoopClosingConfig,
    ) -> Option<VerifiedLoop> {
        if !cfg.enabled
            || map.n_keyframes() <= cfg.min_keyframes
            || self.last_loop_kf.is_some_and(|l| kf < l + cfg.min_keyframes)
        {
            return None;
        }
        let candidates = self.detect(map, db, kf, cfg);
        candidates.into_iter().find_map(|c| {
            verify_loop(map, kf, c, cfg).map(|(pose, matches)| VerifiedLoop {
                keyframe: kf,
                loop_keyframe: c,
                camera_from_world: pose,
                matches,
            })
        })
    }

    /// Corrects a verified loop (§VII-C/D) and restarts detection.
    pub fn close(&mut self, map: &mut Map, found: &VerifiedLoop, cfg: &LoopClosingConfig) -> LoopReport {
        let report = correct_loop(
            map,
            found.keyframe,
            found.loop_keyframe,
            found.camera_from_world,
            &found.matches,
            cfg,
        );
        self.last_loop_kf = Some(found.keyframe);
        self.groups.clear();
        report
    }

    fn detect(
        &mut self,
        map: &Map,
        db: &KeyframeDatabase,
        kf: KeyframeId,
        cfg: &LoopClosingConfig,
    ) -> Vec<KeyframeId> {
        let bow = &map.keyframes[kf].bow;
        let min_score = map.keyframes[kf]
            .covisible
            .keys()
            .filter(|&&k| !map.keyframes[k].bad)
            .map(|&k| score(bow, &map.keyframes[k].bow))
            .fold(1.0f32, f32::min);
        let candidates = db.loop_candidates(map, kf, min_score);
        let mut next: Vec<(HashSet<KeyframeId>, usize)> = Vec::new();
        let mut enough = Vec::new();
        for c in candidates {
            let mut group: HashSet<KeyframeId> = map.keyframes[c].covisible.keys().copied().collect();
            group.insert(c);
            let mut consistency = 0;
            for (prev, n) in &self.groups {
                if prev.intersection(&group).next().is_some() {
                    consistency = consistency.max(n + 1);
                }
            }
            if consistency >= cfg.consistency && !enough.contains(&c) {
                enough.push(c);
            }
            next.push((group, consistency));
        }
        self.groups = next;
        enough
    }
}

/// §VII-B: the pose of `kf` in the loop keyframe's frame and the verified matches
/// `(keypoint of kf, loop map point)`; `None` when the candidate fails verification.
pub fn verify_loop(
    map: &Map,
    kf: KeyframeId,
    cand: KeyframeId,
    cfg: &LoopClosingConfig,
) -> Option<(Isometry3<f64>, Vec<LoopMatch>)> {
    let k = &map.keyframes[kf];
    let c = &map.keyframes[cand];
    let pairs = search_by_bow(
        &BowSide {
            keypoints: &k.keypoints,
            descriptors: &k.descriptors,
            features: &k.features,
            usable: |i| k.depth[i] > 0.0,
        },
        &BowSide {
            keypoints: &c.keypoints,
            descriptors: &c.descriptors,
            features: &c.features,
            usable: |j| c.map_points[j].is_some_and(|m| !map.points[m].bad),
        },
        0.75,
        cfg.max_match_distance,
    );
    if pairs.len() < cfg.min_bow_matches {
        return None;
    }
    let observation = |i: usize, point| {
        let kp = &k.keypoints[i];
        Observation {
            point,
            u: kp.x as f64,
            v: kp.y as f64,
            u_right: (k.u_right[i] >= 0.0).then_some(k.u_right[i] as f64),
            inv_sigma2: 1.0 / map.pyramid.sigma2[kp.level] as f64,
        }
    };
    let corr: Vec<Correspondence> = pairs
        .iter()
        .map(|&(i, j)| {
            let mp = c.map_points[j].expect("usable");
            let pc =
                k.camera.back_project(k.keypoints[i].x as f64, k.keypoints[i].y as f64, k.depth[i] as f64);
            Correspondence { obs: observation(i, map.points[mp].position), camera_point: Some(pc.into()) }
        })
        .collect();
    let seed = 0x1007 ^ ((kf as u64) << 20) ^ cand as u64;
    let res = ransac_pose(&k.camera, k.bf, &corr, cfg.ransac_iterations, cfg.min_ransac_inliers, seed)?;
    let mut matched: HashMap<usize, MapPointId> = HashMap::new();
    for (n, &(i, j)) in pairs.iter().enumerate() {
        if !res.outlier[n] {
            matched.insert(i, c.map_points[j].expect("usable"));
        }
    }
    // More matches: the loop keyframe's neighbourhood projected with the verified pose.
    let mut loop_points: BTreeSet<MapPointId> = BTreeSet::new();
    let mut side = map.best_covisibles(cand, 10);
    side.push(cand);
    for s in side {
        loop_points.extend(map.keyframes[s].map_points.iter().flatten().filter(|&&m| !map.points[m].bad));
    }
    let taken: HashSet<MapPointId> = matched.values().copied().collect();
    for (i, m) in project_points(map, kf, &res.camera_from_world, &loop_points, 10.0, cfg.max_match_distance)
    {
        if !matched.contains_key(&i) && !taken.contains(&m) {
            matched.insert(i, m);
        }
    }
    let mut list: Vec<(usize, MapPointId)> = matched.into_iter().collect();
    list.sort_unstable();
    let obs: Vec<Observation> = list.iter().map(|&(i, m)| observation(i, map.points[m].position)).collect();
    let refined = optimize_pose(&k.camera, k.bf, &res.camera_from_world, &obs);
    if refined.inliers < cfg.min_total_inliers {
        return None;
    }
    let kept = list.into_iter().zip(&refined.outlier).filter(|(_, o)| !**o).map(|(m, _)| m).collect();
    Some((refined.camera_from_world, kept))
}

/// Map points `points` projected into keyframe `kf` at `pose`, matched within `radius` pixels
/// (scaled by the predicted level) to the nearest-descriptor keypoint: `(keypoint, point)`.
fn project_points(
    map: &Map,
    kf: KeyframeId,
    pose: &Isometry3<f64>,
    points: &BTreeSet<MapPointId>,
    radius: f32,
    max_distance: u32,
) -> Vec<(usize, MapPointId)> {
    let k = &map.keyframes[kf];
    let centre = pose.inverse_transform_point(&Point3::origin()).coords;
    let mut best: HashMap<usize, (u32, MapPointId)> = HashMap::new();
    for &m in points {
        let p = &map.points[m];
        let pc = pose * Point3::from(p.position);
        if pc.z <= 0.0 {
            continue;
        }
        let Some([u, v]) = k.camera.project([pc.x, pc.y, pc.z]) else { continue };
        if u < 0.0 || v < 0.0 || u >= k.camera.width as f64 || v >= k.camera.height as f64 {
            continue;
        }
        let dist = (p.position - centre).norm();
        if dist < 0.8 * p.min_distance || dist > 1.2 * p.max_distance {
            continue;
        }
        let level = map.predict_scale(m, dist);
        let r = radius * map.pyramid.scale[level];
        let mut b = (max_distance + 1, usize::MAX);
        for i in k.grid.in_area(&k.keypoints, u as f32, v as f32, r, level.saturating_sub(1), level + 1) {
            let d = hamming(&p.descriptor, &k.descriptors[i]);
            if d < b.0 {
                b = (d, i);
            }
        }
        if b.1 != usize::MAX && best.get(&b.1).is_none_or(|&(d0, _)| b.0 < d0) {
            best.insert(b.1, (b.0, m));
        }
    }
    best.into_iter().map(|(i, (_, m))| (i, m)).collect()
}

/// §VII-C/D: rigid correction of the keyframe's neighbourhood, fusion, essential graph.
pub fn correct_loop(
    map: &mut Map,
    kf: KeyframeId,
    cand: KeyframeId,
    t_cw_corrected: Isometry3<f64>,
    matches: &[(usize, MapPointId)],
    cfg: &LoopClosingConfig,
) -> LoopReport {
    let old_poses: Vec<Isometry3<f64>> = map.keyframes.iter().map(|k| k.camera_from_world).collect();
    let centre_before = map.keyframes[kf].centre();
    // The current window: kf and its covisible keyframes, moved rigidly with kf.
    // The loop side (the candidate and its covisible keyframes) stays where it is.
    let mut loop_side = map.best_covisibles(cand, 10);
    loop_side.push(cand);
    let mut window: Vec<KeyframeId> = map.keyframes[kf]
        .covisible
        .keys()
        .copied()
        .filter(|&k| !map.keyframes[k].bad && !loop_side.contains(&k))
        .collect();
    window.push(kf);
    // Keyframes tracking made after `kf` that local mapping has not processed yet (threaded
    // mode): no covisibility edges or parent yet, so they ride with `kf` here and are tied to it
    // in the essential graph. None in synchronous mode, where `kf` is the newest.
    let pending: Vec<KeyframeId> =
        (kf + 1..map.keyframes.len()).filter(|&k| !map.keyframes[k].bad && !loop_side.contains(&k)).collect();
    let mapped_window = window.clone();
    window.extend(&pending);
    window.sort_unstable();
    window.dedup();
    let t_cw = old_poses[kf];
    let mut corrected_by: HashMap<MapPointId, KeyframeId> = HashMap::new();
    for &w in &window {
        let new_pose = renormalised(&(old_poses[w] * t_cw.inverse() * t_cw_corrected));
        for &m in map.keyframes[w].map_points.iter().flatten() {
            if map.points[m].bad || corrected_by.contains_key(&m) {
                continue;
            }
            let pc = old_poses[w] * Point3::from(map.points[m].position);
            map.points[m].position = new_pose.inverse_transform_point(&pc).coords;
            corrected_by.insert(m, w);
        }
        map.keyframes[w].camera_from_world = new_pose;
    }
    let before_fusion: HashMap<KeyframeId, HashSet<KeyframeId>> =
        mapped_window.iter().map(|&w| (w, map.keyframes[w].covisible.keys().copied().collect())).collect();
    // Fusion: the verified matches, then the loop neighbourhood projected into the window.
    let mut fused = 0;
    for &(i, m) in matches {
        fused += usize::from(fuse(map, kf, i, m));
    }
    let mut loop_points: BTreeSet<MapPointId> = BTreeSet::new();
    for &s in &loop_side {
        loop_points.extend(map.keyframes[s].map_points.iter().flatten().filter(|&&m| !map.points[m].bad));
    }
    for &w in &mapped_window {
        let pose = map.keyframes[w].camera_from_world;
        let live: BTreeSet<MapPointId> =
            loop_points.iter().copied().filter(|&m| !map.points[m].bad).collect();
        for (i, m) in project_points(map, w, &pose, &live, 4.0, TH_LOW) {
            fused += usize::from(fuse(map, w, i, m));
        }
    }
    // New links created by the fusion are the loop edges (§VII-D).
    let mut loop_links: Vec<(KeyframeId, KeyframeId)> = Vec::new();
    for &w in &mapped_window {
        map.update_connections(w);
        for &n in map.keyframes[w].covisible.keys() {
            if !before_fusion[&w].contains(&n) && !window.contains(&n) {
                loop_links.push((w, n));
            }
        }
    }
    map.loop_edges.push((kf, cand));
    // Essential graph over the good keyframes.
    let ids: Vec<KeyframeId> = (0..map.keyframes.len()).filter(|&k| !map.keyframes[k].bad).collect();
    let index: HashMap<KeyframeId, usize> = ids.iter().enumerate().map(|(i, &k)| (k, i)).collect();
    let mut poses: Vec<Isometry3<f64>> = ids.iter().map(|&k| map.keyframes[k].camera_from_world).collect();
    let fixed: Vec<bool> = ids.iter().map(|&k| k == cand).collect();
    let mut edges = Vec::new();
    let mut seen: HashSet<(KeyframeId, KeyframeId)> = HashSet::new();
    let mut add = |a: KeyframeId, b: KeyframeId, m: Isometry3<f64>, edges: &mut Vec<PoseEdge>| {
        let key = (a.min(b), a.max(b));
        if let (Some(&i), Some(&j)) = (index.get(&a), index.get(&b))
            && a != b
            && seen.insert(key)
        {
            edges.push(PoseEdge { i, j, measurement: m });
        }
    };
    // Loop links measured with the corrected poses; the rest with the poses before correction.
    for &(a, b) in &loop_links {
        let m = map.keyframes[a].camera_from_world * map.keyframes[b].camera_from_world.inverse();
        add(a, b, m, &mut edges);
    }
    for &(a, b) in &map.loop_edges {
        let m = map.keyframes[a].camera_from_world * map.keyframes[b].camera_from_world.inverse();
        add(a, b, m, &mut edges);
    }
    for &p in &pending {
        add(p, kf, old_poses[p] * old_poses[kf].inverse(), &mut edges);
    }
    for &k in &ids {
        if let Some(p) = map.keyframes[k].parent {
            add(k, p, old_poses[k] * old_poses[p].inverse(), &mut edges);
        }
        for (&n, &w) in &map.keyframes[k].covisible {
            if w >= cfg.strong_covisibility {
                add(k, n, old_poses[k] * old_poses[n].inverse(), &mut edges);
            }
        }
    }
    let before_opt = poses.clone();
    optimize_pose_graph(&mut poses, &fixed, &edges, cfg.pose_graph_iterations);
    for (n, &k) in ids.iter().enumerate() {
        map.keyframes[k].camera_from_world = poses[n];
    }
    // Every point follows the keyframe it was corrected with, or its reference keyframe.
    for m in 0..map.points.len() {
        if map.points[m].bad {
            continue;
        }
        let r = corrected_by.get(&m).copied().unwrap_or(map.points[m].ref_kf);
        let r = if map.keyframes[r].bad {
            match map.points[m].observations.keys().find(|&&o| !map.keyframes[o].bad) {
                Some(&o) => o,
                None => continue,
            }
        } else {
            r
        };
        let n = index[&r];
        let pc = before_opt[n] * Point3::from(map.points[m].position);
        map.points[m].position = poses[n].inverse_transform_point(&pc).coords;
        map.update_normal_and_depth(m);
    }
    LoopReport {
        keyframe: kf,
        loop_keyframe: cand,
        inliers: matches.len(),
        fused_points: fused,
        correction_m: (map.keyframes[kf].centre() - centre_before).norm(),
    }
}

/// Makes keypoint `i` of keyframe `kf` observe loop point `m`, merging the point it had.
fn fuse(map: &mut Map, kf: KeyframeId, i: usize, m: MapPointId) -> bool {
    if map.points[m].bad {
        return false;
    }
    match map.keyframes[kf].map_points[i] {
        Some(own) if own == m => false,
        Some(own) if !map.points[own].bad => {
            map.replace_point(own, m);
            true
        }
        _ => {
            if map.points[m].observations.contains_key(&kf) {
                return false;
            }
            map.add_observation(m, kf, i);
            true
        }
    }
}
