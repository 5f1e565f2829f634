//! Subcommands of `matmap`, one file each.

mod data;
mod slam;

use clap::{Parser, Subcommand};

#[derive(Parser, Debug)]
#[command(name = "matmap", version, about = "RGB-D material classification and semantic material mapping", long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Inspect datasets (MINC-2500, FMD, Washington RGB-D, TUM RGB-D, ROS1 bags).
    #[command(subcommand)]
    Data(data::DataCommand),
    /// Run RGB-D SLAM over a sequence and write the camera trajectory (TUM format).
    Slam(slam::SlamArgs),
}

pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Data(cmd) => data::run(cmd),
        Command::Slam(args) => slam::run(args),
    }
}

/// Prints one JSON document on stdout and nothing else (SPEC §6).
pub fn print_json<T: serde::Serialize>(value: &T) -> anyhow::Result<()> {
    println!("{}", serde_json::to_string_pretty(value)?);
    Ok(())
}
