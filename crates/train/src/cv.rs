//! `matmap cv`: k-fold cross-validation of one method (paper §IV-A, Tables I–II).
//!
//! Folds: instance-disjoint and material-stratified for Washington-layout data (no object is in
//! both train and test), MINC-2500's own five splits, stratified k-fold for FMD. Each fold is an
//! independent run folder `<out>/<method>/fold-<k>/` with its checkpoint and `result.json` (the
//! test confusion), so a cluster scheduler can run folds as separate processes (`--fold k`) and
//! `--merge` builds `report.md`, `report.csv` and `confusion.png` from whatever folds finished.
//! Several methods cross-validated into the same `--out` give the columns of Table II.

use matmap_data::progress::Progress;
use std::path::{Path, PathBuf};
use std::time::Instant;

use burn::tensor::Device;
use matmap_data::sample::Split;
use matmap_data::splits;

use crate::checkpointer::last_complete_epoch;
use crate::config::TrainConfig;
use crate::data::{LoadedData, eval_loader, load_dataset};
use crate::dry_run::{FoldTiming, TIMING_FILE};
use crate::error::{Result, TrainError};
use crate::evaluate::evaluate_loader;
use crate::metrics::Confusion;
use crate::report::confusion::write_confusion_png;
use crate::report::tables::{FoldResult, Report};
use crate::train::{EPOCH_CHECKPOINTS, TrainOptions, train_on, write_json};

pub const RESULT_FILE: &str = "result.json";

/// The folds of a dataset for `k` folds (MINC: its own splits, whatever `k`).
pub fn folds(config: &TrainConfig, loaded: &LoadedData, k: usize) -> Result<Vec<Split>> {
    let ds = &loaded.dataset;
    let seed = config.file.seed;
    Ok(match config.file.data.format.as_str() {
        "washington" => splits::instance_disjoint_kfold(ds, k, seed)?,
        "minc" if !loaded.predefined.is_empty() => loaded.predefined.clone(),
        _ => splits::stratified_kfold(&splits::material_labels(ds), k, seed)?,
    })
}

/// The run folder of fold `fold` (1-based) of the config's method.
pub fn fold_dir(out: &Path, config: &TrainConfig, fold: usize) -> PathBuf {
    out.join(config.model.arch.name()).join(format!("fold-{fold}"))
}

/// Trains fold `fold` (1-based) on its training part (validation carved out of it when the
/// split has none), tests on its test part and writes `result.json`.
pub fn run_fold(
    config: &TrainConfig,
    loaded: &LoadedData,
    folds: &[Split],
    fold: usize,
    run: &CvRun,
    device: &Device,
) -> Result<FoldResult> {
    Ok(run_fold_timed(config, loaded, folds, fold, run, device)?.0)
}

