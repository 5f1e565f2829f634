//! Loop closing on a real map: SLAM maps the room, then the tail of the map is given a
//! rigid drift (as odometry error would accumulate). Geometric verification of the last keyframe
//! against the first finds the true relative pose from descriptor matches and 3D–3D RANSAC, and
//! the correction (rigid window move, fusion, essential-graph optimisation) brings the drifted
//! keyframes back.

mod support;

use matmap_slam::Slam;
use matmap_slam::geometry::camera_centre;
use matmap_slam::loop_closing::{correct_loop, verify_loop};
use nalgebra::{Isometry3, Point3, Vector3};
use support::room::{Room, SyntheticSequence, small_camera};
use support::small_config;

#[test]
fn verified_loop_corrects_a_drifted_map() {
    let indices: Vec<usize> = (0..40).collect();
    let mut seq = SyntheticSequence::render(&Room::standard(), small_camera(), &indices);
    let mut cfg = small_config();
    cfg.loop_closing.enabled = false;
    // 400 features at 160×120 of the ray-cast room, whose unfiltered texture aliases between
    // views: descriptors of one point differ by ~65 bits 10 frames apart, so fewer BoW matches
    // pass the ratio test than at 640×480. Thresholds scaled down with the feature count.
    cfg.loop_closing.min_bow_matches = 10;
    cfg.loop_closing.min_ransac_inliers = 8;
    cfg.loop_closing.min_total_inliers = 20;
    let mut slam = Slam::new(&cfg, seq.camera);
    slam.run(&mut seq, |_, _, _| {}).unwrap();
    let mut map = slam.tracker.map.clone();
    let good: Vec<usize> = (0..map.keyframes.len()).filter(|&k| !map.keyframes[k].bad).collect();
    assert!(good.len() >= 2, "{} keyframes", good.len());
    let last = *good.last().unwrap();
    let original: Vec<Isometry3<f64>> = map.keyframes.iter().map(|k| k.camera_from_world).collect();

    // Drift: the last keyframe (and the points it created) moved by 4° and 10 cm, as if odometry
    // had drifted since its neighbour was made.
    let first_drifted = last;
    let drift = Isometry3::new(Vector3::new(0.08, -0.02, 0.06), Vector3::new(0.0, 4f64.to_radians(), 0.01));
    for k in first_drifted..map.keyframes.len() {
        map.keyframes[k].camera_from_world *= drift.inverse();
    }
    for p in map.points.iter_mut().filter(|p| p.first_kf >= first_drifted) {
        p.position = (drift * Point3::from(p.position)).coords;
    }
    // The loop keyframe: the undrifted keyframe that shares most points with the last one.
    let (&cand, _) = map.keyframes[last]
        .covisible
        .iter()
        .filter(|&(&k, _)| k < first_drifted && !map.keyframes[k].bad)
        .max_by_key(|&(&k, &w)| (w, std::cmp::Reverse(k)))
        .expect("the last keyframe sees the undrifted part");
    let error = |map: &matmap_slam::map::Map, k: usize| {
        (camera_centre(&map.keyframes[k].camera_from_world) - camera_centre(&original[k])).norm()
    };
    let before = error(&map, last);
    assert!(before > 0.05, "drift {before}");

    let (pose, matches) = verify_loop(&map, last, cand, &cfg.loop_closing).expect("the loop verifies");
    // The verified pose is the undrifted one (the loop keyframe's points were not moved).
    let verified = (camera_centre(&pose) - camera_centre(&original[last])).norm();
    assert!(verified < 0.02, "verified pose {verified} m off");
    assert!(matches.len() >= cfg.loop_closing.min_total_inliers);

    let report = correct_loop(&mut map, last, cand, pose, &matches, &cfg.loop_closing);
    assert!(report.fused_points > 0, "{report:?}");
    assert!(map.loop_edges.contains(&(last, cand)));
    let after = error(&map, last);
    eprintln!("last keyframe {last}: drift {before:.3} m → {after:.3} m, {report:?}");
    assert!(after < 0.3 * before, "last keyframe: {before} → {after}");
    // Every pose stays a proper rigid transform.
    assert!(map.keyframes.iter().all(|k| (k.camera_from_world.rotation.norm() - 1.0).abs() < 1e-9));
}
