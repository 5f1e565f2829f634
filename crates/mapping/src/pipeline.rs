//! Algorithm 1 of the paper as an online loop: frames in, poses and detections per frame,
//! keyframes into the [`SemanticMap`], VOXM + MSCC + propagation after every keyframe, and the map
//! folder (docs/formats.md) out.
//!
//! Poses and detections come through two small traits so that ground truth, SLAM, a
//! `detections.jsonl` file or the detector + classifier checkpoints can drive the same loop.

use std::path::{Path, PathBuf};

use matmap_data::associate::nearest;
use matmap_data::detections::{Detection, DetectionSource};
use matmap_data::trajectory::{StampedPose, write_trajectory};
use matmap_data::{Camera, RgbdFrame, RgbdSource};
use nalgebra::Isometry3;

use super::config::{KeyframeConfig, MappingConfig};
use super::map::{LabelledCloud, SavedMap, SemanticMap};
use super::ply::write_ply;
use super::state::{MapState, StateView};
use crate::error::{MappingError, Result};
use matmap_data::manifest;
use matmap_data::profile::{KeyframeTimes, Profile};

/// The camera pose of one frame, and whether the pose source made it a keyframe.
#[derive(Debug, Clone)]
pub struct PoseEstimate {
    pub world_from_camera: Isometry3<f64>,
    /// `Some` when the source decides keyframes (SLAM); `None` lets the keyframe policy decide.
    pub keyframe: Option<bool>,
    /// Corrected poses of all keyframes so far, after a bundle adjustment or loop closure.
    pub corrected_keyframes: Option<Vec<Isometry3<f64>>>,
    /// Milliseconds the source spent on this frame (VSLAM in the profile).
    pub ms: f64,
}

pub trait PoseSource {
    /// `None` when no pose is known for this frame (tracking lost, no ground truth near it).
    fn pose(&mut self, frame: &RgbdFrame) -> Result<Option<PoseEstimate>>;
    /// The map took the frame of the last [`PoseSource::pose`] as a keyframe: a source that
    /// corrects poses reports that frame's pose in later `corrected_keyframes`.
    fn keyframe_taken(&mut self) {}
}

/// Ground-truth poses, looked up at the nearest stamp within `max_difference` seconds.
pub struct GroundTruthPoses {
    poses: Vec<StampedPose>,
    max_difference: f64,
}

impl GroundTruthPoses {
    pub fn new(mut poses: Vec<StampedPose>, max_difference: f64) -> Self {
        poses.sort_by(|a, b| a.timestamp.total_cmp(&b.timestamp));
        GroundTruthPoses { poses, max_difference }
    }
}

impl PoseSource for GroundTruthPoses {
    fn pose(&mut self, frame: &RgbdFrame) -> Result<Option<PoseEstimate>> {
        Ok(nearest(&self.poses, frame.timestamp, |p| p.timestamp)
            .filter(|(_, d)| *d <= self.max_difference)
            .map(|(i, _)| PoseEstimate {
                world_from_camera: self.poses[i].world_from_camera,
                keyframe: None,
                corrected_keyframes: None,
                ms: 0.0,
            }))
    }
}

/// Decides keyframes by motion when the pose source does not.
pub struct KeyframePolicy {
    cfg: KeyframeConfig,
    last: Option<(Isometry3<f64>, usize)>,
}

impl KeyframePolicy {
    pub fn new(cfg: KeyframeConfig) -> Self {
        KeyframePolicy { cfg, last: None }
    }

    pub fn is_keyframe(&mut self, pose: &Isometry3<f64>, frame_index: usize) -> bool {
        let take = match &self.last {
            None => true,
            Some((p, i)) => {
                let d = p.inverse() * pose;
                d.translation.vector.norm() >= self.cfg.min_translation
                    || d.rotation.angle().to_degrees() >= self.cfg.min_rotation_deg
                    || frame_index - i >= self.cfg.max_frames
            }
        };
        if take {
            self.last = Some((*pose, frame_index));
        }
        take
    }
}

/// Everything a mapping run produced.
pub struct MapRun {
    pub map: SemanticMap,
    pub cloud: LabelledCloud,
    pub trajectory: Vec<StampedPose>,
    pub profile: Profile,
    pub frames: usize,
    pub frames_without_pose: usize,
    /// Frames skipped because a resumed state had already consumed them.
    pub frames_resumed: usize,
}

/// What an observer of the run sees each time the map took in a keyframe.
pub struct KeyframeView<'a> {
    /// Keyframes mapped so far, this one included, minus one.
    pub keyframe: usize,
    pub frame: &'a RgbdFrame,
    pub camera: Camera,
    pub world_from_camera: Isometry3<f64>,
    /// The keyframe's detections (boxes with class and material).
    pub detections: &'a [Detection],
    pub map: &'a SemanticMap,
    /// Every frame's pose so far.
    pub trajectory: &'a [StampedPose],
}

