//! Subcommands of `matmap`, one file each.

mod cv;
mod data;
mod demo;
mod detect;
mod eval;
mod eval_map;
mod export;
mod map;
mod model;
mod predict;
mod progress;
mod sequence;
mod slam;
mod synth;
mod train;
mod vocab;

use clap::{Parser, Subcommand};
use matmap_model::BackendKind;

#[derive(Parser, Debug)]
#[command(name = "matmap", version, about = "RGB-D material classification and semantic material mapping", long_about = None)]
pub struct Cli {
    /// Tensor backend: flex (CPU, default), wgpu, cuda or ndarray; only those compiled in
    /// (Cargo features of the same names) can be chosen.
    #[arg(long, global = true, default_value = "flex", value_parser = parse_backend)]
    pub backend: BackendKind,
    #[command(subcommand)]
    pub command: Command,
}

fn parse_backend(s: &str) -> Result<BackendKind, String> {
    let kind: BackendKind = s.parse().map_err(|e: matmap_model::ModelError| e.to_string())?;
    // Fail at parse time, before any work, if the backend is not in this build.
    kind.device().map(|_| kind).map_err(|e| e.to_string())
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// The main job end to end on a synthetic world: train the detector and the classifier,
    /// cross-validate, export ONNX, map a held-out sequence, evaluate, write summary.md.
    Demo(demo::DemoArgs),
    /// Inspect datasets (MINC-2500, FMD, Washington RGB-D, TUM RGB-D, ROS1 bags).
    #[command(subcommand)]
    Data(data::DataCommand),
    /// Evaluate results: trajectories against ground truth (ate, rpe).
    #[command(subcommand)]
    Eval(eval::EvalCommand),
    /// Detect objects and classify their materials over a sequence (detector + classifier
    /// checkpoints) and write detections.jsonl.
    Detect(detect::DetectArgs),
    /// Build the semantic material map of a sequence (VOXM + MSCC over the RGB-D point cloud).
    Map(map::MapArgs),
    /// Train a material classifier (CAFN or a Table II baseline) or the YOLO detector
    /// (`task = "detection"`) from a training config.
    Train(train::TrainArgs),
    /// Cross-validate a method (k folds, one checkpoint per fold) and write report.md/csv.
    Cv(cv::CvArgs),
    /// Export a checkpoint's classifier to ONNX, optionally checking it with ONNX Runtime.
    Export(export::ExportArgs),
    /// Classify one crop with a checkpoint: material, probabilities, logits.
    Predict(predict::PredictArgs),
    /// Write the synthetic RGB-D world: a TUM sequence with exact ground truth, Washington-layout
    /// crops, MINC-layout patches and a YOLO detection set.
    Synth(synth::SynthArgs),
    /// Describe material classifier models (layers, shapes, parameter counts).
    #[command(subcommand)]
    Model(model::ModelCommand),
    /// Run RGB-D SLAM over a sequence and write the camera trajectory (TUM format).
    Slam(slam::SlamArgs),
    /// Train the bag-of-words vocabulary for SLAM's relocalisation and loop closing.
    Vocab(vocab::VocabArgs),
}

pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Demo(a) => demo::run(a, cli.backend),
        Command::Data(cmd) => data::run(cmd),
        Command::Eval(cmd) => eval::run(cmd, cli.backend),
        Command::Train(a) => train::run(a, cli.backend),
        Command::Cv(a) => cv::run(a, cli.backend),
        Command::Predict(a) => predict::run(a, cli.backend),
        Command::Export(a) => export::run(a, cli.backend),
        Command::Detect(a) => detect::run(a, cli.backend),
        Command::Map(a) => map::run(a, cli.backend),
        Command::Model(cmd) => model::run(cmd, cli.backend),
        Command::Synth(args) => synth::run(args),
        Command::Slam(args) => slam::run(args),
        Command::Vocab(args) => vocab::run(args),
    }
}

/// Prints one JSON document on stdout and nothing else.
pub fn print_json<T: serde::Serialize>(value: &T) -> anyhow::Result<()> {
    println!("{}", serde_json::to_string_pretty(value)?);
    Ok(())
}
