//! Tracking (Mur-Artal et al. 2015, §V; ORB-SLAM2 §III-IV): per frame, a first pose from the
//! constant-velocity model (or the reference keyframe, or relocalisation when lost), refined
//! against the local map, then the keyframe decision. RGB-D initialises from the first frame:
//! every keypoint with depth becomes a map point (ORB-SLAM2 §III-B).

use std::collections::{HashMap, HashSet};
use std::sync::Arc;

use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

use super::bow::matching::{BowSide, search_by_bow};
use super::bow::{FeatureVector, KeyframeDatabase, Vocabulary};
use super::frame::Frame;
use super::geometry::renormalised;
use super::local_mapping::{LocalMapper, LocalMappingConfig, MappingReport};
use super::loop_closing::{LoopCloser, LoopClosingConfig, LoopReport};
use super::map::{KeyframeId, Map, MapPointId};
use super::orb::ScalePyramid;
use super::orb::matcher::TH_HIGH;
use super::pose_opt::{Observation, optimize_pose};
use super::ransac::{Correspondence, ransac_pose};
use super::search::{Projection, project_in_frustum, search_from_last_frame, search_local_points};

/// Tracking settings (`[tracking]` in `configs/slam.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackingConfig {
    /// Baseline of the virtual stereo rig in metres (ORB-SLAM2's TUM settings give
    /// `b·f_x = 40` at `f_x ≈ 517`, i.e. b ≈ 0.077 m); `u_R = u_L − b·f_x / d`.
    pub baseline: f64,
    /// Close/far depth threshold in baselines (ORB-SLAM2 TUM: 40, i.e. about 3.1 m).
    pub th_depth: f64,
    /// Keypoints with depth needed to initialise the map (500).
    pub min_init_points: usize,
    /// Close points a new keyframe turns into map points, at least (100).
    pub min_new_points: usize,
    /// Window (pixels at level 0) of the search from the last frame (ORB-SLAM2 RGB-D: 7).
    pub search_radius_motion: f32,
    /// Window factor of the local-map search (ORB-SLAM2 RGB-D: 3; 5 just after relocalisation).
    pub search_th_local: f32,
    pub search_th_local_relocalised: f32,
    pub min_matches_motion: usize,
    pub min_inliers_motion: usize,
    pub min_matches_reference: usize,
    pub min_inliers_local: usize,
    pub min_inliers_relocalised: usize,
    /// Local map size: keyframes (80) and best covisibles taken per keyframe (10).
    pub max_local_keyframes: usize,
    pub local_covisibles: usize,
    /// Keyframe decision (ORB-SLAM2 §III-D): frames between keyframes, at most (camera rate) and
    /// at least (0), tracked share of the reference keyframe's points (0.75), and the close-point
    /// rule (tracked < 100 and untracked > 70).
    pub max_frames_between_kf: usize,
    pub min_frames_between_kf: usize,
    pub kf_ref_ratio: f32,
    pub close_tracked_min: usize,
    pub close_untracked_max: usize,
    /// Relocalisation: keyframes tried (most matches first), RANSAC iterations, ratio test.
    pub reloc_candidates: usize,
    pub reloc_ransac_iterations: usize,
    pub reloc_ratio: f32,
    /// Keypoint depths denoised by a local plane fit (`matmap_data::depth_fit`) over this many
    /// pixels, the keypoint's surface being the pixels within `depth_fit_tolerance · (1 + z²) ·
    /// 525 / fx` metres per pixel step; 0 reads the measured depth at the keypoint.
    #[serde(default = "default_depth_fit_radius")]
    pub depth_fit_radius: u32,
    #[serde(default = "default_depth_fit_tolerance")]
    pub depth_fit_tolerance: f32,
}

fn default_depth_fit_radius() -> u32 {
    0
}

fn default_depth_fit_tolerance() -> f32 {
    0.0025
}

