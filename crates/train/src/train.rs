//! `matmap train`: one supervised run on burn-train 0.22's `SupervisedTraining` + `Learner`
//! (paper §IV-A protocol), with TensorBoard logging, atomic epoch checkpoints for `--resume`,
//! and a final checkpoint folder (Burnpack + `model.json`) that is enough for inference.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use burn::module::Module;
use burn::optim::AdamConfig;
use burn::optim::decay::WeightDecayConfig;
use burn::store::ModuleRecord;
use burn::tensor::Device;
use burn::train::checkpoint::{
    ComposedCheckpointingStrategy, KeepLastNCheckpoints, MetricCheckpointingStrategy,
};
use burn::train::metric::store::{Aggregate, Direction};
use burn::train::metric::{AccuracyMetric, LearningRateMetric, LossMetric};
use burn::train::{ExecutionStrategy, Learner, MultiDeviceOptim, SupervisedTraining};
use matmap_data::manifest;
use matmap_data::sample::{MaterialDataset, Split};
use matmap_data::splits::limit_per_class;
use serde::Serialize;

use crate::checkpointer::{
    AtomicFileCheckpointer, RECORDS, last_complete_epoch, read_checked, record_path, verify_records,
};
use crate::config::TrainConfig;
use crate::data::{data_hash, inverse_frequency_weights, load_dataset, loaders, with_validation};
use crate::early_stopping::{DivergenceGuard, ValidMetric};
use crate::epoch_table::{EpochTable, METRICS_CSV};
use crate::error::{Result, TrainError};
use crate::evaluate::evaluate_loader;
use crate::learner::MaterialLearner;
use crate::metrics::Confusion;
use crate::progress::ProgressRenderer;
use crate::run_identity::RunIdentity;
use crate::tensorboard::TensorBoardLogger;

/// Sub-folders of a run folder: the kept model (the best epoch by the config's validation
/// metric), the last epoch's model, burn-train's epoch records and the TensorBoard files.
pub const EPOCH_CHECKPOINTS: &str = "checkpoint";
pub const BEST_DIR: &str = "best";
pub const LAST_DIR: &str = "last";
pub const TENSORBOARD_DIR: &str = "tensorboard";
/// The pretrained initialisation's report in a run folder.
pub const INIT_REPORT: &str = "init.json";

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
    /// Pretrained weights for the backbones; the config's `init` when `None`. Ignored on
    /// `--resume`, where the weights come from the epoch checkpoint.
    pub init: Option<PathBuf>,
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
    /// Optimiser steps this process ran (batches over the epochs it trained).
    pub steps: usize,
    /// Training images per second over the epochs this process ran (train split only,
    /// including validation passes in the wall time).
    pub images_per_second: f64,
    /// The epoch kept as `best/`, by `best_metric`.
    pub best_epoch: usize,
    /// `valid_accuracy` or `valid_loss`.
    pub best_metric: String,
    /// Its value at `best_epoch` (burn-train's accuracy is in percent).
    pub best_value: f64,
    /// The kept model's figures on the validation split.
    pub valid_accuracy: f64,
    pub valid_macro_f1: f64,
    pub valid_confusion: Confusion,
    /// The kept model (`best/`).
    pub checkpoint: PathBuf,
    /// The last epoch's model (`last/`).
    pub last_checkpoint: PathBuf,
    /// What the pretrained initialisation loaded, when there was one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub init: Option<matmap_model::InitReport>,
    /// The loss's class weights over the taxonomy (`class_balance`), when weighted.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub class_weights: Option<Vec<f32>>,
}

