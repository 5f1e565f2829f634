//! `matmap data inspect`.

use std::path::PathBuf;

use clap::{Args, Subcommand};
use matmap_data::inspect::{DatasetFormat, InspectOptions, inspect_with};

#[derive(Subcommand, Debug)]
pub enum DataCommand {
    /// Detect a dataset's format and report counts per category and split, skipped items,
    /// image sizes and depth statistics; for a bag its topics, chunks and time span.
    Inspect(InspectArgs),
}

#[derive(Args, Debug)]
pub struct InspectArgs {
    /// Dataset folder or `.bag` file.
    pub path: PathBuf,
    /// Dataset format: auto, minc, fmd, washington, tum or rosbag.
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
    }
}
