//! Opening an RGB-D sequence for the jobs: a TUM RGB-D folder, a ROS 1 bag or a ROS 2 bag
//! (docs/datasets.md), with its ground-truth trajectory when it has one.

use std::path::{Path, PathBuf};

use matmap_data::frame::FirstFrames;
use matmap_data::rosbag::poses::{PoseSource, read_bag_poses};
use matmap_data::rosbag::{BagRgbdSource, BagTopics, RgbdBag};
use matmap_data::rosbag2::{Bag2, is_rosbag2};
use matmap_data::trajectory::{StampedPose, read_trajectory};
use matmap_data::tum::{TumOptions, TumSequence};
use matmap_data::{Camera, RgbdSource};

use crate::error::{PipelineError, Result};

/// Where a sequence is and how to read it.
#[derive(Debug, Clone)]
pub struct SequenceInput {
    /// A TUM folder (rgb.txt, depth.txt, rgb/, depth/), a ROS 1 `.bag` file, or a ROS 2 bag
    /// (a folder with metadata.yaml, or one `.mcap` / `.db3` file).
    pub path: PathBuf,
    /// Camera intrinsics JSON overriding the sequence's own camera.
    pub camera: Option<PathBuf>,
    /// A ground-truth trajectory (TUM format) overriding the folder's `groundtruth.txt`.
    pub groundtruth: Option<PathBuf>,
    /// Ground truth from the bag itself: a PoseStamped topic or a TF chain.
    pub groundtruth_poses: Option<PoseSource>,
    /// Bag topics: colour images, registered depth images, the colour camera's CameraInfo.
    pub rgb_topic: String,
    pub depth_topic: String,
    pub camera_info_topic: String,
    /// Read only the first frames.
    pub max_frames: Option<usize>,
}

impl SequenceInput {
    /// A TUM folder or bag with the default topics and no overrides.
    pub fn new(path: impl Into<PathBuf>) -> Self {
        SequenceInput {
            path: path.into(),
            camera: None,
            groundtruth: None,
            groundtruth_poses: None,
            rgb_topic: "/camera/rgb/image_color".into(),
            depth_topic: "/camera/depth/image".into(),
            camera_info_topic: "/camera/rgb/camera_info".into(),
            max_frames: None,
        }
    }
}

/// An open sequence: its frames and, when known, its ground-truth poses.
pub struct OpenedSequence {
    pub source: Box<dyn RgbdSource>,
    pub groundtruth: Option<Vec<StampedPose>>,
}

/// A ROS 1 bag is a file that is neither a ROS 2 storage file nor a folder.
fn is_ros1_bag(path: &Path) -> bool {
    path.is_file() && !is_rosbag2(path)
}

/// Opens the sequence; errors name the file and the problem.
pub fn open_sequence(input: &SequenceInput) -> Result<OpenedSequence> {
    let camera = input.camera.as_deref().map(Camera::load).transpose()?;
    let path = &input.path;
    let topics = BagTopics {
        rgb: input.rgb_topic.clone(),
        depth: input.depth_topic.clone(),
        camera_info: camera.is_none().then(|| input.camera_info_topic.clone()),
    };
    let bag_poses = |path: &Path| -> Result<Option<Vec<StampedPose>>> {
        match &input.groundtruth_poses {
            Some(src) => Ok(Some(read_bag_poses(path, src).map_err(|e| opening("bag", path, e.into()))?)),
            None => Ok(None),
        }
    };
    let mut opened = if is_rosbag2(path) {
        let bag = Bag2::open(path)
            .and_then(|b| RgbdBag::new(b, &topics, camera))
            .map_err(|e| opening("bag", path, e.into()))?;
        OpenedSequence { source: Box::new(bag), groundtruth: bag_poses(path)? }
    } else if is_ros1_bag(path) {
        let bag = BagRgbdSource::open(path, &topics, camera).map_err(|e| opening("bag", path, e.into()))?;
        OpenedSequence { source: Box::new(bag), groundtruth: bag_poses(path)? }
    } else {
        if input.groundtruth_poses.is_some() {
            return Err(opening(
                "sequence",
                path,
                PipelineError::from(matmap_data::DataError::format(
                    path,
                    "a ground-truth topic or TF chain needs a bag; a TUM folder has groundtruth.txt",
                )),
            ));
        }
        let opts = TumOptions { camera, ..TumOptions::default() };
        let seq = TumSequence::open(path, &opts).map_err(|e| opening("sequence", path, e.into()))?;
        let groundtruth = seq.groundtruth().map(|g| g.to_vec());
        OpenedSequence { source: Box::new(seq), groundtruth }
    };
    if let Some(gt) = &input.groundtruth {
        opened.groundtruth = Some(read_trajectory(gt)?);
    }
    if let Some(n) = input.max_frames {
        opened.source = Box::new(FirstFrames::new(opened.source, n));
    }
    Ok(opened)
}

/// The error of a sequence that could not be opened (`what` is `bag` or `sequence`).
pub(crate) fn opening(what: &'static str, path: &Path, source: PipelineError) -> PipelineError {
    PipelineError::Open { what, path: path.to_path_buf(), source: Box::new(source) }
}