impl TrackingConfig {
    /// Depth below which a point is "close" (its triangulation is reliable).
    pub fn close_depth(&self) -> f64 {
        self.th_depth * self.baseline
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum TrackingState {
    NotInitialized,
    Ok,
    Lost,
}

/// What happened to one frame.
#[derive(Debug, Clone)]
pub struct FrameOutcome {
    pub state: TrackingState,
    pub camera_from_world: Option<Isometry3<f64>>,
    pub inliers: usize,
    pub new_keyframe: Option<KeyframeId>,
    pub relocalised: bool,
    pub mapping: Option<MappingReport>,
    /// The loop this frame's keyframe closed.
    pub loop_closure: Option<LoopReport>,
}

impl FrameOutcome {
    /// Nothing happened yet: the frame is untracked in `state`.
    pub fn empty(state: TrackingState) -> Self {
        FrameOutcome {
            state,
            camera_from_world: None,
            inliers: 0,
            new_keyframe: None,
            relocalised: false,
            mapping: None,
            loop_closure: None,
        }
    }
}

/// The tracker with the map and the local mapper it feeds.
#[derive(Debug, Clone)]
pub struct Tracker {
    pub cfg: TrackingConfig,
    pub mapping_cfg: LocalMappingConfig,
    pub map: Map,
    pub mapper: LocalMapper,
    pub loop_cfg: LoopClosingConfig,
    pub vocabulary: Arc<Vocabulary>,
    pub database: KeyframeDatabase,
    pub loop_closer: LoopCloser,
    pub state: TrackingState,
    last: Option<Frame>,
    velocity: Option<Isometry3<f64>>,
    pub reference_kf: Option<KeyframeId>,
    last_kf_frame: usize,
    last_reloc_frame: Option<usize>,
    local_kfs: Vec<KeyframeId>,
    local_points: Vec<MapPointId>,
    /// The last frame's pose relative to its reference keyframe, so the motion model starts from
    /// where bundle adjustment moved that keyframe (ORB-SLAM's `UpdateLastFrame`).
    last_relative: Option<(KeyframeId, Isometry3<f64>)>,
    /// Wall milliseconds spent so far in local mapping and loop closing on this thread (zero
    /// with `defer_mapping`), so benchmarks can split a frame's time into ORB, tracking and mapping.
    pub mapping_ms: f64,
    /// Leave local mapping, the BoW database and loop closing of new keyframes to the caller
    /// (the local-mapping thread): they are queued in `pending_keyframes` instead, each with the
    /// map points it created.
    pub defer_mapping: bool,
    /// Localisation mode: track against the map, never insert keyframes (or map points).
    pub localize_only: bool,
    pub pending_keyframes: Vec<(KeyframeId, Vec<MapPointId>)>,
}

impl Tracker {
    pub fn new(
        cfg: TrackingConfig,
        mapping_cfg: LocalMappingConfig,
        loop_cfg: LoopClosingConfig,
        vocabulary: Arc<Vocabulary>,
        pyramid: ScalePyramid,
    ) -> Tracker {
        let map = Map::new(pyramid, mapping_cfg.covisibility_min_weight);
        Tracker {
            cfg,
            mapping_cfg,
            map,
            mapper: LocalMapper::default(),
            loop_cfg,
            vocabulary,
            database: KeyframeDatabase::default(),
            loop_closer: LoopCloser::default(),
            state: TrackingState::NotInitialized,
            last: None,
            velocity: None,
            reference_kf: None,
            last_kf_frame: 0,
            last_reloc_frame: None,
            local_kfs: Vec::new(),
            local_points: Vec::new(),
            last_relative: None,
            mapping_ms: 0.0,
            defer_mapping: false,
            localize_only: false,
            pending_keyframes: Vec::new(),
        }
    }

    /// Tracks one frame and updates the map.
    pub fn track(&mut self, mut frame: Frame) -> FrameOutcome {
        frame.compute_bow(&self.vocabulary, self.loop_cfg.direct_level);
        let mut out = FrameOutcome::empty(self.state);
        if self.state == TrackingState::NotInitialized {
            // Localisation has no map of its own to start: it needs a loaded one.
            if frame.n_with_depth() >= self.cfg.min_init_points && !self.localize_only {
                frame.camera_from_world = Some(Isometry3::identity());
                let (kf, mapping, _) = self.insert_keyframe(&mut frame, true);
                self.state = TrackingState::Ok;
                out = FrameOutcome {
                    state: TrackingState::Ok,
                    camera_from_world: frame.camera_from_world,
                    inliers: frame.n_with_depth(),
                    new_keyframe: Some(kf),
                    relocalised: false,
                    mapping,
                    loop_closure: None,
                };
                self.last_relative = Some((kf, Isometry3::identity()));
            }
            self.last = Some(frame);
            return out;
        }

        if let (Some(last), Some((rk, t_lr))) = (self.last.as_mut(), self.last_relative) {
            let (t, good) = self.map.resolve_reference(rk);
            last.camera_from_world = last
                .camera_from_world
                .map(|_| renormalised(&(t_lr * t * self.map.keyframes[good].camera_from_world)));
        }
        let mut ok = if self.state == TrackingState::Ok {
            let recently_relocalised = self.last_reloc_frame.is_some_and(|r| frame.id < r + 2);
            if self.velocity.is_none() || recently_relocalised {
                // Right after a relocalisation the reference keyframe can hold few of the points
                // the frame was located by (in a loaded map it is often an old, culled one): then
                // the last frame's matches, searched around its pose, carry the track.
                self.track_reference_keyframe(&mut frame)
                    || self.track_from_last_frame(&mut frame, Isometry3::identity())
            } else {
                let v = self.velocity.expect("checked above");
                self.track_from_last_frame(&mut frame, v) || self.track_reference_keyframe(&mut frame)
            }
        } else {
            let r = self.relocalise(&mut frame);
            if r {
                self.last_reloc_frame = Some(frame.id);
                out.relocalised = true;
            }
            r
        };
        if ok {
            let (good, inliers) = self.track_local_map(&mut frame);
            ok = good;
            out.inliers = inliers;
        }
        if ok {
            self.state = TrackingState::Ok;
            if let (Some(last), Some(cur)) =
                (self.last.as_ref().and_then(|l| l.camera_from_world), frame.camera_from_world)
            {
                self.velocity = Some(renormalised(&(cur * last.inverse())));
            }
            // Drop outliers so they do not seed the next frame's search.
            for i in 0..frame.len() {
                if frame.outlier[i] {
                    frame.map_points[i] = None;
                    frame.outlier[i] = false;
                }
            }
            if self.need_new_keyframe(&frame, out.inliers) {
                let (kf, mapping, closure) = self.insert_keyframe(&mut frame, false);
                // The frame *is* the keyframe: it takes the pose local BA (and a loop correction)
                // just gave it, so its relative pose below is the identity rather than a pre-BA
                // pose composed with the post-BA keyframe pose.
                frame.camera_from_world = Some(self.map.keyframes[kf].camera_from_world);
                out.new_keyframe = Some(kf);
                out.mapping = mapping;
                out.loop_closure = closure;
            }
            out.camera_from_world = frame.camera_from_world;
        } else {
            self.state = TrackingState::Lost;
            self.velocity = None;
            frame.camera_from_world = None;
        }
        out.state = self.state;
        // Relative to a good keyframe: an erased one's pose is frozen while its parent moves on.
        self.last_relative = match (frame.camera_from_world, self.reference_kf) {
            (Some(p), Some(rk)) => {
                let (_, good) = self.map.resolve_reference(rk);
                Some((good, renormalised(&(p * self.map.keyframes[good].camera_from_world.inverse()))))
            }
            _ => None,
        };
        self.last = Some(frame);
        out
    }

    /// The current frame's reference keyframe and its pose relative to it (for the trajectory).
    pub fn last_relative(&self) -> Option<(KeyframeId, Isometry3<f64>)> {
        self.last_relative
    }

    fn observations(&self, frame: &Frame) -> (Vec<Observation>, Vec<usize>) {
        let mut obs = Vec::new();
        let mut idx = Vec::new();
        for (i, m) in frame.map_points.iter().enumerate() {
            let Some(m) = *m else { continue };
            if self.map.points[m].bad {
                continue;
            }
            let k = &frame.keypoints[i];
            obs.push(Observation {
                point: self.map.points[m].position,
                u: k.x as f64,
                v: k.y as f64,
                u_right: (frame.u_right[i] >= 0.0).then_some(frame.u_right[i] as f64),
                inv_sigma2: 1.0 / self.map.pyramid.sigma2[k.level] as f64,
            });
            idx.push(i);
        }
        (obs, idx)
    }

    /// Pose-only optimisation of `frame` from its current pose; marks outliers, returns inliers.
    fn optimise_frame(&self, frame: &mut Frame) -> usize {
        let (obs, idx) = self.observations(frame);
        if obs.len() < 3 {
            return 0;
        }
        let start = frame.camera_from_world.unwrap_or_else(Isometry3::identity);
        let res = optimize_pose(&frame.camera, frame.bf, &start, &obs);
        frame.camera_from_world = Some(res.camera_from_world);
        for (k, &i) in idx.iter().enumerate() {
            frame.outlier[i] = res.outlier[k];
        }
        res.inliers
    }

    fn discard_outliers(frame: &mut Frame) -> usize {
        let mut n = 0;
        for i in 0..frame.len() {
            if frame.outlier[i] {
                frame.map_points[i] = None;
                frame.outlier[i] = false;
            } else if frame.map_points[i].is_some() {
                n += 1;
            }
        }
        n
    }

    /// §V-B: prediction by the motion `v` (the constant-velocity model) and guided search from
    /// the last frame's matches.
    fn track_from_last_frame(&mut self, frame: &mut Frame, v: Isometry3<f64>) -> bool {
        let Some(last) = self.last.as_ref() else { return false };
        let Some(last_pose) = last.camera_from_world else { return false };
        frame.camera_from_world = Some(renormalised(&(v * last_pose)));
        frame.map_points.iter_mut().for_each(|m| *m = None);
        let r = self.cfg.search_radius_motion;
        let mut n = search_from_last_frame(&self.map, frame, last, r);
        if n < self.cfg.min_matches_motion {
            frame.map_points.iter_mut().for_each(|m| *m = None);
            n = search_from_last_frame(&self.map, frame, last, 2.0 * r);
        }
        if n < self.cfg.min_matches_motion {
            return false;
        }
        self.optimise_frame(frame);
        Self::discard_outliers(frame) >= self.cfg.min_inliers_motion
    }

    /// Matches against the reference keyframe's map points by descriptor (ORB-SLAM uses its
    /// BoW index to restrict candidates; we compare all, with ratio and orientation tests).
    fn track_reference_keyframe(&mut self, frame: &mut Frame) -> bool {
        let Some(rk) = self.reference_kf else { return false };
        let Some(last_pose) = self.last.as_ref().and_then(|l| l.camera_from_world) else { return false };
        let n = self.match_keyframe(frame, rk, 0.7, false);
        if n < self.cfg.min_matches_reference {
            return false;
        }
        frame.camera_from_world = Some(last_pose);
        self.optimise_frame(frame);
        Self::discard_outliers(frame) >= self.cfg.min_inliers_motion
    }

    /// Matching of `frame` to the map points of keyframe `kf` (ratio and orientation tests); sets
    /// the matches. With `by_bow`, only features under the same vocabulary node are compared
    /// (ORB-SLAM's `SearchByBoW`); otherwise all are: tracking the reference keyframe compares
    /// all (one keyframe, and at low resolution the descriptors of one point differ by 60+ bits
    /// between views, so the direct index loses matches), relocalisation, which tries several
    /// keyframes, uses the direct index.
    fn match_keyframe(&self, frame: &mut Frame, kf: KeyframeId, ratio: f32, by_bow: bool) -> usize {
        frame.map_points.iter_mut().for_each(|m| *m = None);
        let k = &self.map.keyframes[kf];
        let (all_k, all_f): (FeatureVector, FeatureVector) = if by_bow {
            (FeatureVector::new(), FeatureVector::new())
        } else {
            (
                FeatureVector::from([(0, (0..k.keypoints.len()).collect())]),
                FeatureVector::from([(0, (0..frame.len()).collect())]),
            )
        };
        let pairs = search_by_bow(
            &BowSide {
                keypoints: &k.keypoints,
                descriptors: &k.descriptors,
                features: if by_bow { &k.features } else { &all_k },
                usable: |j| k.map_points[j].is_some_and(|m| !self.map.points[m].bad),
            },
            &BowSide {
                keypoints: &frame.keypoints,
                descriptors: &frame.descriptors,
                features: if by_bow { &frame.features } else { &all_f },
                usable: |_| true,
            },
            ratio,
            TH_HIGH,
        );
        for &(j, i) in &pairs {
            frame.map_points[i] = k.map_points[j];
        }
        pairs.len()
    }

    /// §V-C: the keyframes the BoW database proposes, matched by BoW, and the pose by RANSAC on
    /// 3D–3D correspondences.
    fn relocalise(&mut self, frame: &mut Frame) -> bool {
        if frame.is_empty() {
            return false;
        }
        let mut scored: Vec<(usize, KeyframeId)> = Vec::new();
        for kf in self.database.relocalisation_candidates(&self.map, &frame.bow) {
            let n = self.match_keyframe(frame, kf, self.cfg.reloc_ratio, true);
            if n >= self.cfg.min_matches_reference {
                scored.push((n, kf));
            }
        }
        scored.sort_by_key(|&(n, k)| (std::cmp::Reverse(n), k));
        for &(_, kf) in scored.iter().take(self.cfg.reloc_candidates) {
            self.match_keyframe(frame, kf, self.cfg.reloc_ratio, true);
            let (obs, idx) = self.observations(frame);
            let corr: Vec<Correspondence> = obs
                .iter()
                .zip(&idx)
                .map(|(o, &i)| Correspondence { obs: *o, camera_point: frame.point_camera(i) })
                .collect();
            let seed = 0x5EED ^ (frame.id as u64) << 8 ^ kf as u64;
            let Some(res) = ransac_pose(
                &frame.camera,
                frame.bf,
                &corr,
                self.cfg.reloc_ransac_iterations,
                self.cfg.min_inliers_motion,
                seed,
            ) else {
                continue;
            };
            frame.camera_from_world = Some(res.camera_from_world);
            for (k, &i) in idx.iter().enumerate() {
                frame.outlier[i] = res.outlier[k];
            }
            Self::discard_outliers(frame);
            self.reference_kf = Some(kf);
            return true;
        }
        frame.map_points.iter_mut().for_each(|m| *m = None);
        false
    }

    /// §V-D: the local map (keyframes sharing points with the frame and their neighbours),
    /// projected and matched, then a final pose optimisation.
    fn track_local_map(&mut self, frame: &mut Frame) -> (bool, usize) {
        self.update_local_map(frame);
        let Some(pose) = frame.camera_from_world else { return (false, 0) };
        let matched: HashSet<MapPointId> = frame.map_points.iter().flatten().copied().collect();
        for &m in &matched {
            self.map.points[m].visible += 1;
        }
        let mut cands: Vec<(MapPointId, Projection)> = Vec::new();
        for &m in &self.local_points {
            if matched.contains(&m) || self.map.points[m].bad {
                continue;
            }
            if let Some(p) = project_in_frustum(&self.map, m, frame, &pose) {
                self.map.points[m].visible += 1;
                cands.push((m, p));
            }
        }
        let recently = self.last_reloc_frame.is_some_and(|r| frame.id < r + 2);
        let th = if recently { self.cfg.search_th_local_relocalised } else { self.cfg.search_th_local };
        search_local_points(&self.map, frame, &cands, th);
        self.optimise_frame(frame);
        let mut inliers = 0;
        for i in 0..frame.len() {
            if let Some(m) = frame.map_points[i] {
                if frame.outlier[i] {
                    continue;
                }
                self.map.points[m].found += 1;
                if !self.map.points[m].observations.is_empty() {
                    inliers += 1;
                }
            }
        }
        let recent_reloc =
            self.last_reloc_frame.is_some_and(|r| frame.id < r + self.cfg.max_frames_between_kf);
        let need = if recent_reloc { self.cfg.min_inliers_relocalised } else { self.cfg.min_inliers_local };
        (inliers >= need, inliers)
    }

    fn update_local_map(&mut self, frame: &Frame) {
        let mut counts: HashMap<KeyframeId, usize> = HashMap::new();
        for &m in frame.map_points.iter().flatten() {
            if self.map.points[m].bad {
                continue;
            }
            for &k in self.map.points[m].observations.keys() {
                *counts.entry(k).or_default() += 1;
            }
        }
        let mut kfs: Vec<(usize, KeyframeId)> = counts.into_iter().map(|(k, n)| (n, k)).collect();
        kfs.sort_by_key(|&(n, k)| (std::cmp::Reverse(n), k));
        if let Some(&(_, best)) = kfs.first() {
            self.reference_kf = Some(best);
        }
        let mut local: Vec<KeyframeId> =
            kfs.iter().map(|&(_, k)| k).filter(|&k| !self.map.keyframes[k].bad).collect();
        let mut seen: HashSet<KeyframeId> = local.iter().copied().collect();
        let direct = local.clone();
        for k in direct {
            if local.len() >= self.cfg.max_local_keyframes {
                break;
            }
            let mut extra = self.map.best_covisibles(k, self.cfg.local_covisibles);
            if let Some(p) = self.map.keyframes[k].parent {
                extra.push(p);
            }
            for n in extra {
                if !self.map.keyframes[n].bad && seen.insert(n) {
                    local.push(n);
                }
            }
        }
        local.truncate(self.cfg.max_local_keyframes);
        let mut pts: HashSet<MapPointId> = HashSet::new();
        for &k in &local {
            for &m in self.map.keyframes[k].map_points.iter().flatten() {
                if !self.map.points[m].bad {
                    pts.insert(m);
                }
            }
        }
        let mut pts: Vec<MapPointId> = pts.into_iter().collect();
        pts.sort_unstable();
        self.local_kfs = local;
        self.local_points = pts;
    }

    /// ORB-SLAM2's keyframe decision for RGB-D (§III-D of the 2017 paper, `NeedNewKeyFrame`).
    fn need_new_keyframe(&self, frame: &Frame, inliers: usize) -> bool {
        if self.localize_only {
            return false;
        }
        let n_kfs = self.map.n_keyframes();
        let max_frames = self.cfg.max_frames_between_kf;
        if self.last_reloc_frame.is_some_and(|r| frame.id < r + max_frames) && n_kfs > max_frames {
            return false;
        }
        let Some(rk) = self.reference_kf else { return true };
        let min_obs = if n_kfs <= 2 { 2 } else { 3 };
        let ref_matches = self.map.keyframes[rk].n_tracked(&self.map, min_obs);
        let close = self.cfg.close_depth();
        let (mut tracked_close, mut untracked_close) = (0usize, 0usize);
        for i in 0..frame.len() {
            let d = frame.depth[i] as f64;
            if d > 0.0 && d < close {
                if frame.map_points[i].is_some() && !frame.outlier[i] {
                    tracked_close += 1;
                } else {
                    untracked_close += 1;
                }
            }
        }
        let need_close =
            tracked_close < self.cfg.close_tracked_min && untracked_close > self.cfg.close_untracked_max;
        let ratio = if n_kfs < 2 { 0.4 } else { self.cfg.kf_ref_ratio };
        let c1a = frame.id >= self.last_kf_frame + max_frames;
        let c1b = frame.id >= self.last_kf_frame + self.cfg.min_frames_between_kf;
        let c1c = (inliers as f32) < 0.25 * ref_matches as f32 || need_close;
        let c2 = ((inliers as f32) < ratio * ref_matches as f32 || need_close) && inliers > 15;
        (c1a || c1b || c1c) && c2
    }

    /// Creates a keyframe from `frame`, turns its close keypoints with depth into map points
    /// (at least `min_new_points`, nearest first; all of them for the first keyframe, as
    /// ORB-SLAM2's stereo initialisation), runs local mapping, adds it to the BoW database and
    /// runs loop closing.
    fn insert_keyframe(
        &mut self,
        frame: &mut Frame,
        all_points: bool,
    ) -> (KeyframeId, Option<MappingReport>, Option<LoopReport>) {
        let kf = self.map.add_keyframe(frame);
        let close = self.cfg.close_depth();
        let mut by_depth: Vec<usize> = (0..frame.len()).filter(|&i| frame.depth[i] > 0.0).collect();
        by_depth.sort_by(|&a, &b| frame.depth[a].total_cmp(&frame.depth[b]));
        let mut new_points = Vec::new();
        let mut count = 0usize;
        for i in by_depth {
            let has_point = self.map.keyframes[kf].map_points[i].is_some_and(|m| !self.map.points[m].bad);
            if !has_point {
                let Some(pw) = self.map.keyframes[kf].point_world(i) else { continue };
                let mp = self.map.add_point(pw, kf, i);
                frame.map_points[i] = Some(mp);
                new_points.push(mp);
            }
            count += 1;
            if !all_points && frame.depth[i] as f64 > close && count > self.cfg.min_new_points {
                break;
            }
        }
        self.reference_kf = Some(kf);
        self.last_kf_frame = frame.id;
        if self.defer_mapping {
            self.pending_keyframes.push((kf, new_points));
            return (kf, None, None);
        }
        let t0 = std::time::Instant::now();
        let report = self.mapper.process(&mut self.map, kf, &new_points, &self.mapping_cfg, close);
        self.database.add(kf, &self.map.keyframes[kf].bow);
        let closure = self.loop_closer.process(&mut self.map, &self.database, kf, &self.loop_cfg);
        self.mapping_ms += t0.elapsed().as_secs_f64() * 1e3;
        (kf, Some(report), closure)
    }
}
