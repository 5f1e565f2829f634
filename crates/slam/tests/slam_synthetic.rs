//! RGB-D SLAM on a rendered box room with a known camera path.

mod support;

use matmap_slam::{Slam, TrackingState};
use nalgebra::Vector3;
use support::room::{Room, SyntheticSequence, ate_rmse, small_camera};
use support::small_config;

#[test]
fn tracks_the_room_sequence_with_small_ate() {
    let indices: Vec<usize> = (0..30).collect();
    let mut seq = SyntheticSequence::render(&Room::standard(), small_camera(), &indices);
    let truth = seq.truth.clone();
    let mut slam = Slam::new(&small_config(), seq.camera);
    let t0 = std::time::Instant::now();
    let summary = slam.run(&mut seq, |_, _, _| {}).unwrap();
    eprintln!("{summary:?} in {:?}", t0.elapsed());
    assert_eq!(summary.frames, 30);
    assert_eq!(summary.lost_frames, 0, "{summary:?}");
    let traj = slam.trajectory();
    assert_eq!(traj.len(), 30);
    let est: Vec<Vector3<f64>> = traj.iter().map(|p| p.world_from_camera.translation.vector).collect();
    let gt: Vec<Vector3<f64>> = truth.iter().map(|p| p.translation.vector).collect();
    let ate = ate_rmse(&est, &gt);
    eprintln!("ATE RMSE {ate:.4} m over a {:.2} m path", (gt[29] - gt[0]).norm());
    // Bound: the frames are noise-free, but FAST corners are whole pixels of their level and at
    // 160×120 (f = 130 px) one pixel is 1.5–2.3 cm on the 2–3 m walls; optimising a single
    // frame's pose from ground-truth matches against frame 0 already leaves 1.4–2.3 cm. 3 cm is
    // that floor plus margin, and a tracking failure (lost or corrupted map) exceeds it by far.
    assert!(ate < 0.03, "ATE {ate}");
    assert!(summary.keyframes >= 2 && summary.map_points > 100, "{summary:?}");
    assert_eq!(slam.tracker.state, TrackingState::Ok);
}

/// Regression: the saved trajectory once scored ATE 1.28 m on a 4 s sequence while the
/// per-frame tracking poses scored 0.04 m. The constant-velocity model multiplies quaternion
/// norms (`v = T_k T_{k−1}⁻¹`, `T_{k+1} = v T_k`), so rounding drift compounded until, around
/// frame 40, poses scaled points by several times and the first keyframe after that corrupted the
/// map. Run long enough for the drift to have blown up, and compare the final trajectory (frames
/// re-posed from their reference keyframes) with the truth and with the tracking poses.
#[test]
fn final_trajectory_matches_tracking_over_a_long_run() {
    let indices: Vec<usize> = (0..75).collect();
    let seq = SyntheticSequence::render(&Room::standard(), small_camera(), &indices);
    let mut slam = Slam::new(&small_config(), seq.camera);
    let mut tracked = Vec::new();
    for f in &seq.frames {
        let out = slam.process(f).unwrap();
        let pose = out.camera_from_world.expect("every frame of the room path is tracked");
        assert!(
            (pose.rotation.norm() - 1.0).abs() < 1e-9,
            "frame {}: |q| = {}",
            tracked.len(),
            pose.rotation.norm()
        );
        tracked.push(pose.inverse().translation.vector);
    }
    let traj = slam.trajectory();
    assert_eq!(traj.len(), 75);
    let est: Vec<Vector3<f64>> = traj.iter().map(|p| p.world_from_camera.translation.vector).collect();
    let gt: Vec<Vector3<f64>> = seq.truth.iter().map(|p| p.translation.vector).collect();
    let ate = ate_rmse(&est, &gt);
    let ate_tracking = ate_rmse(&tracked, &gt);
    eprintln!("ATE final {ate:.4} m, tracking {ate_tracking:.4} m");
    assert!(ate < 0.03, "final ATE {ate}, tracking ATE {ate_tracking}");
    // At 160×120 one pixel is about 2 cm on the walls; BA moves keyframes by a few of them.
    let worst = est.iter().zip(&tracked).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
    assert!(worst < 0.06, "final vs tracking poses differ by up to {worst} m");
}
