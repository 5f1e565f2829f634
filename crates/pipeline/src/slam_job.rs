//! `matmap slam` as a job: SLAM over a sequence, its trajectory, and optionally the keyframes'
//! dense cloud ([`matmap_mapping::cloud`]) placed by the final, optimised keyframe poses.

use matmap_data::RgbdSource;
use matmap_data::trajectory::StampedPose;
use matmap_mapping::cloud::{KeyframeCloud, MappedKeyframe, sample_frame};
use matmap_mapping::config::CloudConfig;
use matmap_slam::{FrameOutcome, Slam, SlamSummary};

use crate::error::Result;

/// What a SLAM run produced.
pub struct SlamRun {
    pub summary: SlamSummary,
    /// The camera trajectory of the tracked frames (`world_from_camera`, TUM format).
    pub trajectory: Vec<StampedPose>,
    /// The keyframes' poses only (ORB-SLAM's `KeyFrameTrajectory.txt`).
    pub keyframe_trajectory: Vec<StampedPose>,
    pub cloud: Option<KeyframeCloud>,
}

/// Runs `slam` over `source`; with `cloud`, keeps each new keyframe's sampled pixels and builds
/// the dense cloud from the keyframe poses at the end. `on_frame(index, outcome)` after each frame.
pub fn run_slam(
    slam: &mut Slam,
    source: &mut dyn RgbdSource,
    cloud: Option<&CloudConfig>,
    mut on_frame: impl FnMut(usize, &FrameOutcome),
) -> Result<SlamRun> {
    let camera = source.camera();
    // (frame index, keyframe points without a pose yet)
    let mut keyframes: Vec<(usize, MappedKeyframe)> = Vec::new();
    let summary = slam.run(source, |index, frame, out| {
        if let (Some(cfg), Some(_)) = (cloud, out.new_keyframe) {
            let samples = sample_frame(frame, &camera, cfg, &[]);
            let pending = MappedKeyframe {
                timestamp: frame.timestamp,
                world_from_camera: nalgebra::Isometry3::identity(),
                points_cam: samples.points,
                colours: samples.colours,
                labels: Vec::new(),
            };
            keyframes.push((index, pending));
        }
        on_frame(index, out);
    })?;
    let cloud = cloud.map(|cfg| {
        let mut c = KeyframeCloud::new(cfg.point_voxel);
        let mut changed = Vec::new();
        for (index, mut k) in keyframes {
            // A keyframe's frame is posed through its reference keyframe, so culled keyframes
            // follow the keyframe that replaced them.
            if let Some(pose) = slam.frame_pose(index) {
                k.world_from_camera = pose;
                c.add(k, &mut changed);
            }
        }
        c
    });
    Ok(SlamRun {
        summary,
        trajectory: slam.trajectory(),
        keyframe_trajectory: slam.keyframe_trajectory(),
        cloud,
    })
}
