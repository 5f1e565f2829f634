//! Robustness of RGB-D SLAM on bad input: blank frames, frames without depth, a
//! dropped-frame gap and a fast rotation must not panic; loss is reported and relocalisation
//! recovers once the camera sees the mapped scene again.

mod support;

use image::{Rgb, RgbImage};
use matmap_data::frame::RgbdFrame;
use matmap_slam::{Slam, SlamError, TrackingState};
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use support::room::{Room, SyntheticSequence, ate_rmse, path_pose, small_camera};
use support::small_config;

fn blank(ts: f64) -> RgbdFrame {
    let cam = small_camera();
    RgbdFrame {
        timestamp: ts,
        depth_timestamp: ts,
        rgb: RgbImage::from_pixel(cam.width, cam.height, Rgb([128, 128, 128])),
        depth: vec![1.5; (cam.width * cam.height) as usize],
    }
}

/// Runs `frames`, returning the SLAM system and each frame's state.
fn run(frames: &[RgbdFrame]) -> (Slam, Vec<TrackingState>) {
    let mut slam = Slam::new(&small_config(), small_camera());
    let states = frames.iter().map(|f| slam.process(f).expect("frames fit the camera").state).collect();
    (slam, states)
}

#[test]
fn blank_frames_are_lost_then_relocalised() {
    let room = Room::standard();
    let cam = small_camera();
    let mut frames: Vec<RgbdFrame> =
        (0..12).map(|i| room.render(&cam, &path_pose(i), i as f64 / 30.0)).collect();
    for k in 0..3 {
        frames.push(blank((12 + k) as f64 / 30.0));
    }
    frames.extend((15..20).map(|i| room.render(&cam, &path_pose(i), i as f64 / 30.0)));
    let (slam, states) = run(&frames);
    assert!(states[..12].iter().all(|&s| s == TrackingState::Ok), "{states:?}");
    assert!(states[12..15].iter().all(|&s| s == TrackingState::Lost), "{states:?}");
    assert_eq!(*states.last().unwrap(), TrackingState::Ok, "{states:?}");
    let s = slam.summary();
    assert_eq!(s.lost_frames, 3);
    assert_eq!(s.relocalisations, 1);
    // Lost frames have no pose in the trajectory; the relocalised ones are where they belong.
    let traj = slam.trajectory();
    assert_eq!(traj.len(), 17);
    let est: Vec<Vector3<f64>> = traj.iter().map(|p| p.world_from_camera.translation.vector).collect();
    let gt: Vec<Vector3<f64>> = (0..12).chain(15..20).map(|i| path_pose(i).translation.vector).collect();
    let ate = ate_rmse(&est, &gt);
    assert!(ate < 0.03, "ATE {ate} over the tracked and relocalised frames");
}

#[test]
fn blank_start_waits_for_initialisation() {
    let room = Room::standard();
    let cam = small_camera();
    let mut frames = vec![blank(0.0), blank(1.0 / 30.0)];
    frames.extend((2..8).map(|i| room.render(&cam, &path_pose(i), i as f64 / 30.0)));
    let (slam, states) = run(&frames);
    assert_eq!(&states[..2], &[TrackingState::NotInitialized; 2]);
    assert!(states[2..].iter().all(|&s| s == TrackingState::Ok), "{states:?}");
    assert_eq!(slam.summary().lost_frames, 0);
}

#[test]
fn frames_without_depth_do_not_break_tracking() {
    let room = Room::standard();
    let cam = small_camera();
    let mut frames: Vec<RgbdFrame> =
        (0..16).map(|i| room.render(&cam, &path_pose(i), i as f64 / 30.0)).collect();
    for f in frames.iter_mut().skip(8).take(4) {
        f.depth.iter_mut().for_each(|d| *d = 0.0);
    }
    let (slam, states) = run(&frames);
    // Known map points still constrain the pose monocularly; nothing panics and the
    // sequence ends tracked.
    assert_eq!(*states.last().unwrap(), TrackingState::Ok, "{states:?}");
    assert!(slam.summary().tracked_frames >= 12, "{:?}", slam.summary());
}

#[test]
fn dropped_frame_gap_keeps_the_trajectory_consistent() {
    let indices: Vec<usize> = (0..10).chain(18..28).collect();
    let seq = SyntheticSequence::render(&Room::standard(), small_camera(), &indices);
    let (slam, states) = run(&seq.frames);
    assert_eq!(*states.last().unwrap(), TrackingState::Ok, "{states:?}");
    let traj = slam.trajectory();
    assert!(traj.len() >= 18, "{} poses", traj.len());
    let pos: Vec<Vector3<f64>> = traj.iter().map(|p| p.world_from_camera.translation.vector).collect();
    let gt: Vec<Vector3<f64>> = traj
        .iter()
        .map(|p| {
            let k = seq.frames.iter().position(|f| f.timestamp == p.timestamp).unwrap();
            seq.truth[k].translation.vector
        })
        .collect();
    let ate = ate_rmse(&pos, &gt);
    assert!(ate < 0.03, "ATE {ate}");
}

#[test]
fn fast_rotation_is_lost_and_recovered() {
    let room = Room::standard();
    let cam = small_camera();
    let mut frames: Vec<RgbdFrame> =
        (0..10).map(|i| room.render(&cam, &path_pose(i), i as f64 / 30.0)).collect();
    // Two frames whipped 70° and 140° around the vertical axis, then back on the path.
    for (k, angle) in [70f64, 140.0].iter().enumerate() {
        let p = path_pose(10);
        let whip = Isometry3::from_parts(
            p.translation,
            p.rotation * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), angle.to_radians()),
        );
        frames.push(room.render(&cam, &whip, (10 + k) as f64 / 30.0));
    }
    frames.extend((12..16).map(|i| room.render(&cam, &path_pose(i), i as f64 / 30.0)));
    let (slam, states) = run(&frames);
    assert!(states[10..12].contains(&TrackingState::Lost), "{states:?}");
    assert_eq!(*states.last().unwrap(), TrackingState::Ok, "{states:?}");
    assert!(slam.summary().relocalisations >= 1);
}

#[test]
fn frame_of_the_wrong_size_is_an_error() {
    let mut slam = Slam::new(&small_config(), small_camera());
    let f = RgbdFrame {
        timestamp: 3.5,
        depth_timestamp: 3.5,
        rgb: RgbImage::new(64, 48),
        depth: vec![0.0; 64 * 48],
    };
    let e = slam.process(&f).unwrap_err();
    assert!(matches!(e, SlamError::Frame { .. }));
    assert!(e.to_string().contains("t=3.5") && e.to_string().contains("64×48"), "{e}");
    let mut f2 = blank(4.0);
    f2.depth.pop();
    assert!(slam.process(&f2).unwrap_err().to_string().contains("depth"));
}
