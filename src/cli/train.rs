//! `matmap train`: one training run of a material classifier (logic in `matmap_train::train`)
//! or, for a config with `task = "detection"`, of the YOLO detector (`matmap_train::detector`).

use std::path::PathBuf;

use clap::Args;
use matmap_data::config_file::Overrides;
use matmap_model::BackendKind;
use matmap_train::detector::{DETECTION_TASK, DetectorTrainConfig, DetectorTrainOptions, task_of};
use matmap_train::{TrainConfig, TrainOptions};

use super::progress::Terminal;

#[derive(Args, Debug)]
pub struct TrainArgs {
    /// Training config (TOML, e.g. configs/train/cafn-tiny.toml).
    #[arg(long)]
    pub config: PathBuf,
    /// Dataset folder (default: the config's data.path).
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Run folder (default: runs/<config name>): model/ (checkpoint), tensorboard/, checkpoint/.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Continue from the last complete epoch in --out (optimiser, scheduler and data order too).
    #[arg(long)]
    pub resume: bool,
    /// Data-parallel training on this many devices of --backend (CUDA/wgpu GPUs 0..N; on the
    /// CPU backends N worker threads). Material classifier configs only.
    #[arg(long, default_value_t = 1)]
    pub devices: usize,
    /// Print the run summary as one JSON object.
    /// Override a config value, `section.key=value` (TOML value; repeatable), after the file and
    /// its `extends` chain.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: TrainArgs, backend: BackendKind) -> anyhow::Result<()> {
    if task_of(&a.config)?.as_deref() == Some(DETECTION_TASK) {
        anyhow::ensure!(a.devices == 1, "--devices: the detector trains on one device");
        return run_detector(a, backend);
    }
    anyhow::ensure!(a.devices >= 1, "--devices must be at least 1");
    let config = TrainConfig::load_with(&a.config, &Overrides::parse(&a.set)?)?;
    let out = a.out.unwrap_or_else(|| PathBuf::from("runs").join(&config.file.name));
    let opts = TrainOptions {
        data: a.data,
        out,
        resume: a.resume,
        split: None,
        label: config.file.name.clone(),
        progress: Terminal::shared(),
    };
    let summary = matmap_train::train::train_devices(&config, &opts, &backend.autodiff_devices(a.devices)?)?;
    if a.json {
        return super::print_json(&summary);
    }
    println!(
        "{}: {} epochs{} on {} samples ({} validation): validation accuracy {:.1} %, macro F1 {:.3}; {:.2} images/s",
        summary.name,
        summary.epochs_completed,
        if summary.stopped_early { " (early stop)" } else { "" },
        summary.train_samples,
        summary.valid_samples,
        100.0 * summary.valid_accuracy,
        summary.valid_macro_f1,
        summary.images_per_second
    );
    println!("checkpoint: {}", summary.checkpoint.display());
    Ok(())
}

fn run_detector(a: TrainArgs, backend: BackendKind) -> anyhow::Result<()> {
    let config = DetectorTrainConfig::load_with(&a.config, &Overrides::parse(&a.set)?)?;
    let out = a.out.unwrap_or_else(|| PathBuf::from("runs").join(&config.file.name));
    let opts = DetectorTrainOptions {
        data: a.data,
        out,
        resume: a.resume,
        label: config.file.name.clone(),
        progress: Terminal::shared(),
    };
    let summary = matmap_train::detector::train_detector(&config, &opts, &backend.autodiff_device()?)?;
    if a.json {
        return super::print_json(&summary);
    }
    println!(
        "{}: {} epochs on {} images ({} validation): validation mAP@0.5 {:.4}, mAP@0.5:0.95 {:.4}; {:.2} images/s, {:.1} s",
        summary.name,
        summary.epochs,
        summary.train_images,
        summary.val_images,
        summary.map50,
        summary.map50_95,
        summary.images_per_second,
        summary.wall_seconds
    );
    println!("checkpoint: {}", summary.checkpoint.display());
    Ok(())
}
