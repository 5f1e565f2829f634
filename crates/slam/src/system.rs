//! The SLAM system: frames in, poses out. Wires ORB extraction, tracking and local mapping, keeps
//! every frame's pose relative to its reference keyframe (so the saved trajectory reflects the
//! final, optimised keyframe poses, as ORB-SLAM's `SaveTrajectoryTUM`), and counts what happened.
//!
//! With `[local_mapping] threaded`, local mapping and loop closing run in their own thread
//! (`mapping_thread.rs`) and the map lives in the lock shared with it: for each frame tracking
//! takes the map out of the lock (an O(1) swap of the arenas into `Tracker::map`, so tracking's
//! code is the same in both modes), tracks, and puts it back before it queues new keyframes.

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use matmap_data::frame::{Camera, RgbdFrame, RgbdSource};
use matmap_data::trajectory::StampedPose;
use nalgebra::Isometry3;
use serde::Serialize;

use super::bow::Vocabulary;
use super::config::SlamConfig;
use super::error::SlamError;
use super::frame::Frame;
use super::geometry::renormalised;
use super::map::{KeyframeId, Map};
use super::map_file::{LoadedMap, load_map, save_map};
use super::mapping_thread::{MappingThread, WorkerConfig};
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
    /// Keyframes of the map the run started from (`--load-map`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub loaded_keyframes: Option<usize>,
    /// Localisation only: no keyframes or map points were added.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub localize: bool,
    /// Why local mapping runs in the tracking thread although the config asks for its own
    /// thread (the thread could not be started).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub local_mapping_inline: Option<String>,
}

#[derive(Debug, Clone, Copy)]
struct FrameRecord {
    timestamp: f64,
    reference: Option<(KeyframeId, Isometry3<f64>)>,
}

pub struct Slam {
    pub camera: Camera,
    pub extractor: OrbExtractor,
    pub tracker: Tracker,
    records: Vec<FrameRecord>,
    /// The local-mapping thread, when threaded; the map then lives in its shared state.
    thread: Option<MappingThread>,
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
    ///
    /// Falls back to synchronous local mapping when the thread cannot be started.
    pub fn with_vocabulary(config: &SlamConfig, camera: Camera, vocabulary: Arc<Vocabulary>) -> Slam {
        Slam::build(config, camera, vocabulary, None)
    }

    /// A SLAM system that starts from the map saved at `path` ([`Slam::save_map`]): the first
    /// frame relocalises in it. The map must have been built with `vocabulary`, the same ORB
    /// pyramid and the same camera intrinsics.
    pub fn from_saved_map(
        config: &SlamConfig,
        camera: Camera,
        vocabulary: Arc<Vocabulary>,
        path: &Path,
    ) -> Result<Slam, SlamError> {
        let pyramid = config.orb.init().pyramid;
        let loaded = load_map(path, &vocabulary, &pyramid, &camera, config.loop_closing.direct_level)?;
        Ok(Slam::build(config, camera, vocabulary, Some(loaded)))
    }

    /// Localisation only: tracks (and relocalises) against the map without adding keyframes or
    /// map points, so local mapping and loop closing have nothing to do.
    pub fn set_localize(&mut self, on: bool) {
        self.tracker.localize_only = on;
        self.summary.localize = on;
    }

    /// Writes the map (after local mapping has caught up) for [`Slam::from_saved_map`].
    pub fn save_map(&mut self, path: &Path) -> Result<(), SlamError> {
        self.flush()?;
        let vocabulary = Arc::clone(&self.tracker.vocabulary);
        let camera = self.camera;
        self.with_map(|map| save_map(path, map, &camera, &vocabulary))
    }