/// Follows a run keyframe by keyframe (a live viewer, a recording); an error stops the run.
pub trait KeyframeObserver {
    fn keyframe(&mut self, view: &KeyframeView) -> std::result::Result<(), String>;
    /// After the last keyframe, with the final map.
    fn finish(&mut self, _map: &SemanticMap) -> std::result::Result<(), String> {
        Ok(())
    }
}

/// Resume and checkpoint settings of a run, and who follows it.
#[derive(Default)]
pub struct RunOptions {
    /// State of an interrupted run to continue from.
    pub resume: Option<MapState>,
    /// Where to write `map.state`, and after how many keyframes.
    pub checkpoint: Option<(PathBuf, usize)>,
    /// Fingerprint of the inputs (sequence, poses, detections), saved in `map.state`; a resumed
    /// state must carry the same.
    pub inputs_hash: u64,
    pub observer: Option<Box<dyn KeyframeObserver>>,
}

/// A fingerprint of the mapping config, so a state is only resumed with the config that made it.
pub fn config_hash(config: &MappingConfig) -> u64 {
    matmap_data::manifest::fnv1a64(toml::to_string(config).unwrap_or_default().as_bytes())
}

/// Runs the online loop over `source` until it ends. `progress(frame_index, frames_hint)` is called
/// after every frame.
pub fn run_mapping(
    source: &mut dyn RgbdSource,
    poses: &mut dyn PoseSource,
    detector: &mut dyn DetectionSource,
    config: MappingConfig,
    options: RunOptions,
    mut progress: impl FnMut(usize, Option<usize>),
) -> Result<MapRun> {
    let mut options = options;
    let hint = source.len_hint();
    let hash = config_hash(&config);
    let config_keyframes = config.keyframes.clone();
    let mut policy = KeyframePolicy::new(config.keyframes.clone());
    let camera = source.camera();
    let (mut map, mut trajectory, mut times, mut frames, mut lost, resumed) = match options.resume {
        Some(st) => {
            if st.config_hash != hash {
                return Err(MappingError::Config("the saved map state was made with a different mapping config; remove map.state or use the same --config".into()));
            }
            if st.inputs_hash != options.inputs_hash {
                return Err(MappingError::Config(
                    "the saved map state was made from other inputs (another sequence, poses or detections); \
                     remove map.state or resume with the inputs that made it"
                        .into(),
                ));
            }
            let skipped = source.skip_frames(st.frames_done)?;
            if skipped != st.frames_done {
                return Err(MappingError::Config(format!(
                    "the saved state consumed {} frames but the sequence has only {skipped}",
                    st.frames_done
                )));
            }
            policy.last = st.policy_last;
            let saved = SavedMap {
                keyframes: st.keyframes,
                settled_keyframes: st.settled_keyframes,
                cells: st.cells,
                tracks: st.tracks,
                classes: st.classes,
                room_planes: st.room_planes,
            };
            let map = SemanticMap::restore(config, camera, saved);
            (map, st.trajectory, st.times, st.frames_done, st.frames_without_pose, st.frames_done)
        }
        None => (SemanticMap::new(config, camera), Vec::new(), Vec::new(), 0, 0, 0),
    };
    // The last frame read, when it has a pose and was not mapped: with `last_frame` it is mapped
    // once the input ends, so what the camera saw last is in the map too.
    let mut unmapped_last: Option<(RgbdFrame, Isometry3<f64>, f64)> = None;
    let mut ended = false;
    while !ended {
        let (frame, world_from_camera, vslam_ms) = match source.next_frame() {
            Some(frame) => {
                let frame = frame?;
                let index = frames;
                frames += 1;
                unmapped_last = None;
                let Some(est) = poses.pose(&frame)? else {
                    lost += 1;
                    progress(frames, hint);
                    continue;
                };
                trajectory.push(StampedPose::new(frame.timestamp, est.world_from_camera));
                if let Some(corrected) = &est.corrected_keyframes {
                    map.update_poses(corrected);
                }
                let keyframe = match est.keyframe {
                    None => policy.is_keyframe(&est.world_from_camera, index),
                    Some(slam) => {
                        let moved = config_keyframes.motion_with_slam
                            && policy.is_keyframe(&est.world_from_camera, index);
                        if slam && !moved {
                            policy.last = Some((est.world_from_camera, index));
                        }
                        slam || moved
                    }
                };
                if !keyframe {
                    unmapped_last = Some((frame, est.world_from_camera, est.ms));
                    progress(frames, hint);
                    continue;
                }
                (frame, est.world_from_camera, est.ms)
            }
            None => {
                ended = true;
                match unmapped_last.take() {
                    Some(last) if config_keyframes.last_frame => last,
                    _ => break,
                }
            }
        };
        {
            let det = detector.detect(&frame).map_err(MappingError::Detections)?;
            map.add_keyframe(&frame, world_from_camera, &det.detections);
            poses.keyframe_taken();
            let stage = map.update();
            times.push(KeyframeTimes {
                obj: det.obj_ms,
                mcn: det.mcn_ms,
                vslam: vslam_ms,
                cloud: stage.cloud_ms,
                voxm: stage.voxm_ms,
                propagation: stage.propagation_ms,
            });
            if let Some(obs) = options.observer.as_mut() {
                let view = KeyframeView {
                    keyframe: map.keyframes().len() - 1,
                    frame: &frame,
                    camera,
                    world_from_camera,
                    detections: &det.detections,
                    map: &map,
                    trajectory: &trajectory,
                };
                obs.keyframe(&view).map_err(MappingError::Config)?;
            }
            if let Some((path, every)) = &options.checkpoint
                && map.keyframes().len() % (*every).max(1) == 0
            {
                let cells = map.cloud.saved_cells();
                let view = StateView {
                    frames_done: frames,
                    frames_without_pose: lost,
                    keyframes: map.keyframes(),
                    tracks: &map.tracks,
                    classes: map.classes(),
                    trajectory: &trajectory,
                    times: &times,
                    policy_last: policy.last,
                    room_planes: map.room_planes(),
                    settled_keyframes: map.cloud.settled(),
                    cells: &cells,
                    config_hash: hash,
                    inputs_hash: options.inputs_hash,
                };
                view.save(path)?;
            }
        }
        progress(frames, hint);
    }
    if map.keyframes().is_empty() {
        return Err(MappingError::Config(format!(
            "no keyframe was mapped: {frames} frames read, {lost} without a pose"
        )));
    }
    if map.has_pending_changes() {
        map.update();
    }
    if let Some(obs) = options.observer.as_mut() {
        obs.finish(&map).map_err(MappingError::Config)?;
    }
    let cloud = map.cloud();
    Ok(MapRun {
        profile: Profile::from_keyframes(&times, frames),
        map,
        cloud,
        trajectory,
        frames,
        frames_without_pose: lost,
        frames_resumed: resumed,
    })
}