/// [`run_fold`] and what the fold's run measured (`timing.json` in its folder; `None` for a fold
/// finished by an earlier run that left none).
pub fn run_fold_timed(
    config: &TrainConfig,
    loaded: &LoadedData,
    folds: &[Split],
    fold: usize,
    run: &CvRun,
    device: &Device,
) -> Result<(FoldResult, Option<FoldTiming>)> {
    let (out, resume) = (run.out.as_path(), run.resume);
    let split = folds.get(fold.wrapping_sub(1)).ok_or_else(|| {
        TrainError::Config(format!(
            "--fold {fold} is out of range: there are {} folds (1..={})",
            folds.len(),
            folds.len()
        ))
    })?;
    if split.test.is_empty() {
        return Err(TrainError::Config(format!("fold {fold} ({}) has no test samples", split.name)));
    }
    let dir = fold_dir(out, config, fold);
    let result_path = dir.join(RESULT_FILE);
    if resume && result_path.is_file() {
        // A finished fold: a re-submitted array task has nothing left to do.
        let text = std::fs::read_to_string(&result_path).map_err(|e| TrainError::io(&result_path, e))?;
        let result =
            serde_json::from_str(&text).map_err(|e| TrainError::invalid(&result_path, e.to_string()))?;
        let timing_path = dir.join(TIMING_FILE);
        let timing = std::fs::read_to_string(&timing_path).ok().and_then(|t| serde_json::from_str(&t).ok());
        return Ok((result, timing));
    }
    // Resume where a fold has epoch checkpoints; start it fresh where it has none.
    let resume = resume && last_complete_epoch(&dir.join(EPOCH_CHECKPOINTS)).is_some();
    let mut train_split = split.clone();
    train_split.test.clear();
    let opts = TrainOptions {
        init: None,
        data: None,
        out: dir.clone(),
        resume,
        split: Some(train_split),
        label: format!("{} fold {fold}/{}", config.model.arch.name(), folds.len()),
        progress: run.progress.clone(),
    };
    let summary = train_on(config, &loaded.dataset, &opts, device)?;
    let (model, _) = matmap_model::checkpoint::load(&summary.checkpoint, &device.clone().without_autodiff())
        .map_err(|e| TrainError::invalid(&summary.checkpoint, e.to_string()))?;
    let test = match config.file.data.max_per_class {
        Some(n) => splits::limit_per_class(&loaded.dataset, &split.test, n),
        None => split.test.clone(),
    };
    let t0 = Instant::now();
    let loader = eval_loader(&loaded.dataset, &test, &config.crops, &device.clone().without_autodiff())?;
    let confusion: Confusion = evaluate_loader(&model, &loader, &config.model.classes)?;
    let timing = FoldTiming {
        train_seconds: summary.train_seconds,
        steps: summary.steps,
        batch_size: config.file.batch_size,
        epochs: summary.epochs_completed - summary.resumed_from,
        valid_samples: summary.valid_samples,
        test_samples: test.len(),
        test_seconds: t0.elapsed().as_secs_f64(),
    };
    write_json(&dir.join(TIMING_FILE), &timing)?;
    let result = FoldResult {
        dataset: dataset_label(config, loaded),
        method: config.model.arch.name().to_string(),
        fold,
        confusion,
    };
    write_json(&result_path, &result)?;
    Ok((result, Some(timing)))
}

fn dataset_label(config: &TrainConfig, loaded: &LoadedData) -> String {
    let root = loaded.dataset.root.to_string_lossy();
    if root.contains("synth") {
        format!("{} (synthetic)", config.file.data.format)
    } else {
        config.file.data.format.clone()
    }
}

/// Reads every `<out>/<method>/fold-*/result.json` and writes the report files into `out`.
pub fn merge(out: &Path, title: &str) -> Result<Report> {
    let mut results = Vec::new();
    let methods = std::fs::read_dir(out).map_err(|e| TrainError::io(out, e))?;
    let mut paths: Vec<PathBuf> = Vec::new();
    for method in methods.flatten().filter(|e| e.path().is_dir()) {
        for fold in std::fs::read_dir(method.path()).map_err(|e| TrainError::io(method.path(), e))?.flatten()
        {
            let p = fold.path().join(RESULT_FILE);
            if p.is_file() {
                paths.push(p);
            }
        }
    }
    paths.sort();
    for p in paths {
        let text = std::fs::read_to_string(&p).map_err(|e| TrainError::io(&p, e))?;
        let r: FoldResult =
            serde_json::from_str(&text).map_err(|e| TrainError::invalid(&p, e.to_string()))?;
        results.push(r);
    }
    if results.is_empty() {
        return Err(TrainError::invalid(out, "no finished folds (no <method>/fold-*/result.json)"));
    }
    results.sort_by_key(|r| (order(&r.method), r.fold));
    let report = Report { title: title.to_string(), results };
    matmap_data::fsutil::write_atomic(&out.join("report.md"), report.markdown().as_bytes())?;
    matmap_data::fsutil::write_atomic(&out.join("report.csv"), report.csv().as_bytes())?;
    // The confusion figure sums the folds of the best-placed method of Table II (CA fusion if
    // present), so it shows the method the report is about.
    let method = report.results.iter().map(|r| r.method.clone()).max_by_key(|m| order(m)).unwrap_or_default();
    let mut total: Option<Confusion> = None;
    for r in report.results.iter().filter(|r| r.method == method) {
        match &mut total {
            Some(t) => t.merge(&r.confusion),
            None => total = Some(r.confusion.clone()),
        }
    }
    if let Some(c) = total {
        write_confusion_png(&out.join("confusion.png"), &c, &format!("{method}, all folds"))?;
    }
    Ok(report)
}

