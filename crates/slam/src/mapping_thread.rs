//! Local mapping (and loop closing after it) in its own thread, as ORB-SLAM runs it (Mur-Artal
//! et al. 2015, §II-A). Tracking creates each keyframe with its new map points and queues it;
//! this thread does the rest of `local_mapping.rs` and `loop_closing.rs` for it.
//!
//! The map and the BoW database are shared under one `RwLock`. Tracking holds it for writing
//! while it tracks one frame (after ORB extraction, the bulk of a frame's time), like ORB-SLAM's
//! map-update mutex. This thread takes it in short sections: keyframe insertion and fusion, then
//! local BA is built under a read lock, solved unlocked and written back under a write lock,
//! then keyframe culling; loop detection and verification read, the correction writes. A new
//! keyframe raises `abort_ba` so a running BA stops early, and while keyframes are waiting,
//! fusion, BA and keyframe culling are skipped to catch up (ORB-SLAM's `CheckNewKeyFrames`).
//! Tracking blocks only when `max_queued_keyframes` are waiting.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{self, Receiver, Sender, SyncSender};
use std::sync::{Arc, RwLock, RwLockReadGuard, RwLockWriteGuard};
use std::thread::JoinHandle;

use serde::{Deserialize, Serialize};

use super::bow::KeyframeDatabase;
use super::error::SlamError;
use super::local_ba::LocalBa;
use super::local_mapping::{LocalMapper, LocalMappingConfig, MappingReport, cull_keyframes, fuse};
use super::loop_closing::{LoopCloser, LoopClosingConfig, LoopReport};
use super::map::{KeyframeId, Map, MapPointId};

/// `[local_mapping]` in `configs/slam.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LocalMappingThreadConfig {
    /// Local mapping and loop closing in their own thread; false runs them in the tracking
    /// thread after each keyframe decision (deterministic, for tests).
    pub threaded: bool,
    /// Keyframes that may wait for local mapping before tracking blocks (ORB-SLAM2 RGB-D: 3).
    pub max_queued_keyframes: usize,
}

/// What tracking and local mapping share.
#[derive(Debug)]
pub struct MapState {
    pub map: Map,
    pub database: KeyframeDatabase,
}

#[derive(Debug)]
pub struct Shared {
    pub state: RwLock<MapState>,
    /// Raised when a keyframe is queued: the running local BA stops (ORB-SLAM's `mbAbortBA`).
    abort_ba: AtomicBool,
    /// Keyframes queued and not yet taken by the thread.
    queued: AtomicUsize,
}

impl Shared {
    pub fn new(map: Map, database: KeyframeDatabase) -> Shared {
        Shared {
            state: RwLock::new(MapState { map, database }),
            abort_ba: AtomicBool::new(false),
            queued: AtomicUsize::new(0),
        }
    }
    pub fn read(&self) -> Result<RwLockReadGuard<'_, MapState>, SlamError> {
        self.state.read().map_err(|_| SlamError::MappingThread("the map lock is poisoned".into()))
    }
    pub fn write(&self) -> Result<RwLockWriteGuard<'_, MapState>, SlamError> {
        self.state.write().map_err(|_| SlamError::MappingThread("the map lock is poisoned".into()))
    }
}

/// Local mapping and loop closing of one keyframe, done.
#[derive(Debug, Clone)]
pub struct KeyframeDone {
    pub keyframe: KeyframeId,
    pub mapping: MappingReport,
    pub loop_closure: Option<LoopReport>,
}

enum Job {
    Keyframe(KeyframeId, Vec<MapPointId>),
    Flush(Sender<()>),
}

/// The thread and its queues; dropping it lets the thread finish the queue and joins it.
pub struct MappingThread {
    pub shared: Arc<Shared>,
    jobs: Option<SyncSender<Job>>,
    done: Receiver<KeyframeDone>,
    handle: Option<JoinHandle<()>>,
}

/// What the thread runs with.
pub struct WorkerConfig {
    pub mapping: LocalMappingConfig,
    pub loop_closing: LoopClosingConfig,
    /// Depth below which a point is close (for keyframe culling).
    pub close_depth: f64,
}