/// Writes `map.ply`, `objects.json`, `trajectory.txt` and `profile.json` into `out`, each atomically.
pub fn write_map_folder(out: &Path, run: &MapRun) -> Result<()> {
    std::fs::create_dir_all(out).map_err(|e| MappingError::io(out, e))?;
    // The four files are one set: the manifest goes first and comes back last.
    manifest::retract(out)?;
    write_ply(&out.join("map.ply"), &run.cloud)?;
    matmap_data::fsutil::write_atomic(&out.join("objects.json"), to_json(&run.cloud.objects).as_bytes())?;
    matmap_data::fsutil::write_atomic(&out.join("profile.json"), to_json(&run.profile).as_bytes())?;
    write_trajectory(&out.join("trajectory.txt"), &run.trajectory)?;
    manifest::commit(out, MAP_FOLDER_FORMAT, &MAP_FILES)?;
    Ok(())
}

/// The `format` of a map folder's `manifest.json`.
pub const MAP_FOLDER_FORMAT: &str = "matmap-map-folder/1";
/// The files of a map folder, committed as one set.
pub const MAP_FILES: [&str; 4] = ["map.ply", "objects.json", "trajectory.txt", "profile.json"];

fn to_json<T: serde::Serialize>(value: &T) -> String {
    serde_json::to_string_pretty(value).expect("plain data serialises")
}

/// Poses from the RGB-D SLAM of this crate: SLAM decides keyframes, and after every local bundle
/// adjustment the semantic keyframes are re-posed from SLAM's optimised keyframes, so the labelled
/// cloud follows the corrections.
pub struct SlamPoses {
    slam: matmap_slam::Slam,
    /// SLAM frame index of each semantic keyframe.
    keyframe_frames: Vec<usize>,
    pub lost_frames: usize,
}

impl SlamPoses {
    pub fn new(slam: matmap_slam::Slam) -> Self {
        SlamPoses { slam, keyframe_frames: Vec::new(), lost_frames: 0 }
    }

    pub fn slam(&self) -> &matmap_slam::Slam {
        &self.slam
    }
}

impl PoseSource for SlamPoses {
    fn keyframe_taken(&mut self) {
        if let Some(i) = self.slam.frames_processed().checked_sub(1) {
            self.keyframe_frames.push(i);
        }
    }

    fn pose(&mut self, frame: &RgbdFrame) -> Result<Option<PoseEstimate>> {
        let t0 = std::time::Instant::now();
        let out = self.slam.process(frame).map_err(|e| MappingError::Config(format!("SLAM: {e}")))?;
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        // Tracking keeps world-to-camera poses (T_cw, as ORB-SLAM); the map wants camera-to-map.
        let Some(pose) = out.camera_from_world.map(|t_cw| t_cw.inverse()) else {
            self.lost_frames += 1;
            return Ok(None);
        };
        let keyframe = out.new_keyframe.is_some();
        let corrected_keyframes = out.mapping.as_ref().map(|_| {
            self.keyframe_frames
                .iter()
                .map(|&f| self.slam.frame_pose(f).unwrap_or_else(Isometry3::identity))
                .collect()
        });
        Ok(Some(PoseEstimate { world_from_camera: pose, keyframe: Some(keyframe), corrected_keyframes, ms }))
    }
}