/// Runs (or resumes) one training and writes `out/best` (the kept model's checkpoint folder),
/// `out/last`, `out/metrics.csv`, `out/tensorboard`, `out/checkpoint` (epoch records),
/// `out/init.json` (with pretrained initialisation) and `out/summary.json`.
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
            TrainError::invalid(
                &ckpt_dir,
                "--resume: no complete epoch checkpoint (model, optim, scheduler, each with its check file)",
            )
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
    let split = with_validation(ds, base, &config.file.data, config.file.seed)?;
    let split = match config.file.data.max_per_class {
        Some(n) => Split {
            train: limit_per_class(ds, &split.train, n),
            validate: limit_per_class(ds, &split.validate, n),
            ..split
        },
        None => split,
    };

    let identity = Arc::new(RunIdentity::new(
        &serde_json::json!({"train": config.file, "model": config.model, "crops": config.crops}),
        format!("{}:{}", data_hash(ds, &split.train), data_hash(ds, &split.validate)),
    ));

    std::fs::create_dir_all(&opts.out).map_err(|e| TrainError::io(&opts.out, e))?;
    // From here until the end the run folder is not one complete set.
    manifest::retract(&opts.out)?;

    device.seed(config.file.seed);
    let mut model =
        config.model.init(device).map_err(|e| TrainError::invalid(&config.path, e.to_string()))?;
    let init_path = opts.init.clone().or_else(|| config.file.init.clone());
    let init = match (&init_path, resume_epoch) {
        (Some(path), None) => {
            let report = model.init_from_torchvision(path).map_err(|e| TrainError::Config(e.to_string()))?;
            write_json(&opts.out.join(INIT_REPORT), &report)?;
            Some(report)
        }
        _ => None,
    };
    let class_weights =
        config.file.class_balance.power().map(|power| inverse_frequency_weights(ds, &split.train, power));
    let learner_model =
        MaterialLearner::new(model, config.file.aux_weight).with_class_weights(class_weights.clone());
    if let Some(k) = resume_epoch {
        // burn-train panics on a record it cannot read or apply: check them here, by name (the
        // model record by applying it to this config's model).
        verify_records(&ckpt_dir, k, &["optim", "scheduler"], &identity)?;
        let path = record_path(&ckpt_dir, "model", k);
        read_checked(&path, &identity)?;
        let record = ModuleRecord::load(&path)
            .map_err(|e| TrainError::invalid(&path, format!("cannot resume from this epoch record: {e}")))?;
        learner_model.clone().try_load_record(record).map_err(|e| {
            TrainError::invalid(&path, format!("does not fit the model of {}: {e}", config.path.display()))
        })?;
    }
    let o = &config.file.optimizer;
    let optim = AdamConfig::new()
        .with_beta_1(o.beta_1)
        .with_beta_2(o.beta_2)
        .with_epsilon(o.epsilon)
        .with_weight_decay(Some(WeightDecayConfig::new(o.weight_decay as f32)))
        .init();

    let loaders =
        loaders(ds, &split, &config.crops, config.file.seed, config.file.max_steps_per_epoch, device)?;
    let batch = config.crops.loader.batch_size;
    let metrics_csv = opts.out.join(METRICS_CSV);
    let mut tb = TensorBoardLogger::new(opts.out.join(TENSORBOARD_DIR))?
        .with_table(EpochTable::open(&metrics_csv, resume_epoch)?);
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
            AtomicFileCheckpointer::new(&ckpt_dir, "model", identity.clone()),
            AtomicFileCheckpointer::new(&ckpt_dir, "optim", identity.clone()),
            AtomicFileCheckpointer::new(&ckpt_dir, "scheduler", identity.clone()),
        )
        .with_checkpointing_strategy(
            ComposedCheckpointingStrategy::builder()
                .add(KeepLastNCheckpoints::new(config.file.checkpoints_kept))
                .add(best_epoch_strategy(config.file.best_metric))
                .build(),
        )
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
    let guard = DivergenceGuard::new(config.file.early_stopping.as_ref().map(|e| e.init()));
    training = training.early_stopping(guard.clone());
    let t0 = Instant::now();
    let iterations = config.file.epochs * loaders.train_items.div_ceil(batch);
    let scheduler = crate::config::lr_scheduler(&config.file, iterations)
        .map_err(|e| TrainError::invalid(&config.path, format!("lr_schedule: {e}")))?;
    let result = training.launch(Learner::new(learner_model, optim, scheduler));
    let train_seconds = t0.elapsed().as_secs_f64();
    if let Some(message) = loaders.errors.first() {
        // burn-train ends the epoch early on a sample it cannot read; the run must not go on.
        return Err(TrainError::invalid(
            &data_root,
            format!("a training or validation sample could not be read: {message}"),
        ));
    }
    let model = result.model.model;
    if let Some(epoch) = guard.diverged_at() {
        // Its records hold non-finite weights: gone, so `--resume` restarts from the epoch before.
        for kind in RECORDS {
            let path = record_path(&ckpt_dir, kind, epoch);
            if path.exists() {
                std::fs::remove_file(&path).map_err(|e| TrainError::io(&path, e))?;
            }
        }
        return Err(TrainError::Diverged {
            path: config.path.clone(),
            epoch,
            message: format!(
                "the mean training loss of epoch {epoch} is not finite (learning rate {}); nothing was kept \
                 from this epoch: lower optimizer.learning_rate and `--resume` from epoch {}",
                config.file.optimizer.learning_rate,
                epoch - 1
            ),
        });
    }
    // Every finished epoch is checkpointed before the early-stopping check, so the last
    // checkpoint is the last epoch trained (all `epochs` without early stopping).
    let epochs_completed = last_complete_epoch(&ckpt_dir).unwrap_or(config.file.epochs);
    let epochs_run = epochs_completed.saturating_sub(start_epoch);

    // The kept epoch: the best by `best_metric` among those whose model record survives (the
    // composed checkpointing strategy keeps the best one besides the last few).
    let table = EpochTable::read(&metrics_csv)?;
    let metric = config.file.best_metric;
    let candidates: Vec<usize> = (1..=epochs_completed)
        .filter(|&e| crate::checkpointer::is_complete(&record_path(&ckpt_dir, "model", e)))
        .collect();
    let (best_epoch, best_value) =
        table.best(metric.column(), metric.higher_is_better(), &candidates).ok_or_else(|| {
            TrainError::invalid(
                &metrics_csv,
                format!("no `{}` value for any of the epochs {candidates:?}", metric.column()),
            )
        })?;
    let best = if best_epoch == epochs_completed {
        model.clone()
    } else {
        let path = record_path(&ckpt_dir, "model", best_epoch);
        read_checked(&path, &identity)?;
        let record = ModuleRecord::load(&path).map_err(|e| TrainError::invalid(&path, e.to_string()))?;
        // Into a fresh model on the inference device and in validation mode, as burn-train hands
        // back the trained one: in training mode the validation pass below, whose batches live on
        // the autodiff device, would run BatchNorm on batch statistics and write them into its
        // running statistics. Not into a clone of `model`: clones share BatchNorm's running
        // statistics (Burn's `RunningState`), which loading a record writes in place, so last/
        // would be saved with the best epoch's statistics.
        let fresh = config
            .model
            .init(&device.clone().without_autodiff())
            .map_err(|e| TrainError::invalid(&config.path, e.to_string()))?
            .valid();
        MaterialLearner::new(fresh, config.file.aux_weight)
            .try_load_record(record)
            .map_err(|e| TrainError::invalid(&path, e.to_string()))?
            .model
    };

    // Per-class accuracy on the validation split: burn-train's metrics are overall only.
    let valid_loader = crate::data::eval_loader(ds, &split.validate, &config.crops, &device.clone())?;
    let confusion = evaluate_loader(&best, &valid_loader, &config.model.classes)?;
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
    let checkpoint = opts.out.join(BEST_DIR);
    let last_checkpoint = opts.out.join(LAST_DIR);
    let mut training_meta = serde_json::json!({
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
        "best_metric": metric.name(),
        "init": init,
        "class_weights": class_weights,
    });
    let mut last_meta = training_meta.clone();
    last_meta["epoch"] = epochs_completed.into();
    matmap_model::checkpoint::save(&last_checkpoint, &model, &config.model, last_meta)
        .map_err(|e| TrainError::invalid(&last_checkpoint, e.to_string()))?;
    training_meta["epoch"] = best_epoch.into();
    training_meta["best_value"] = best_value.into();
    training_meta["valid_accuracy"] = confusion.accuracy().into();
    training_meta["valid_macro_f1"] = confusion.macro_f1().into();
    matmap_model::checkpoint::save(&checkpoint, &best, &config.model, training_meta)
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
        steps: epochs_run * loaders.train_items.div_ceil(batch),
        images_per_second: (epochs_run * loaders.train_items) as f64 / train_seconds.max(1e-9),
        best_epoch,
        best_metric: metric.name().to_string(),
        best_value,
        valid_accuracy: confusion.accuracy(),
        valid_macro_f1: confusion.macro_f1(),
        valid_confusion: confusion,
        checkpoint,
        last_checkpoint,
        init,
        class_weights,
    };
    write_json(&opts.out.join("summary.json"), &summary)?;
    commit_run_folder(&opts.out)?;
    Ok(summary)
}