    fn build(
        config: &SlamConfig,
        camera: Camera,
        vocabulary: Arc<Vocabulary>,
        start: Option<LoadedMap>,
    ) -> Slam {
        let extractor = config.orb.init();
        let mut tracker = Tracker::new(
            config.tracking.clone(),
            config.mapping.clone(),
            config.loop_closing.clone(),
            vocabulary,
            extractor.pyramid.clone(),
        );
        let loaded_keyframes = start.map(|l| {
            tracker.map = l.map;
            tracker.database = l.database;
            // Nothing to initialise from: the first frame relocalises in the loaded map.
            tracker.state = TrackingState::Lost;
            tracker.map.n_keyframes()
        });
        let mut inline_reason = None;
        let thread = config.local_mapping.threaded.then(|| {
            let empty = Map::new(tracker.map.pyramid.clone(), tracker.map.covisibility_min_weight);
            let shared = Arc::new(super::mapping_thread::Shared::new(
                std::mem::replace(&mut tracker.map, empty),
                std::mem::take(&mut tracker.database),
            ));
            let cfg = WorkerConfig {
                mapping: config.mapping.clone(),
                loop_closing: config.loop_closing.clone(),
                close_depth: config.tracking.close_depth(),
            };
            match MappingThread::spawn(Arc::clone(&shared), cfg, config.local_mapping.max_queued_keyframes) {
                Ok(t) => Some(t),
                Err(e) => {
                    inline_reason = Some(format!("{e}; local mapping runs in the tracking thread"));
                    let mut st = shared.write().expect("just created");
                    std::mem::swap(&mut tracker.map, &mut st.map);
                    std::mem::swap(&mut tracker.database, &mut st.database);
                    None
                }
            }
        });
        let thread = thread.flatten();
        tracker.defer_mapping = thread.is_some();
        Slam {
            camera,
            extractor,
            tracker,
            records: Vec::new(),
            thread,
            summary: SlamSummary {
                local_mapping_inline: inline_reason,
                loaded_keyframes,
                ..SlamSummary::default()
            },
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
        let fit = (self.tracker.cfg.depth_fit_radius, self.tracker.cfg.depth_fit_tolerance);
        let frame = Frame::new(id, rgbd, &self.camera, bf, fit, &self.extractor)?;
        self.orb_ms += t0.elapsed().as_secs_f64() * 1e3;
        let was_initialised = self.tracker.state != TrackingState::NotInitialized;
        let out = self.track(frame)?;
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
        if self.thread.is_none() {
            s.loops += usize::from(out.loop_closure.is_some());
        }
        s.keyframes_created += usize::from(out.new_keyframe.is_some());
        self.total_ms += t0.elapsed().as_secs_f64() * 1e3;
        Ok(out)
    }

    /// Tracks `frame`: directly in synchronous mode; in threaded mode with the map taken out of
    /// the shared lock for the frame, then the new keyframes queued and the keyframes the thread
    /// finished since the last frame reported in the outcome (their local-mapping report, and a
    /// loop they closed).
    fn track(&mut self, frame: Frame) -> Result<FrameOutcome, SlamError> {
        let Some(thread) = &self.thread else { return Ok(self.tracker.track(frame)) };
        let mut out = {
            let mut st = thread.shared.write()?;
            std::mem::swap(&mut self.tracker.map, &mut st.map);
            std::mem::swap(&mut self.tracker.database, &mut st.database);
            let out = self.tracker.track(frame);
            std::mem::swap(&mut self.tracker.map, &mut st.map);
            std::mem::swap(&mut self.tracker.database, &mut st.database);
            out
        };
        for (kf, points) in std::mem::take(&mut self.tracker.pending_keyframes) {
            thread.queue(kf, points)?;
        }
        let done = thread.finished();
        self.absorb(&mut out, done);
        Ok(out)
    }

    /// Counts the loops of keyframes the thread finished and reports them in `out`.
    fn absorb(&mut self, out: &mut FrameOutcome, done: Vec<super::mapping_thread::KeyframeDone>) {
        for d in done {
            if let Some(l) = d.loop_closure {
                self.summary.loops += 1;
                out.loop_closure.get_or_insert(l);
            }
            out.mapping = Some(d.mapping);
        }
    }

    /// Waits until the local-mapping thread has mapped every queued keyframe (a no-op in
    /// synchronous mode), so the map, trajectory and summary include them.
    pub fn flush(&mut self) -> Result<(), SlamError> {
        let Some(thread) = &self.thread else { return Ok(()) };
        thread.flush()?;
        let done = thread.finished();
        let mut scratch = FrameOutcome::empty(self.tracker.state);
        self.absorb(&mut scratch, done);
        Ok(())
    }

    /// Runs over a whole source; `on_frame(frame index, frame, outcome)` is called after each
    /// frame. Returns once local mapping has caught up.
    pub fn run(
        &mut self,
        source: &mut dyn RgbdSource,
        mut on_frame: impl FnMut(usize, &RgbdFrame, &FrameOutcome),
    ) -> Result<SlamSummary, SlamError> {
        while let Some(frame) = source.next_frame() {
            let frame = frame?;
            let out = self.process(&frame)?;
            on_frame(self.records.len() - 1, &frame, &out);
        }
        self.flush()?;
        Ok(self.summary())
    }

    /// Runs `f` on the map (under the shared lock in threaded mode).
    pub fn with_map<R>(&self, f: impl FnOnce(&Map) -> R) -> R {
        match &self.thread {
            // A poisoned lock means the thread panicked mid-update; the map is still readable.
            Some(t) => f(&t.shared.state.read().unwrap_or_else(std::sync::PoisonError::into_inner).map),
            None => f(&self.tracker.map),
        }
    }

    pub fn summary(&self) -> SlamSummary {
        let mut s = self.summary.clone();
        (s.keyframes, s.map_points) = self.with_map(|m| (m.n_keyframes(), m.n_points()));
        let n = s.frames.max(1) as f64;
        s.ms_per_frame = self.total_ms / n;
        s.ms_orb_per_frame = self.orb_ms / n;
        s
    }

    /// Camera-to-world pose of processed frame `index` under the current keyframe poses (frames
    /// are stored relative to their reference keyframe, so this follows every BA).
    pub fn frame_pose(&self, index: usize) -> Option<Isometry3<f64>> {
        let (kf, t_cr) = self.records.get(index)?.reference?;
        self.with_map(|map| {
            let (t_rg, good) = map.resolve_reference(kf);
            Some(renormalised(&(t_cr * t_rg * map.keyframes[good].camera_from_world)).inverse())
        })
    }

    /// Number of frames processed so far.
    pub fn frames_processed(&self) -> usize {
        self.records.len()
    }

    /// Whether local mapping runs in its own thread.
    pub fn threaded(&self) -> bool {
        self.thread.is_some()
    }

    /// Camera-to-world poses of the keyframes still in the map (culled ones left out), by
    /// timestamp: ORB-SLAM's `KeyFrameTrajectory.txt`.
    pub fn keyframe_trajectory(&self) -> Vec<StampedPose> {
        self.with_map(|map| {
            let mut poses: Vec<StampedPose> = map
                .keyframes
                .iter()
                .filter(|k| !k.bad)
                .map(|k| StampedPose::new(k.timestamp, renormalised(&k.camera_from_world).inverse()))
                .collect();
            poses.sort_by(|a, b| a.timestamp.total_cmp(&b.timestamp));
            poses
        })
    }

    /// Camera-to-world poses of every tracked frame, from the current keyframe poses.
    pub fn trajectory(&self) -> Vec<StampedPose> {
        self.with_map(|map| {
            self.records
                .iter()
                .filter_map(|r| {
                    let (kf, t_cr) = r.reference?;
                    let (t_rg, good) = map.resolve_reference(kf);
                    let t_cw = renormalised(&(t_cr * t_rg * map.keyframes[good].camera_from_world));
                    Some(StampedPose::new(r.timestamp, t_cw.inverse()))
                })
                .collect()
        })
    }
}
