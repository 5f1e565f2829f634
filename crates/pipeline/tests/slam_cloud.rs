//! `matmap slam --cloud`'s job: SLAM over the rendered box room, then the keyframes' dense cloud
//! placed by the optimised keyframe poses lies on the room's surfaces.

#[path = "../../slam/tests/support/mod.rs"]
mod support;

use matmap_mapping::MappingConfig;
use matmap_pipeline::slam_job::run_slam;
use matmap_slam::{Slam, SlamConfig};
use support::room::{Room, SyntheticSequence, small_camera};

#[test]
fn the_dense_cloud_lies_on_the_room_surfaces() {
    let indices: Vec<usize> = (0..30).collect();
    let mut seq = SyntheticSequence::render(&Room::standard(), small_camera(), &indices);
    let truth = seq.truth.clone();
    // The SLAM tests' settings for 160×120 frames (crates/slam/tests/slam_synthetic.rs).
    let mut config = SlamConfig::default();
    config.orb.n_features = 400;
    config.orb.n_levels = 5;
    config.tracking.min_init_points = 150;
    config.tracking.min_new_points = 50;
    config.local_mapping.threaded = false;
    let mut slam = Slam::new(&config, seq.camera);
    let cloud_config = MappingConfig::default().cloud;
    let run = run_slam(&mut slam, &mut seq, Some(&cloud_config), |_, _| {}).unwrap();
    assert_eq!(run.trajectory.len(), 30);
    let cloud = run.cloud.unwrap();
    assert_eq!(cloud.keyframes.len(), run.summary.keyframes_created);
    let (points, _) = cloud.grid.points();
    assert!(points.len() > 300, "{} dense points", points.len());
    // The SLAM frame is the first camera's: map the cloud with the first true pose.
    let room = Room::standard();
    let near = points
        .iter()
        .filter(|p| {
            let w = truth[0] * nalgebra::Point3::new(p[0] as f64, p[1] as f64, p[2] as f64);
            room.surface_distance(&w.coords) < 0.04
        })
        .count();
    assert!(near as f64 >= 0.95 * points.len() as f64, "{near} of {} points within 4 cm", points.len());
}