/// Writes the run folder's `manifest.json` over the files both trainers leave (the two
/// checkpoint folders, `metrics.csv`, `summary.json`, `init.json` and `report.md` where they
/// exist): the run folder is then one complete set ([`matmap_model::checkpoint::RUN_FORMAT`]).
pub fn commit_run_folder(out: &Path) -> Result<()> {
    use matmap_model::checkpoint::{META_FILE, RUN_FORMAT, WEIGHTS_FILE};
    let mut files: Vec<String> = Vec::new();
    for dir in [BEST_DIR, LAST_DIR] {
        files.push(format!("{dir}/{WEIGHTS_FILE}"));
        files.push(format!("{dir}/{META_FILE}"));
    }
    for optional in [METRICS_CSV, "summary.json", INIT_REPORT, "report.md"] {
        if out.join(optional).is_file() {
            files.push(optional.to_string());
        }
    }
    let names: Vec<&str> = files.iter().map(String::as_str).collect();
    Ok(manifest::commit(out, RUN_FORMAT, &names)?)
}

/// burn-train's strategy that keeps the best epoch's records by `metric` (epoch mean).
fn best_epoch_strategy(metric: ValidMetric) -> MetricCheckpointingStrategy {
    let split = burn::train::metric::store::Split::Valid;
    match metric {
        ValidMetric::ValidLoss => {
            MetricCheckpointingStrategy::new(&LossMetric::new(), Aggregate::Mean, Direction::Lowest, split)
        }
        ValidMetric::ValidAccuracy => MetricCheckpointingStrategy::new(
            &AccuracyMetric::new(),
            Aggregate::Mean,
            Direction::Highest,
            split,
        ),
    }
}

/// Writes pretty JSON atomically.
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    let bytes = serde_json::to_vec_pretty(value).map_err(|e| TrainError::invalid(path, e.to_string()))?;
    matmap_data::fsutil::write_atomic(path, &bytes)?;
    Ok(())
}
