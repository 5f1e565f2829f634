//! `--sequence PATH` for the commands that read RGB-D streams: a TUM folder, a ROS 1 bag or a
//! ROS 2 bag (docs/datasets.md).

use std::path::PathBuf;

use clap::Args;
use matmap_data::rosbag::poses::PoseSource;
use matmap_pipeline::{OpenedSequence, SequenceInput, open_sequence};

#[derive(Args, Debug, Clone)]
pub struct SequenceArgs {
    /// TUM RGB-D sequence folder (rgb.txt, depth.txt, rgb/, depth/), a ROS 1 `.bag`, or a ROS 2
    /// bag (folder with metadata.yaml, or one `.mcap` / `.db3` file).
    #[arg(long)]
    pub sequence: PathBuf,
    /// Camera intrinsics JSON (`{"fx","fy","cx","cy","width","height","depth_scale"}`), overriding
    /// the sequence's camera.json, freiburg preset or CameraInfo.
    #[arg(long)]
    pub camera: Option<PathBuf>,
    /// Ground-truth trajectory (TUM format); default: the folder's groundtruth.txt.
    #[arg(long, conflicts_with_all = ["groundtruth_topic", "groundtruth_tf"])]
    pub groundtruth: Option<PathBuf>,
    /// Bags: ground truth from a geometry_msgs PoseStamped topic of the bag.
    #[arg(long, value_name = "TOPIC", conflicts_with = "groundtruth_tf")]
    pub groundtruth_topic: Option<String>,
    /// Bags: ground truth from the /tf and /tf_static chain PARENT:CHILD (e.g.
    /// world:camera_rgb_optical_frame).
    #[arg(long, value_name = "PARENT:CHILD", value_parser = PoseSource::tf)]
    pub groundtruth_tf: Option<PoseSource>,
    /// Bag topic of the colour images.
    #[arg(long, default_value = "/camera/rgb/image_color")]
    pub rgb_topic: String,
    /// Bag topic of the depth images (registered to colour).
    #[arg(long, default_value = "/camera/depth/image")]
    pub depth_topic: String,
    /// Bag topic of the colour camera's CameraInfo (ignored when --camera is given).
    #[arg(long, default_value = "/camera/rgb/camera_info")]
    pub camera_info_topic: String,
    /// Read only the first N frames (a quick check of a set-up on the start of a sequence).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    pub max_frames: Option<u64>,
}

impl SequenceArgs {
    pub fn input(&self) -> SequenceInput {
        SequenceInput {
            path: self.sequence.clone(),
            camera: self.camera.clone(),
            groundtruth: self.groundtruth.clone(),
            groundtruth_poses: self
                .groundtruth_topic
                .clone()
                .map(PoseSource::Topic)
                .or_else(|| self.groundtruth_tf.clone()),
            rgb_topic: self.rgb_topic.clone(),
            depth_topic: self.depth_topic.clone(),
            camera_info_topic: self.camera_info_topic.clone(),
            max_frames: self.max_frames.map(|n| n as usize),
        }
    }
}

/// Opens `--sequence` with its overrides.
pub fn open(args: &SequenceArgs) -> anyhow::Result<OpenedSequence> {
    Ok(open_sequence(&args.input())?)
}
