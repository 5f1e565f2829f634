//! `matmap cv --dry-run`: a cross-validation protocol run end to end on a few samples per class
//! and one optimiser step per fold, with the configured model unchanged (the paper-size one
//! included), so a user checks their data layout and set-up in minutes; and, from what each fold
//! measured, the time the full protocol needs on the same machine and backend.
//!
//! The estimate (docs/reproduce.md): a fold of the full protocol costs
//! `epochs · (⌈train / batch⌉ · t_step + valid · t_image) + test · t_image`, where `t_image` is the
//! dry run's test time per image and `t_step` its training time per step once its validation
//! passes (`valid · t_image` an epoch) are taken out. Data loading is inside both, and so is the
//! first step's warm-up (allocation, first-touch of the weights): an upper bound.

use std::path::{Path, PathBuf};

use burn::tensor::Device;
use serde::{Deserialize, Serialize};

use crate::config::TrainConfig;
use crate::cv::{CvRun, fold_dir, folds, load_data, run_fold_timed, selected};
use crate::data::with_validation;
use crate::error::{Result, TrainError};
use crate::report::tables::FoldResult;
use crate::train::write_json;

/// Samples per material in each part (training, validation, test) of a dry run's folds.
pub const DRY_RUN_PER_CLASS: usize = 2;
/// What a fold's run measured, in its folder.
pub const TIMING_FILE: &str = "timing.json";
/// The dry run's estimate, in `<out>/<method>/`.
pub const DRY_RUN_FILE: &str = "dry-run.json";

/// What one fold's run measured.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FoldTiming {
    /// Wall time of the training loop: its steps and its per-epoch validation passes.
    pub train_seconds: f64,
    pub steps: usize,
    pub batch_size: usize,
    /// Epochs this process trained.
    pub epochs: usize,
    pub valid_samples: usize,
    pub test_samples: usize,
    /// Wall time of the test pass.
    pub test_seconds: f64,
}

impl FoldTiming {
    /// Seconds per image of an evaluation pass.
    pub fn seconds_per_image(&self) -> f64 {
        self.test_seconds / self.test_samples.max(1) as f64
    }

    /// Seconds per optimiser step, the validation passes taken out.
    pub fn seconds_per_step(&self) -> f64 {
        let validation = (self.epochs * self.valid_samples) as f64 * self.seconds_per_image();
        ((self.train_seconds - validation) / self.steps.max(1) as f64).max(0.0)
    }
}

/// One fold: the full protocol's sizes and its estimated time, from the dry run's measurement.
#[derive(Debug, Clone, Serialize)]
pub struct FoldEstimate {
    pub fold: usize,
    pub split: String,
    pub train_samples: usize,
    pub valid_samples: usize,
    pub test_samples: usize,
    /// Optimiser steps of the full fold (all epochs).
    pub steps: usize,
    pub seconds_per_step: f64,
    pub seconds_per_image: f64,
    /// Wall time the dry run's fold took (training and test).
    pub dry_run_seconds: f64,
    pub estimated_seconds: f64,
}

/// `dry-run.json`: the protocol as configured and the estimate of every fold.
#[derive(Debug, Clone, Serialize)]
pub struct DryRunReport {
    pub config: PathBuf,
    pub method: String,
    pub dataset: String,
    pub data: PathBuf,
    pub epochs: usize,
    pub batch_size: usize,
    pub per_class: usize,
    /// Folds of the full protocol (the dry run may have run only some of them).
    pub protocol_folds: usize,
    pub folds: Vec<FoldEstimate>,
    /// The dry run's own test results (meaningless as accuracy: one step of training).
    pub results: Vec<FoldResult>,
    /// The full protocol: the mean estimate of the folds run, times `protocol_folds`.
    pub estimated_seconds: f64,
}

/// The config a dry run trains: one epoch of one step, [`DRY_RUN_PER_CLASS`] samples per class,
/// no early stopping; model, crops, batch size and optimiser as configured.
pub fn dry_run_config(config: &TrainConfig) -> TrainConfig {
    let mut c = config.clone();
    c.file.epochs = 1;
    c.file.max_steps_per_epoch = Some(1);
    c.file.data.max_per_class = Some(DRY_RUN_PER_CLASS);
    c.file.early_stopping = None;
    c
}

/// Runs every fold (or `fold` alone) of `config`'s protocol as a dry run under `run.out` and
/// writes `<out>/<method>/dry-run.json`.
pub fn dry_run(
    config: &TrainConfig,
    data: Option<&Path>,
    k: usize,
    fold: Option<usize>,
    run: &CvRun,
    device: &Device,
) -> Result<DryRunReport> {
    let loaded = load_data(config, data)?;
    let all = folds(config, &loaded, k)?;
    let small = dry_run_config(config);
    let (epochs, batch) = (config.file.epochs, config.file.batch_size);
    let mut estimates = Vec::new();
    let mut results = Vec::new();
    for f in selected(fold, all.len()) {
        let t0 = std::time::Instant::now();
        let (result, timing) = run_fold_timed(&small, &loaded, &all, f, run, device)?;
        let dry_run_seconds = t0.elapsed().as_secs_f64();
        let timing = timing.ok_or_else(|| {
            TrainError::invalid(
                fold_dir(&run.out, &small, f),
                format!("a finished fold without {TIMING_FILE}: remove the folder and run the dry run again"),
            )
        })?;
        let split = &all[f - 1];
        let mut train_part = split.clone();
        train_part.test.clear();
        let full = with_validation(&loaded.dataset, train_part, &config.file.data, config.file.seed)?;
        let steps = epochs * full.train.len().div_ceil(batch);
        let (t_step, t_image) = (timing.seconds_per_step(), timing.seconds_per_image());
        let estimated_seconds =
            steps as f64 * t_step + (epochs * full.validate.len() + split.test.len()) as f64 * t_image;
        estimates.push(FoldEstimate {
            fold: f,
            split: split.name.clone(),
            train_samples: full.train.len(),
            valid_samples: full.validate.len(),
            test_samples: split.test.len(),
            steps,
            seconds_per_step: t_step,
            seconds_per_image: t_image,
            dry_run_seconds,
            estimated_seconds,
        });
        results.push(result);
    }
    let report = DryRunReport {
        config: config.path.clone(),
        method: config.model.arch.name().to_string(),
        dataset: config.file.data.format.clone(),
        data: loaded.dataset.root.clone(),
        epochs,
        batch_size: batch,
        per_class: DRY_RUN_PER_CLASS,
        protocol_folds: all.len(),
        estimated_seconds: estimates.iter().map(|e| e.estimated_seconds).sum::<f64>() * all.len() as f64
            / estimates.len().max(1) as f64,
        folds: estimates,
        results,
    };
    let path = run.out.join(config.model.arch.name()).join(DRY_RUN_FILE);
    write_json(&path, &report)?;
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_time_excludes_the_validation_passes() {
        let t = FoldTiming {
            train_seconds: 10.0,
            steps: 2,
            batch_size: 4,
            epochs: 1,
            valid_samples: 8,
            test_samples: 4,
            test_seconds: 2.0,
        };
        assert!((t.seconds_per_image() - 0.5).abs() < 1e-12);
        // 10 s less 8 validation images at 0.5 s, over 2 steps.
        assert!((t.seconds_per_step() - 3.0).abs() < 1e-12);
        let slow_eval = FoldTiming { test_seconds: 40.0, ..t };
        assert_eq!(slow_eval.seconds_per_step(), 0.0, "never negative");
    }
}
