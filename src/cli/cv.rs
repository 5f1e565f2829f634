//! `matmap cv`: k-fold cross-validation (logic in `matmap_train::cv`).

use std::path::PathBuf;

use clap::Args;
use matmap_data::config_file::Overrides;
use matmap_model::BackendKind;
use matmap_train::TrainConfig;
use matmap_train::cv::{CvRun, cross_validate, merge};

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
}

pub fn run(a: CvArgs, backend: BackendKind) -> anyhow::Result<()> {
    if let Some(path) = &a.config {
        let config = TrainConfig::load_with(path, &Overrides::parse(&a.set)?)?;
        let run = CvRun { out: a.out.clone(), resume: a.resume, progress: Terminal::shared() };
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