impl MappingThread {
    pub fn spawn(
        shared: Arc<Shared>,
        cfg: WorkerConfig,
        max_queued: usize,
    ) -> Result<MappingThread, SlamError> {
        let (jobs, rx) = mpsc::sync_channel(max_queued.max(1));
        let (done_tx, done) = mpsc::channel();
        let worker = Arc::clone(&shared);
        let handle = std::thread::Builder::new()
            .name("local-mapping".into())
            .spawn(move || run(&worker, &rx, &done_tx, &cfg))
            .map_err(|e| SlamError::MappingThread(format!("cannot start the thread: {e}")))?;
        Ok(MappingThread { shared, jobs: Some(jobs), done, handle: Some(handle) })
    }

    fn send(&self, job: Job) -> Result<(), SlamError> {
        let gone = || SlamError::MappingThread("the local-mapping thread stopped".into());
        self.jobs.as_ref().ok_or_else(gone)?.send(job).map_err(|_| gone())
    }

    /// Queues a keyframe; blocks while `max_queued_keyframes` are already waiting.
    pub fn queue(&self, kf: KeyframeId, new_points: Vec<MapPointId>) -> Result<(), SlamError> {
        self.shared.queued.fetch_add(1, Ordering::SeqCst);
        self.shared.abort_ba.store(true, Ordering::SeqCst);
        self.send(Job::Keyframe(kf, new_points))
    }

    /// Waits until every queued keyframe is mapped.
    pub fn flush(&self) -> Result<(), SlamError> {
        let (tx, rx) = mpsc::channel();
        self.send(Job::Flush(tx))?;
        rx.recv().map_err(|_| SlamError::MappingThread("the local-mapping thread stopped".into()))
    }

    /// Keyframes mapped since the last call.
    pub fn finished(&self) -> Vec<KeyframeDone> {
        self.done.try_iter().collect()
    }
}

impl Drop for MappingThread {
    fn drop(&mut self) {
        self.jobs = None;
        if let Some(h) = self.handle.take() {
            // A panic in the thread has already been reported on stderr; nothing to add here.
            let _ = h.join();
        }
    }
}

fn run(shared: &Shared, jobs: &Receiver<Job>, done: &Sender<KeyframeDone>, cfg: &WorkerConfig) {
    let mut mapper = LocalMapper::default();
    let mut closer = LoopCloser::default();
    while let Ok(job) = jobs.recv() {
        let (kf, new_points) = match job {
            Job::Keyframe(kf, p) => (kf, p),
            Job::Flush(reply) => {
                let _ = reply.send(());
                continue;
            }
        };
        shared.queued.fetch_sub(1, Ordering::SeqCst);
        // Cleared before the busy checks: a keyframe queued after this either shows in `queued`
        // or raises the flag again during BA.
        shared.abort_ba.store(false, Ordering::SeqCst);
        let Ok(out) = map_keyframe(shared, &mut mapper, &mut closer, kf, &new_points, cfg) else { return };
        if done.send(out).is_err() {
            return;
        }
    }
}

fn map_keyframe(
    shared: &Shared,
    mapper: &mut LocalMapper,
    closer: &mut LoopCloser,
    kf: KeyframeId,
    new_points: &[MapPointId],
    cfg: &WorkerConfig,
) -> Result<KeyframeDone, SlamError> {
    let busy = || shared.queued.load(Ordering::SeqCst) > 0;
    let mut report = MappingReport::default();
    {
        let mut st = shared.write()?;
        report.culled_points = mapper.insert(&mut st.map, kf, new_points, &cfg.mapping);
        if !busy() && st.map.n_keyframes() > 1 {
            report.fused_points = fuse(&mut st.map, kf, &cfg.mapping);
        }
    }
    if !busy() {
        let problem = LocalBa::build(&shared.read()?.map, kf);
        if let Some(mut ba) = problem {
            ba.solve(&cfg.mapping.local_ba, Some(&shared.abort_ba));
            let mut st = shared.write()?;
            report.ba = ba.write_back(&mut st.map);
            report.culled_keyframes = cull_keyframes(&mut st.map, kf, &cfg.mapping, cfg.close_depth);
        }
    }
    {
        let mut st = shared.write()?;
        let MapState { map, database } = &mut *st;
        database.add(kf, &map.keyframes[kf].bow);
    }
    let found = {
        let st = shared.read()?;
        closer.find(&st.map, &st.database, kf, &cfg.loop_closing)
    };
    let loop_closure = match found {
        Some(f) => Some(closer.close(&mut shared.write()?.map, &f, &cfg.loop_closing)),
        None => None,
    };
    Ok(KeyframeDone { keyframe: kf, mapping: report, loop_closure })
}
