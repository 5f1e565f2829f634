//! `matmap train`: one supervised run on burn-train 0.22's `SupervisedTraining` + `Learner`
//! (paper §IV-A protocol), with TensorBoard logging, atomic epoch checkpoints for `--resume`,
//! and a final checkpoint folder (Burnpack + `model.json`) that is enough for inference.

use std::path::{Path, PathBuf};
use std::time::Instant;

use burn::optim::AdamConfig;
use burn::optim::decay::WeightDecayConfig;
use burn::tensor::Device;
use burn::train::checkpoint::KeepLastNCheckpoints;
use burn::train::metric::{AccuracyMetric, LearningRateMetric, LossMetric};
use burn::train::{ExecutionStrategy, Learner, MultiDeviceOptim, SupervisedTraining};
use matmap_data::sample::{MaterialDataset, Split};
use serde::Serialize;

use crate::checkpointer::{AtomicFileCheckpointer, last_complete_epoch};
use crate::config::TrainConfig;
use crate::data::{data_hash, hold_out_validation, load_dataset, loaders};
use crate::error::{Result, TrainError};
use crate::evaluate::evaluate_loader;
use crate::learner::MaterialLearner;
use crate::metrics::Confusion;
use crate::progress::ProgressRenderer;
use crate::tensorboard::TensorBoardLogger;

/// Sub-folders of a run folder.
pub const EPOCH_CHECKPOINTS: &str = "checkpoint";
pub const MODEL_DIR: &str = "model";
pub const TENSORBOARD_DIR: &str = "tensorboard";

/// What one run is asked to do beyond its config.
#[derive(Debug, Clone)]
pub struct TrainOptions {
    /// Dataset folder; the config's `data.path` when `None`.
    pub data: Option<PathBuf>,
    /// Run folder.
    pub out: PathBuf,
    /// Continue from the last complete epoch checkpoint in `out`.
    pub resume: bool,
    /// Train on this split's `train` (and validate on its `validate`, or a hold-out of `train`
    /// when empty) instead of the whole dataset; cross-validation passes its folds here.
    pub split: Option<Split>,
    /// Prefix of progress lines.
    pub label: String,
    /// Where progress is reported.
    pub progress: matmap_data::progress::Progress,
}

/// The outcome of a run, also written as `summary.json` in the run folder.
#[derive(Debug, Clone, Serialize)]
pub struct TrainSummary {
    pub name: String,
    pub architecture: String,
    pub data: PathBuf,
    pub data_hash: String,
    pub train_samples: usize,
    pub valid_samples: usize,
    /// Configured epochs.
    pub epochs: usize,
    /// Epochs trained in total (fewer than `epochs` when early stopping ended the run).
    pub epochs_completed: usize,
    /// Whether `[early_stopping]` ended the run before `epochs`.
    pub stopped_early: bool,
    /// The epoch this process started after (0 unless resumed).
    pub resumed_from: usize,
    pub train_seconds: f64,
    /// Training images per second over the epochs this process ran (train split only,
    /// including validation passes in the wall time).
    pub images_per_second: f64,
    pub valid_accuracy: f64,
    pub valid_macro_f1: f64,
    pub valid_confusion: Confusion,
    pub checkpoint: PathBuf,
}

/// Runs (or resumes) one training and writes `out/model` (the checkpoint folder),
/// `out/tensorboard`, `out/checkpoint` (epoch records) and `out/summary.json`.
pub fn train(config: &TrainConfig, opts: &TrainOptions, device: &Device) -> Result<TrainSummary> {
    train_devices(config, opts, std::slice::from_ref(device))
}

/// [`train`] data-parallel over `devices` ([`train_on_devices`]).
pub fn train_devices(config: &TrainConfig, opts: &TrainOptions, devices: &[Device]) -> Result<TrainSummary> {
    let data_root = opts
        .data
        .clone()
        .or_else(|| config.file.data.path.clone())
        .ok_or_else(|| TrainError::invalid(&config.path, "no data: pass --data or set data.path"))?;
    let loaded = load_dataset(&data_root, &config.file.data)?;
    train_on_devices(config, &loaded.dataset, opts, devices)
}

