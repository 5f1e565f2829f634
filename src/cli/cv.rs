//! `matmap cv`: k-fold cross-validation (logic in `matmap_train::cv`).

use std::path::PathBuf;

use clap::Args;
use matmap_data::config_file::Overrides;
use matmap_model::BackendKind;
use matmap_train::TrainConfig;
use matmap_train::cv::{CvRun, cross_validate, merge};
use matmap_train::dry_run::{DRY_RUN_FILE, dry_run};

use super::progress::Terminal;

#[derive(Args, Debug)]
pub struct CvArgs {
    /// Training config of the method (TOML); required unless --merge.
    #[arg(long, required_unless_present = "merge")]
    pub config: Option<PathBuf>,
    /// Dataset folder (default: the config's data.path).
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Number of folds (MINC-2500 uses its own five splits).
    #[arg(long, default_value_t = 5)]
    pub folds: usize,
    /// Output folder: <method>/fold-<k>/ per fold, report.md, report.csv, confusion.png.
    #[arg(long, default_value = "runs/cv")]
    pub out: PathBuf,
    /// Run only fold k (1-based), e.g. one task of a cluster array job.
    #[arg(long)]
    pub fold: Option<usize>,
    /// Build the report from the finished folds under --out (after all folds, or alone).
    #[arg(long)]
    pub merge: bool,
    /// Skip finished folds and resume the others from their last complete epoch (if any).
    #[arg(long)]
    pub resume: bool,
    /// Override a config value, `section.key=value` (TOML value; repeatable), after the file and
    /// its `extends` chain.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Pretrained weights for every fold's backbones (a torchvision ResNet state dict:
    /// .pth/.pt/.safetensors); overrides the config's `init`.
    #[arg(long, value_name = "FILE")]
    pub init: Option<PathBuf>,
    /// Check the protocol in minutes: every fold on a few samples per class for one optimiser
    /// step, the configured model unchanged; writes <out>/<method>/dry-run.json with the full
    /// protocol's estimated time per fold on this machine and backend.
    #[arg(long, conflicts_with_all = ["merge", "resume"])]
    pub dry_run: bool,
}

pub fn run(a: CvArgs, backend: BackendKind) -> anyhow::Result<()> {
    if let Some(path) = &a.config {
        let mut config = TrainConfig::load_with(path, &Overrides::parse(&a.set)?)?;
        if let Some(init) = &a.init {
            config.file.init = Some(init.clone());
        }
        let run = CvRun { out: a.out.clone(), resume: a.resume, progress: Terminal::shared() };
        if a.dry_run {
            let device = backend.autodiff_device()?;
            let report = dry_run(&config, a.data.as_deref(), a.folds, a.fold, &run, &device)?;
            for f in &report.folds {
                println!(
                    "{} {} fold {} ({}): dry run {:.0} s; full fold {} train / {} validation / {} test samples, \
                     {} steps at {:.2} s, {:.3} s per evaluated image: about {}",
                    report.dataset,
                    report.method,
                    f.fold,
                    f.split,
                    f.dry_run_seconds,
                    f.train_samples,
                    f.valid_samples,
                    f.test_samples,
                    f.steps,
                    f.seconds_per_step,
                    f.seconds_per_image,
                    duration(f.estimated_seconds)
                );
            }
            println!(
                "dry run of {} of {} folds passed; the full protocol ({} epochs, batch {}): about {} on this machine ({}) -> {}",
                report.folds.len(),
                report.protocol_folds,
                report.epochs,
                report.batch_size,
                duration(report.estimated_seconds),
                backend.name(),
                a.out.join(report.method.as_str()).join(DRY_RUN_FILE).display()
            );
            return Ok(());
        }
        let results =
            cross_validate(&config, a.data.as_deref(), a.folds, a.fold, &run, &backend.autodiff_device()?)?;
        for r in &results {
            println!(
                "{} {} fold {}: test accuracy {:.1} %, macro F1 {:.3} ({} samples)",
                r.dataset,
                r.method,
                r.fold,
                100.0 * r.confusion.accuracy(),
                r.confusion.macro_f1(),
                r.confusion.total()
            );
        }
        if a.fold.is_some() && !a.merge {
            return Ok(());
        }
    }
    let report = merge(&a.out, "Material classification, cross-validation")?;
    println!("{} fold results merged into {}", report.results.len(), a.out.join("report.md").display());
    Ok(())
}

/// `1 h 05 min`, `12 min`, `40 s`.
fn duration(seconds: f64) -> String {
    let s = seconds.max(0.0).round() as u64;
    match s {
        0..=119 => format!("{s} s"),
        120..=3599 => format!("{} min", s / 60),
        _ if s < 72 * 3600 => format!("{} h {:02} min", s / 3600, s % 3600 / 60),
        _ => format!("{:.1} days", s as f64 / 86400.0),
    }
}
