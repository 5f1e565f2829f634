//! `matmap data inspect` and `matmap data poses`.

use std::path::PathBuf;

use clap::{Args, Subcommand};
use matmap_data::inspect::{DatasetFormat, InspectOptions, inspect_with};
use matmap_data::rosbag::poses::{PoseSource, read_bag_poses};
use matmap_data::trajectory::write_trajectory;

#[derive(Subcommand, Debug)]
pub enum DataCommand {
    /// Detect a dataset's format and report counts per category and split, skipped items,
    /// image sizes and depth statistics; for a bag its topics, chunks and time span.
    Inspect(InspectArgs),
    /// Write a bag's poses (a PoseStamped topic or a TF chain) as a TUM trajectory file, for
    /// `eval`, `map --groundtruth` or evo.
    Poses(PosesArgs),
}

#[derive(Args, Debug)]
pub struct PosesArgs {
    /// A ROS 1 `.bag`, or a ROS 2 bag (folder with metadata.yaml, `.mcap` or `.db3`).
    pub bag: PathBuf,
    /// A geometry_msgs PoseStamped topic.
    #[arg(long, value_name = "TOPIC", conflicts_with = "tf", required_unless_present = "tf")]
    pub topic: Option<String>,
    /// The /tf and /tf_static chain PARENT:CHILD (e.g. world:camera_rgb_optical_frame).
    #[arg(long, value_name = "PARENT:CHILD", value_parser = PoseSource::tf)]
    pub tf: Option<PoseSource>,
    /// The TUM trajectory file to write (timestamp tx ty tz qx qy qz qw).
    #[arg(long, short)]
    pub output: PathBuf,
}

#[derive(Args, Debug)]
pub struct InspectArgs {
    /// Dataset folder, ROS 1 `.bag` file, or ROS 2 bag (folder with metadata.yaml, `.mcap`, `.db3`).
    pub path: PathBuf,
    /// Dataset format: auto, minc, fmd, washington, tum, rosbag or rosbag2.
    #[arg(long, default_value = "auto")]
    pub format: String,
    /// Category → material table for MINC, FMD or Washington. Default: the dataset's own
    /// materials.toml, else configs/materials/<format>.toml
    /// inside the dataset folder, beside it, or under the current folder; else the built-in copy.
    #[arg(long, value_name = "FILE")]
    pub materials: Option<PathBuf>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(cmd: DataCommand) -> anyhow::Result<()> {
    match cmd {
        DataCommand::Inspect(a) => {
            let format = match a.format.as_str() {
                "auto" => None,
                other => Some(other.parse::<DatasetFormat>().map_err(anyhow::Error::msg)?),
            };
            let opts = InspectOptions { materials: a.materials, ..Default::default() };
            let report = inspect_with(&a.path, format, &opts)?;
            if a.json {
                super::print_json(&report)
            } else {
                print!("{report}");
                Ok(())
            }
        }
        DataCommand::Poses(a) => {
            let source = a.topic.map(PoseSource::Topic).or(a.tf).expect("clap requires --topic or --tf");
            let poses = read_bag_poses(&a.bag, &source)?;
            write_trajectory(&a.output, &poses)?;
            let (t0, t1) = (poses[0].timestamp, poses[poses.len() - 1].timestamp);
            println!("{} poses ({t0:.6} – {t1:.6}) written to {}", poses.len(), a.output.display());
            Ok(())
        }
    }
}
