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
    /// Run folder (default: runs/<config name>): best/ (the kept model), last/, metrics.csv,
    /// tensorboard/, checkpoint/ (epoch records for --resume).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Pretrained weights to start from (overrides the config's `init`): a torchvision ResNet
    /// state dict for a material config, a YOLOv5 state dict for a detector config (.pth, .pt or
    /// .safetensors). What was loaded, kept fresh and ignored is printed and written to
    /// <out>/init.json.
    #[arg(long, value_name = "FILE")]
    pub init: Option<PathBuf>,
    /// Continue from the last complete epoch in --out (optimiser, scheduler and data order too).
    #[arg(long)]
    pub resume: bool,
    /// Data-parallel training on this many devices of --backend (CUDA/wgpu GPUs 0..N; on the
    /// CPU backends N worker threads). Material classifier configs only.
    #[arg(long, default_value_t = 1)]
    pub devices: usize,
    /// Override a config value, `section.key=value` (TOML value; repeatable), after the file and
    /// its `extends` chain.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Print the run summary as one JSON object.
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
        init: a.init,
    };
    let summary = matmap_train::train::train_devices(&config, &opts, &backend.autodiff_devices(a.devices)?)?;
    if a.json {
        return super::print_json(&summary);
    }
    if let Some(init) = &summary.init {
        print_init(init);
    }
    println!(
        "{}: {} epochs{} on {} samples ({} validation), {:.2} images/s; kept epoch {} (best {} {:.4}): validation accuracy {:.1} %, macro F1 {:.3}",
        summary.name,
        summary.epochs_completed,
        if summary.stopped_early { " (early stop)" } else { "" },
        summary.train_samples,
        summary.valid_samples,
        summary.images_per_second,
        summary.best_epoch,
        summary.best_metric,
        summary.best_value,
        100.0 * summary.valid_accuracy,
        summary.valid_macro_f1,
    );
    println!(
        "checkpoint: {} (last epoch: {})",
        summary.checkpoint.display(),
        summary.last_checkpoint.display()
    );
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
        init: a.init,
    };
    let summary = matmap_train::detector::train_detector(&config, &opts, &backend.autodiff_device()?)?;
    if a.json {
        return super::print_json(&summary);
    }
    if let Some(init) = &summary.init {
        print_init(init);
    }
    println!(
        "{}: {} epochs{} on {} images ({} validation), {:.2} images/s, {:.1} s; kept epoch {}: validation mAP@0.5 {:.4}, mAP@0.5:0.95 {:.4}",
        summary.name,
        summary.epochs_completed,
        if summary.stopped_early { " (early stop)" } else { "" },
        summary.train_images,
        summary.val_images,
        summary.images_per_second,
        summary.wall_seconds,
        summary.best_epoch,
        summary.map50,
        summary.map50_95,
    );
    println!(
        "checkpoint: {} (last epoch: {})",
        summary.checkpoint.display(),
        summary.last_checkpoint.display()
    );
    Ok(())
}

/// The pretrained initialisation's report, one line per kind of entry.
fn print_init(r: &matmap_model::InitReport) {
    let loaded: Vec<String> =
        r.loaded.iter().map(|p| format!("{} ({} tensors)", p.module, p.tensors)).collect();
    println!("init {} ({}): loaded {}", r.file.display(), r.layout, loaded.join(", "));
    if !r.reinitialised.is_empty() {
        println!("init: freshly initialised {}", r.reinitialised.join(", "));
    }
    if !r.ignored.is_empty() {
        println!("init: ignored from the file {}", r.ignored.join(", "));
    }
    for note in &r.notes {
        println!("init: {note}");
    }
}
