//! The SLAM system: frames in, poses out. Wires ORB extraction, tracking and local mapping, keeps
//! every frame's pose relative to its reference keyframe (so the saved trajectory reflects the
//! final, optimised keyframe poses, as ORB-SLAM's `SaveTrajectoryTUM`), and counts what happened.

use std::sync::Arc;
use std::time::Instant;

use matmap_data::frame::{Camera, RgbdFrame, RgbdSource};
use matmap_data::trajectory::StampedPose;
use nalgebra::Isometry3;
use serde::Serialize;

use super::bow::Vocabulary;
use super::config::SlamConfig;
use super::dense::{ColouredPoint, DenseConfig, DenseMap};
use super::error::SlamError;
use super::frame::Frame;
use super::geometry::renormalised;
use super::map::KeyFrameId;
use super::orb::OrbExtractor;
use super::tracking::{FrameOutcome, Tracker, TrackingState};

/// Figures of a run (the `matmap slam` summary).
#[derive(Debug, Clone, Default, Serialize)]
pub struct SlamSummary {
    pub frames: usize,
    pub tracked_frames: usize,
    /// Frames after initialisation that could not be tracked (frames before it are not lost).
    pub lost_frames: usize,
    pub relocalisations: usize,
    /// Loops detected, verified and corrected.
    pub loops: usize,
    pub keyframes: usize,
    pub keyframes_created: usize,
    pub map_points: usize,
    pub ms_per_frame: f64,
    pub ms_orb_per_frame: f64,
}

#[derive(Debug, Clone, Copy)]
struct FrameRecord {
    timestamp: f64,
    reference: Option<(KeyFrameId, Isometry3<f64>)>,
}

pub struct Slam {
    pub camera: Camera,
    pub extractor: OrbExtractor,
    pub tracker: Tracker,
    pub dense: DenseMap,
    dense_cfg: DenseConfig,
    records: Vec<FrameRecord>,
    summary: SlamSummary,
    total_ms: f64,
    orb_ms: f64,
}

impl Slam {
    /// A SLAM system with the shipped vocabulary (`configs/slam/vocab-synth.bin`).
    pub fn new(config: &SlamConfig, camera: Camera) -> Slam {
        Slam::with_vocabulary(config, camera, super::bow::shipped())
    }

    /// A SLAM system whose place recognition uses `vocabulary`.
    pub fn with_vocabulary(config: &SlamConfig, camera: Camera, vocabulary: Arc<Vocabulary>) -> Slam {
        let extractor = config.orb.init();
        let tracker = Tracker::new(
            config.tracking.clone(),
            config.mapping.clone(),
            config.loop_closing.clone(),
            vocabulary,
            extractor.pyramid.clone(),
        );
        Slam {
            camera,
            extractor,
            tracker,
            dense: DenseMap::default(),
            dense_cfg: config.dense.clone(),
            records: Vec::new(),
            summary: SlamSummary::default(),
            total_ms: 0.0,
            orb_ms: 0.0,
        }
    }

    /// Tracks one RGB-D frame. Errors only for frames that do not fit the camera; a frame that
    /// cannot be tracked (blank, no depth, too fast) is reported as lost, not as an error.
    pub fn process(&mut self, rgbd: &RgbdFrame) -> Result<FrameOutcome, SlamError> {
        let t0 = Instant::now();
        let id = self.records.len();
        let bf = self.tracker.cfg.baseline * self.camera.fx;
        let frame = Frame::new(id, rgbd, &self.camera, bf, &self.extractor)?;
        self.orb_ms += t0.elapsed().as_secs_f64() * 1e3;
        let was_initialised = self.tracker.state != TrackingState::NotInitialized;
        let out = self.tracker.track(frame);
        if let Some(kf) = out.new_keyframe {
            self.dense.add_keyframe(kf, rgbd, &self.camera, &self.dense_cfg);
        }
        let reference = (out.state == TrackingState::Ok).then(|| self.tracker.last_relative()).flatten();
        self.records.push(FrameRecord { timestamp: rgbd.timestamp, reference });
        let s = &mut self.summary;
        s.frames += 1;
        match out.state {
            TrackingState::Ok => s.tracked_frames += 1,
            TrackingState::Lost => s.lost_frames += 1,
            TrackingState::NotInitialized => {
                if was_initialised {
                    s.lost_frames += 1
                }
            }
        }
        s.relocalisations += usize::from(out.relocalised);
        s.loops += usize::from(out.loop_closure.is_some());
        s.keyframes_created += usize::from(out.new_keyframe.is_some());
        self.total_ms += t0.elapsed().as_secs_f64() * 1e3;
        Ok(out)
    }

    /// Runs over a whole source; `progress(frame index, outcome)` is called after each frame.
    pub fn run(
        &mut self,
        source: &mut dyn RgbdSource,
        mut progress: impl FnMut(usize, &FrameOutcome),
    ) -> Result<SlamSummary, SlamError> {
        while let Some(frame) = source.next_frame() {
            let frame = frame?;
            let out = self.process(&frame)?;
            progress(self.records.len() - 1, &out);
        }
        Ok(self.summary())
    }

    pub fn summary(&self) -> SlamSummary {
        let mut s = self.summary.clone();
        s.keyframes = self.tracker.map.n_keyframes();
        s.map_points = self.tracker.map.n_points();
        let n = s.frames.max(1) as f64;
        s.ms_per_frame = self.total_ms / n;
        s.ms_orb_per_frame = self.orb_ms / n;
        s
    }

    /// The dense coloured cloud from the current (optimised) keyframe poses.
    pub fn dense_cloud(&self) -> Vec<ColouredPoint> {
        self.dense.cloud(&self.tracker.map, &self.dense_cfg)
    }

    /// Camera-to-world pose of processed frame `index` under the current keyframe poses (frames
    /// are stored relative to their reference keyframe, so this follows every BA).
    pub fn frame_pose(&self, index: usize) -> Option<Isometry3<f64>> {
        let map = &self.tracker.map;
        let (kf, t_cr) = self.records.get(index)?.reference?;
        let (t_rg, good) = map.resolve_reference(kf);
        Some(renormalised(&(t_cr * t_rg * map.keyframes[good].pose)).inverse())
    }

    /// Number of frames processed so far.
    pub fn frames_processed(&self) -> usize {
        self.records.len()
    }

    /// Camera-to-world poses of every tracked frame, from the current keyframe poses.
    pub fn trajectory(&self) -> Vec<StampedPose> {
        let map = &self.tracker.map;
        self.records
            .iter()
            .filter_map(|r| {
                let (kf, t_cr) = r.reference?;
                let (t_rg, good) = map.resolve_reference(kf);
                let t_cw = renormalised(&(t_cr * t_rg * map.keyframes[good].pose));
                Some(StampedPose::new(r.timestamp, t_cw.inverse()))
            })
            .collect()
    }
}