/// Table II's column order.
fn order(method: &str) -> usize {
    let all = matmap_model::Architecture::ALL;
    all.iter().position(|a| a.name() == method).unwrap_or(all.len())
}

/// Where a cross-validation writes and how it goes on.
#[derive(Debug, Clone)]
pub struct CvRun {
    /// Output folder: `<method>/fold-<k>/` per fold.
    pub out: PathBuf,
    /// Keep finished folds and resume the others from their last complete epoch.
    pub resume: bool,
    pub progress: Progress,
}

/// The dataset at `data`, else at the config's `data.path`.
pub fn load_data(config: &TrainConfig, data: Option<&Path>) -> Result<LoadedData> {
    let root = data
        .map(Path::to_path_buf)
        .or_else(|| config.file.data.path.clone())
        .ok_or_else(|| TrainError::invalid(&config.path, "no data: pass --data or set data.path"))?;
    load_dataset(&root, &config.file.data)
}

/// The fold numbers (1-based) to run: `fold` alone, else all `n`.
pub fn selected(fold: Option<usize>, n: usize) -> Vec<usize> {
    fold.map_or_else(|| (1..=n).collect(), |f| vec![f])
}

/// Loads the data once and runs the requested folds (all when `fold` is `None`).
pub fn cross_validate(
    config: &TrainConfig,
    data: Option<&Path>,
    k: usize,
    fold: Option<usize>,
    run: &CvRun,
    device: &Device,
) -> Result<Vec<FoldResult>> {
    let loaded = load_data(config, data)?;
    let folds = folds(config, &loaded, k)?;
    selected(fold, folds.len())
        .into_iter()
        .map(|f| run_fold(config, &loaded, &folds, f, run, device))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn result(method: &str, fold: usize, right: u64) -> FoldResult {
        let mut c = Confusion::new(vec!["glass".into(), "wood".into()]);
        for i in 0..10 {
            c.add(i % 2, if (i as u64) < right { i % 2 } else { 1 - i % 2 });
        }
        FoldResult { dataset: "washington (synthetic)".into(), method: method.into(), fold, confusion: c }
    }

    #[test]
    fn merge_collects_finished_folds_in_table_ii_order() {
        let tmp = tempfile::tempdir().unwrap();
        for (m, f, r) in [("cafn", 1, 9), ("cafn", 2, 7), ("rgb_only", 1, 5)] {
            let dir = tmp.path().join(m).join(format!("fold-{f}"));
            std::fs::create_dir_all(&dir).unwrap();
            write_json(&dir.join(RESULT_FILE), &result(m, f, r)).unwrap();
        }
        // An unfinished fold (no result.json) is left out.
        std::fs::create_dir_all(tmp.path().join("late_fusion/fold-1")).unwrap();
        let report = merge(tmp.path(), "test").unwrap();
        assert_eq!(report.results.len(), 3);
        assert_eq!(report.results[0].method, "rgb_only");
        let md = std::fs::read_to_string(tmp.path().join("report.md")).unwrap();
        let header = md.lines().find(|l| l.starts_with("| Material")).unwrap();
        assert!(header.find("rgb_only").unwrap() < header.find("cafn").unwrap(), "{header}");
        assert!(md.contains("| Folds | 1 | 2 |"), "{md}");
        assert!(tmp.path().join("report.csv").is_file());
        let png = image::open(tmp.path().join("confusion.png")).unwrap();
        assert!(png.width() > 50 && png.height() > 50);
    }

    #[test]
    fn merge_without_results_is_an_error_naming_the_folder() {
        let tmp = tempfile::tempdir().unwrap();
        let err = merge(tmp.path(), "t").unwrap_err().to_string();
        assert!(
            err.contains("no finished folds") && err.contains(&tmp.path().display().to_string()),
            "{err}"
        );
    }
}