/// [`train`] on an already loaded dataset (`ds.root` is recorded as the data folder).
pub fn train_on(
    config: &TrainConfig,
    ds: &MaterialDataset,
    opts: &TrainOptions,
    device: &Device,
) -> Result<TrainSummary> {
    train_on_devices(config, ds, opts, std::slice::from_ref(device))
}

/// [`train_on`] data-parallel over `devices` (autodiff devices, the first one holding the model
/// and the optimiser): burn-train's `ExecutionStrategy::MultiDevice` with
/// `MultiDeviceOptim::OptimMainDevice`, which splits every batch across the devices and sums
/// their gradients on the first. One device is the ordinary single-device loop.
pub fn train_on_devices(
    config: &TrainConfig,
    ds: &MaterialDataset,
    opts: &TrainOptions,
    devices: &[Device],
) -> Result<TrainSummary> {
    let device = devices.first().ok_or_else(|| TrainError::Config("--devices must be at least 1".into()))?;
    let data_root = ds.root.clone();
    let ckpt_dir = opts.out.join(EPOCH_CHECKPOINTS);
    let resume_epoch = if opts.resume {
        Some(last_complete_epoch(&ckpt_dir).ok_or_else(|| {
            TrainError::invalid(&ckpt_dir, "--resume: no complete epoch checkpoint (model, optim, scheduler)")
        })?)
    } else {
        if last_complete_epoch(&ckpt_dir).is_some() {
            return Err(TrainError::invalid(
                &ckpt_dir,
                "holds checkpoints of an earlier run: pass --resume to continue it, or choose another --out",
            ));
        }
        None
    };
    let base = opts.split.clone().unwrap_or_else(|| Split {
        name: "all".into(),
        train: (0..ds.samples.len()).collect(),
        ..Default::default()
    });
    let split = if base.validate.is_empty() {
        hold_out_validation(ds, &base, config.file.data.validation_fraction, config.file.seed)?
    } else {
        base
    };

    std::fs::create_dir_all(&opts.out).map_err(|e| TrainError::io(&opts.out, e))?;

    device.seed(config.file.seed);
    let model = config.model.init(device).map_err(|e| TrainError::invalid(&config.path, e.to_string()))?;
    let learner_model = MaterialLearner::new(model, config.file.aux_weight);
    let o = &config.file.optimizer;
    let optim = AdamConfig::new()
        .with_beta_1(o.beta_1)
        .with_beta_2(o.beta_2)
        .with_epsilon(o.epsilon)
        .with_weight_decay(Some(WeightDecayConfig::new(o.weight_decay as f32)))
        .init();

    let loaders = loaders(ds, &split, &config.crops, config.file.seed, device)?;
    let batch = config.crops.loader.batch_size;
    let mut tb = TensorBoardLogger::new(opts.out.join(TENSORBOARD_DIR))?;
    let start_epoch = resume_epoch.unwrap_or(0);
    if start_epoch > 0 {
        loaders.set_epoch(start_epoch as u64);
        let per_epoch = |n: usize| n.div_ceil(batch);
        tb = tb.resume_at(
            start_epoch * per_epoch(loaders.train_items),
            start_epoch * per_epoch(loaders.valid_items),
        );
    }
    let mut training = SupervisedTraining::new(&opts.out, loaders.train.clone(), loaders.valid.clone())
        .metrics((AccuracyMetric::new(), LossMetric::new()))
        .metric_train_numeric(LearningRateMetric::new())
        .with_metric_logger(tb)
        .with_custom_checkpointers(
            AtomicFileCheckpointer::new(&ckpt_dir, "model"),
            AtomicFileCheckpointer::new(&ckpt_dir, "optim"),
            AtomicFileCheckpointer::new(&ckpt_dir, "scheduler"),
        )
        .with_checkpointing_strategy(KeepLastNCheckpoints::new(config.file.checkpoints_kept))
        .with_application_logger(None)
        .renderer(Box::new(ProgressRenderer::new(opts.label.clone(), opts.progress.clone())))
        .num_epochs(config.file.epochs);
    if let Some(k) = resume_epoch {
        training = training.checkpoint(k);
    }
    if devices.len() > 1 {
        training = training.with_training_strategy(
            ExecutionStrategy::MultiDevice(devices.to_vec(), MultiDeviceOptim::OptimMainDevice).into(),
        );
    }
    if let Some(e) = &config.file.early_stopping {
        training = training.early_stopping(e.init());
    }
    let t0 = Instant::now();
    let iterations = config.file.epochs * loaders.train_items.div_ceil(batch);
    let scheduler = crate::config::lr_scheduler(&config.file, iterations)
        .map_err(|e| TrainError::invalid(&config.path, format!("lr_schedule: {e}")))?;
    let result = training.launch(Learner::new(learner_model, optim, scheduler));
    let train_seconds = t0.elapsed().as_secs_f64();
    let model = result.model.model;
    // Every finished epoch is checkpointed before the early-stopping check, so the last
    // checkpoint is the last epoch trained (all `epochs` without early stopping).
    let epochs_completed = last_complete_epoch(&ckpt_dir).unwrap_or(config.file.epochs);
    let epochs_run = epochs_completed.saturating_sub(start_epoch);

    // Per-class accuracy on the validation split: burn-train's metrics are overall only.
    let valid_loader = crate::data::eval_loader(ds, &split.validate, &config.crops, &device.clone())?;
    let confusion = evaluate_loader(&model, &valid_loader, &config.model.classes)?;
    let mut tb = TensorBoardLogger::new(opts.out.join(TENSORBOARD_DIR))?;
    for (i, class) in config.model.classes.iter().enumerate() {
        if let Some(acc) = confusion.class_accuracy(i) {
            tb.scalar(&format!("valid/final/accuracy/{class}"), acc, epochs_completed);
        }
    }
    tb.scalar("valid/final/accuracy", confusion.accuracy(), epochs_completed);
    tb.scalar("valid/final/macro_f1", confusion.macro_f1(), epochs_completed);
    drop(tb);

    let hash = data_hash(ds, &split.train);
    let checkpoint = opts.out.join(MODEL_DIR);
    let training_meta = serde_json::json!({
        "config": config.file,
        "crops": config.crops,
        "data": data_root,
        "data_format": config.file.data.format,
        "data_hash": hash,
        "split": split.name,
        "train_samples": split.train.len(),
        "valid_samples": split.validate.len(),
        "epochs": config.file.epochs,
        "epochs_completed": epochs_completed,
        "seed": config.file.seed,
        "valid_accuracy": confusion.accuracy(),
        "valid_macro_f1": confusion.macro_f1(),
    });
    matmap_model::checkpoint::save(&checkpoint, &model, &config.model, training_meta)
        .map_err(|e| TrainError::invalid(&checkpoint, e.to_string()))?;
    let summary = TrainSummary {
        name: config.file.name.clone(),
        architecture: config.model.arch.name().to_string(),
        data: data_root,
        data_hash: hash,
        train_samples: split.train.len(),
        valid_samples: split.validate.len(),
        epochs: config.file.epochs,
        epochs_completed,
        stopped_early: epochs_completed < config.file.epochs,
        resumed_from: start_epoch,
        train_seconds,
        images_per_second: (epochs_run * split.train.len()) as f64 / train_seconds.max(1e-9),
        valid_accuracy: confusion.accuracy(),
        valid_macro_f1: confusion.macro_f1(),
        valid_confusion: confusion,
        checkpoint,
    };
    write_json(&opts.out.join("summary.json"), &summary)?;
    Ok(summary)
}

/// Writes pretty JSON atomically.
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    let bytes = serde_json::to_vec_pretty(value).map_err(|e| TrainError::invalid(path, e.to_string()))?;
    matmap_data::fsutil::write_atomic(path, &bytes)?;
    Ok(())
}
