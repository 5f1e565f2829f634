//! `--sequence PATH` for the commands that read RGB-D streams: a TUM folder or a ROS1 bag (SPEC §4, §6).

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;
use matmap_data::rosbag::{BagRgbdSource, BagTopics};
use matmap_data::trajectory::{StampedPose, read_trajectory};
use matmap_data::tum::{TumOptions, TumSequence};
use matmap_data::{Camera, RgbdSource};

#[derive(Args, Debug, Clone)]
pub struct SequenceArgs {
    /// TUM RGB-D sequence folder (rgb.txt, depth.txt, rgb/, depth/) or a ROS1 `.bag`.
    #[arg(long)]
    pub sequence: PathBuf,
    /// Camera intrinsics JSON (`{"fx","fy","cx","cy","width","height","depth_scale"}`), overriding
    /// the sequence's camera.json, freiburg preset or CameraInfo.
    #[arg(long)]
    pub camera: Option<PathBuf>,
    /// Ground-truth trajectory (TUM format); default: the folder's groundtruth.txt.
    #[arg(long)]
    pub groundtruth: Option<PathBuf>,
    /// Bag topic of the colour images.
    #[arg(long, default_value = "/camera/rgb/image_color")]
    pub rgb_topic: String,
    /// Bag topic of the depth images (registered to colour).
    #[arg(long, default_value = "/camera/depth/image")]
    pub depth_topic: String,
    /// Bag topic of the colour camera's CameraInfo (ignored when --camera is given).
    #[arg(long, default_value = "/camera/rgb/camera_info")]
    pub camera_info_topic: String,
}

pub struct OpenedSequence {
    pub source: Box<dyn RgbdSource>,
    pub groundtruth: Option<Vec<StampedPose>>,
}

fn is_bag(path: &Path) -> bool {
    path.is_file()
}

pub fn open(args: &SequenceArgs) -> anyhow::Result<OpenedSequence> {
    let camera = args.camera.as_deref().map(Camera::load).transpose()?;
    let path = &args.sequence;
    let mut opened = if is_bag(path) {
        let topics = BagTopics {
            rgb: args.rgb_topic.clone(),
            depth: args.depth_topic.clone(),
            camera_info: camera.is_none().then(|| args.camera_info_topic.clone()),
        };
        let bag = BagRgbdSource::open(path, &topics, camera)
            .with_context(|| format!("opening bag {}", path.display()))?;
        OpenedSequence { source: Box::new(bag), groundtruth: None }
    } else {
        let opts = TumOptions { camera, ..TumOptions::default() };
        let seq =
            TumSequence::open(path, &opts).with_context(|| format!("opening sequence {}", path.display()))?;
        let groundtruth = seq.groundtruth().map(|g| g.to_vec());
        OpenedSequence { source: Box::new(seq), groundtruth }
    };
    if let Some(gt) = &args.groundtruth {
        opened.groundtruth = Some(read_trajectory(gt)?);
    }
    Ok(opened)
}
