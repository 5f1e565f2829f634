//! Loop closing on a camera path that comes back: `configs/synth/loop-160x120.toml`
//! renders 12 s at 160×120 along an orbit of 1.3 turns about the desk, so the last seconds revisit
//! the first views after the map has drifted. With loop closing the revisit must be detected,
//! verified and corrected, and the drift between the end and the start must shrink; without it no
//! loop is reported. The same run in the local-mapping thread must close it too.

mod support;

use std::path::Path;
use std::sync::OnceLock;

use matmap_data::frame::{Camera, RgbdFrame, RgbdSource};
use matmap_data::trajectory::StampedPose;
use matmap_data::tum::{TumOptions, TumSequence};
use matmap_slam::{Slam, SlamConfig, SlamSummary};
use matmap_synth::{SynthConfig, SynthOptions, synthesize};
use nalgebra::{Isometry3, Vector3};
use support::room::ate_rmse;

struct LoopSequence {
    camera: Camera,
    frames: Vec<RgbdFrame>,
    truth: Vec<StampedPose>,
}

/// The rendered loop sequence, shared by the tests of this file (rendering is the slow part).
fn sequence() -> &'static LoopSequence {
    static SEQ: OnceLock<LoopSequence> = OnceLock::new();
    SEQ.get_or_init(|| {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let mut cfg = SynthConfig::load(&root.join("configs/synth/loop-160x120.toml")).unwrap();
        // The same world on every machine: with gimp-data installed the default config would wear
        // photo textures, and the drift bounds below were measured on the procedural world.
        cfg.textures.use_gimp = false;
        let dir = tempfile::tempdir().unwrap();
        let opts = SynthOptions {
            out: dir.path().to_path_buf(),
            seed: cfg.seed,
            trajectory: None,
            sequence: true,
            crops: false,
            yolo: false,
            bag: None,
        };
        synthesize(&cfg, &opts, &matmap_data::progress::NoProgress).unwrap();
        let mut seq = TumSequence::open(&dir.path().join("sequence"), &TumOptions::default()).unwrap();
        let camera = seq.camera();
        let truth = seq.groundtruth().expect("synth writes groundtruth.txt").to_vec();
        let mut frames = Vec::new();
        while let Some(f) = seq.next_frame() {
            frames.push(f.unwrap());
        }
        assert_eq!(frames.len(), 360);
        LoopSequence { camera, frames, truth }
    })
}

fn config(loop_closing: bool, threaded: bool) -> SlamConfig {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut c = SlamConfig::load(&root.join("configs/slam-160x120.toml")).unwrap();
    c.loop_closing.enabled = loop_closing;
    c.local_mapping.threaded = threaded;
    c
}

struct Run {
    summary: SlamSummary,
    ate: f64,
    /// Error of the last frame's position relative to the first one (metres): the drift that
    /// accumulated around the orbit, which the loop correction takes out.
    end_drift: f64,
}

fn run(cfg: &SlamConfig) -> Run {
    let seq = sequence();
    let mut slam = Slam::new(cfg, seq.camera);
    for f in &seq.frames {
        slam.process(f).unwrap();
    }
    slam.flush().unwrap();
    let summary = slam.summary();
    let traj = slam.trajectory();
    // KeyFrameTrajectory.txt: one pose per keyframe in the map, in time order, each the tracked
    // frame's pose at that stamp (a keyframe's pose is its frame's pose).
    let keyframes = slam.keyframe_trajectory();
    assert_eq!(keyframes.len(), summary.keyframes);
    assert!(keyframes.windows(2).all(|w| w[0].timestamp < w[1].timestamp));
    for k in &keyframes {
        let f = traj.iter().find(|p| p.timestamp == k.timestamp).expect("a keyframe is a tracked frame");
        let d = (f.world_from_camera.translation.vector - k.world_from_camera.translation.vector).norm();
        assert!(d < 1e-6, "keyframe at {} off its frame's pose by {d} m", k.timestamp);
    }
    let gt_at = |t: f64| {
        seq.truth.iter().find(|p| (p.timestamp - t).abs() < 1e-4).expect("pose at frame").world_from_camera
    };
    let est: Vec<Vector3<f64>> = traj.iter().map(|p| p.world_from_camera.translation.vector).collect();
    let gt: Vec<Vector3<f64>> = traj.iter().map(|p| gt_at(p.timestamp).translation.vector).collect();
    let ate = ate_rmse(&est, &gt);
    // SLAM's world is the first camera: compare the last pose with the true first-to-last motion.
    let (first, last) = (traj.first().unwrap(), traj.last().unwrap());
    let true_rel: Isometry3<f64> = gt_at(first.timestamp).inverse() * gt_at(last.timestamp);
    let est_rel = first.world_from_camera.inverse() * last.world_from_camera;
    let end_drift = (est_rel.translation.vector - true_rel.translation.vector).norm();
    eprintln!("{summary:?}\nATE {ate:.4} m, end drift {end_drift:.4} m");
    Run { summary, ate, end_drift }
}

#[test]
fn revisit_closes_a_loop_and_removes_drift() {
    let open = run(&config(false, false));
    let closed = run(&config(true, false));
    for r in [&open, &closed] {
        assert_eq!(r.summary.frames, 360);
        assert_eq!(r.summary.lost_frames, 0, "{:?}", r.summary);
    }
    assert_eq!(open.summary.loops, 0);
    assert!(closed.summary.loops >= 1, "no loop closed: {:?}", closed.summary);
    assert!(
        closed.end_drift < 0.5 * open.end_drift,
        "end drift {:.4} m with loop closing, {:.4} m without",
        closed.end_drift,
        open.end_drift
    );
    assert!(closed.ate < open.ate, "ATE {:.4} m with loop closing, {:.4} m without", closed.ate, open.ate);
}

#[test]
fn local_mapping_thread_tracks_and_closes_the_loop() {
    let r = run(&config(true, true));
    assert_eq!(r.summary.lost_frames, 0, "{:?}", r.summary);
    assert!(r.summary.loops >= 1, "no loop closed: {:?}", r.summary);
    // Timing decides which BAs run and which keyframe closes the loop, so the figures vary
    // between runs; measured: end drift 0.20–0.24 m, ATE 0.12–0.19 m, against 0.72 m and 0.23 m
    // in synchronous mode without loop closing (0.22 m and 0.11 m with it).
    assert!(r.end_drift < 0.4, "end drift {:.4} m", r.end_drift);
}
