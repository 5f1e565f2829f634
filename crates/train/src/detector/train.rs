//! `matmap train` for the detector: a hand-written epoch loop (see the module docs of
//! [`super`] for why not burn-train's `Learner`) with the YOLOv5 loss, Adam/AdamW, the warm-up +
//! decay schedule, seeded augmentation, validation mAP, TensorBoard scalars, atomic epoch
//! checkpoints (model + optimiser + loop state) for `--resume`, `metrics.csv`, optional early
//! stopping, and the detector checkpoint folders `<out>/best` (the best validated epoch) and
//! `<out>/last`.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use burn::module::Module;
use burn::optim::grad_clipping::GradientClippingConfig;
use burn::optim::{AdamConfig, AdamWConfig, GradientsParams, ModuleOptimizer, OptimizerRecord};
use burn::store::ModuleRecord;
use burn::tensor::Device;
use burn::train::checkpoint::Checkpointer;
use burn::train::logger::TrainingProgressLogger;
use matmap_model::yolo::{NmsConfig, Yolo, YoloConfig, YoloLoss, loss::scalar};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::config::{DetectionMetric, DetectorEarlyStopping, DetectorTrainConfig, OptimizerKind};
use super::data::LetterboxedSplit;
use super::report::write_report;
use super::schedule::lr_factor;
use crate::checkpointer::{
    AtomicFileCheckpointer, check_path, is_complete, read_checked, record_path, write_checked,
};
use crate::detection_metrics::{DetectionEvaluator, DetectionMetrics};
use crate::early_stopping::{Better, Patience};
use crate::epoch_table::{EpochTable, METRICS_CSV};
use crate::error::{Result, TrainError};
use crate::progress::ProgressRenderer;
use crate::run_identity::RunIdentity;
use crate::tensorboard::TensorBoardLogger;
use crate::train::{BEST_DIR, EPOCH_CHECKPOINTS, INIT_REPORT, LAST_DIR, TENSORBOARD_DIR, write_json};

/// What one detector run is asked to do beyond its config.
#[derive(Debug, Clone)]
pub struct DetectorTrainOptions {
    /// YOLO-layout dataset folder; the config's `data.path` when `None`.
    pub data: Option<PathBuf>,
    /// Run folder.
    pub out: PathBuf,
    /// Continue from the last complete epoch checkpoint in `out`.
    pub resume: bool,
    /// Prefix of progress lines.
    pub label: String,
    /// Where progress is reported.
    pub progress: matmap_data::progress::Progress,
    /// YOLOv5 weights to start from; the config's `init` when `None`. Ignored on `--resume`.
    pub init: Option<PathBuf>,
}

/// One epoch's figures (kept in the epoch state, `model.json` and `report.md`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpochRecord {
    pub epoch: usize,
    pub loss: f64,
    pub box_loss: f64,
    pub obj_loss: f64,
    pub cls_loss: f64,
    pub learning_rate: f64,
    pub train_seconds: f64,
    pub images_per_second: f64,
    /// `None` on epochs without validation.
    pub map50: Option<f64>,
    pub map50_95: Option<f64>,
}

/// What the loop needs besides model and optimiser to continue after an epoch.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct LoopState {
    epoch: usize,
    history: Vec<EpochRecord>,
}

/// The outcome of a run, also written as `summary.json` in the run folder.
#[derive(Debug, Clone, Serialize)]
pub struct DetectorTrainSummary {
    pub name: String,
    pub architecture: String,
    pub data: PathBuf,
    pub train_images: usize,
    pub val_images: usize,
    pub epochs: usize,
    /// Epochs trained in total (fewer than `epochs` when early stopping ended the run).
    pub epochs_completed: usize,
    pub stopped_early: bool,
    /// The epoch this process started after (0 unless resumed).
    pub resumed_from: usize,
    /// The epoch kept as `best/`, by `best_metric` (`map50` or `map50_95`), and its value.
    pub best_epoch: usize,
    pub best_metric: String,
    pub best_value: f64,
    /// Wall time of this process's epochs, validation included.
    pub wall_seconds: f64,
    /// Training images per second over the training steps of this process (no validation).
    pub images_per_second: f64,
    /// The kept model's validation figures.
    pub map50: f64,
    pub map50_95: f64,
    pub validation: DetectionMetrics,
    /// The kept model (`best/`) and the last epoch's (`last/`).
    pub checkpoint: PathBuf,
    pub last_checkpoint: PathBuf,
    /// What the pretrained initialisation loaded, when there was one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub init: Option<matmap_model::InitReport>,
}

/// The best validated epoch so far by `metric` (ties keep the earlier) and the `[early_stopping]`
/// state, fed one epoch record at a time.
struct EpochJudge {
    metric: DetectionMetric,
    best: Option<(usize, f64)>,
    stopping: Option<(DetectionMetric, Patience)>,
}

impl EpochJudge {
    fn new(metric: DetectionMetric, early: Option<&DetectorEarlyStopping>) -> Self {
        let stopping = early.map(|e| (e.metric, Patience::new(Better::Higher, e.patience, e.min_delta)));
        EpochJudge { metric, best: None, stopping }
    }

    /// Records an epoch: whether it is the new best, and whether training should stop after it.
    fn observe(&mut self, r: &EpochRecord) -> (bool, bool) {
        let improved = match self.metric.value(r) {
            Some(v) if self.best.is_none_or(|(_, b)| v > b) => {
                self.best = Some((r.epoch, v));
                true
            }
            _ => false,
        };
        let stop = match &mut self.stopping {
            Some((m, p)) => m.value(r).is_some_and(|v| p.update(r.epoch, v)),
            None => false,
        };
        (improved, stop)
    }
}

const STATE: &str = "state";

fn state_path(dir: &Path, epoch: usize) -> PathBuf {
    dir.join(format!("{STATE}-{epoch}.json"))
}

/// The highest epoch whose model, optimiser and loop-state records are all in `dir`. The state
/// file is written last, so its presence marks a complete epoch.
pub fn last_complete_epoch(dir: &Path) -> Option<usize> {
    let entries = std::fs::read_dir(dir).ok()?;
    let mut epochs: Vec<usize> = entries
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            name.strip_prefix("state-")?.strip_suffix(".json")?.parse().ok()
        })
        .collect();
    epochs.sort_unstable();
    epochs.into_iter().rev().find(|&e| {
        ["model", "optim"].iter().all(|r| is_complete(&record_path(dir, r, e)))
            && is_complete(&state_path(dir, e))
    })
}

fn optimizer(config: &DetectorTrainConfig) -> ModuleOptimizer {
    let o = &config.file.optimizer;
    let clip = o.grad_clip_norm.map(GradientClippingConfig::Norm);
    match o.kind {
        OptimizerKind::Adam => AdamConfig::new()
            .with_beta_1(o.beta_1)
            .with_beta_2(o.beta_2)
            .with_epsilon(o.epsilon)
            .with_weight_decay(Some(burn::optim::decay::WeightDecayConfig::new(o.weight_decay as f32)))
            .with_grad_clipping(clip)
            .init(),
        OptimizerKind::Adamw => AdamWConfig::new()
            .with_beta_1(o.beta_1)
            .with_beta_2(o.beta_2)
            .with_epsilon(o.epsilon)
            .with_weight_decay(o.weight_decay as f32)
            .with_grad_clipping(clip)
            .init(),
    }
}

/// Validation mAP of `model` over `split`; `device` is the model's (for a training run, the
/// inner device of `model.valid()`).
pub fn evaluate_split(
    model: &Yolo,
    config: &YoloConfig,
    split: &LetterboxedSplit,
    nms: &NmsConfig,
    batch_size: usize,
    device: &Device,
) -> DetectionMetrics {
    let mut evaluator = DetectionEvaluator::new(config.num_classes());
    let anchors = config.anchor_set();
    let indices: Vec<usize> = (0..split.len()).collect();
    for chunk in indices.chunks(batch_size.max(1)) {
        let batch = split.batch(chunk, None, device);
        let detections = model.detect(batch.images, &anchors, nms);
        for (&i, dets) in chunk.iter().zip(&detections) {
            evaluator.add_image(dets, &split.truths(i));
        }
    }
    evaluator.summary(&config.classes, split.len())
}

/// Runs (or resumes) one detector training and writes `out/best` and `out/last` (detector checkpoint
/// folder), `out/tensorboard`, `out/checkpoint` (epoch records), `out/report.md` and
/// `out/summary.json`. `device` must be an autodiff device.
pub fn train_detector(
    config: &DetectorTrainConfig,
    opts: &DetectorTrainOptions,
    device: &Device,
) -> Result<DetectorTrainSummary> {
    let f = &config.file;
    let data_root = opts
        .data
        .clone()
        .or_else(|| f.data.path.clone())
        .ok_or_else(|| TrainError::invalid(&config.path, "no data: pass --data or set data.path"))?;
    let ckpt_dir = opts.out.join(EPOCH_CHECKPOINTS);
    let resume_epoch = match (opts.resume, last_complete_epoch(&ckpt_dir)) {
        (true, None) => {
            return Err(TrainError::invalid(
                &ckpt_dir,
                "--resume: no complete epoch checkpoint (model, optim, state, each with its check file)",
            ));
        }
        (false, Some(_)) => {
            return Err(TrainError::invalid(
                &ckpt_dir,
                "holds checkpoints of an earlier run: pass --resume to continue it, or choose another --out",
            ));
        }
        (true, Some(e)) => e.min(f.epochs),
        (false, None) => 0,
    };

    let size = config.model.input_size as u32;
    let (train, classes) =
        LetterboxedSplit::load(&data_root, &f.data.train_split, size, f.data.max_train_images)?;
    let (val, val_classes) =
        LetterboxedSplit::load(&data_root, &f.data.val_split, size, f.data.max_val_images)?;
    if classes != val_classes {
        return Err(TrainError::invalid(&data_root, "train and val splits name different classes"));
    }
    // The head's width follows the data: the dataset's class list replaces the model config's.
    let mut model_config = config.model.clone();
    model_config.classes = classes;
    model_config
        .validate(&config.path.display().to_string())
        .map_err(|e| TrainError::Config(e.to_string()))?;

    let identity = Arc::new(RunIdentity::new(
        &serde_json::json!({"train": f, "model": model_config}),
        format!("{}:{}", train.hash, val.hash),
    ));

    std::fs::create_dir_all(&opts.out).map_err(|e| TrainError::io(&opts.out, e))?;
    // From here until the end the run folder is not one complete set.
    matmap_data::manifest::retract(&opts.out)?;
    device.seed(f.seed);
    let mut model = model_config.init(device);
    let init_path = opts.init.clone().or_else(|| f.init.clone());
    let init = match &init_path {
        Some(path) if resume_epoch == 0 => {
            let report = model
                .init_from_yolov5(path, &model_config.anchor_set())
                .map_err(|e| TrainError::Config(e.to_string()))?;
            write_json(&opts.out.join(INIT_REPORT), &report)?;
            Some(report)
        }
        _ => None,
    };
    let eval_device = device.clone().without_autodiff();
    let mut optim = optimizer(config);
    let model_ckpt = AtomicFileCheckpointer::new(&ckpt_dir, "model", identity.clone());
    let optim_ckpt = AtomicFileCheckpointer::new(&ckpt_dir, "optim", identity.clone());
    let mut history: Vec<EpochRecord> = Vec::new();
    if resume_epoch > 0 {
        let path = record_path(&ckpt_dir, "model", resume_epoch);
        let record: ModuleRecord = model_ckpt
            .restore(resume_epoch)
            .map_err(|e| TrainError::invalid(&path, format!("cannot resume from this epoch record: {e}")))?;
        model = model.try_load_record(record).map_err(|e| {
            TrainError::invalid(&path, format!("does not fit the model of {}: {e}", config.path.display()))
        })?;
        let record: OptimizerRecord = optim_ckpt
            .restore(resume_epoch)
            .map_err(|e| TrainError::invalid(record_path(&ckpt_dir, "optim", resume_epoch), e.to_string()))?;
        optim = optim.load_record(record);
        let path = state_path(&ckpt_dir, resume_epoch);
        let bytes = read_checked(&path, &identity)?;
        let state: LoopState =
            serde_json::from_slice(&bytes).map_err(|e| TrainError::invalid(&path, e.to_string()))?;
        history = state.history;
    }

    let loss_fn = YoloLoss::new(
        &model_config.loss,
        model_config.anchor_set(),
        model_config.num_classes(),
        model_config.input_size,
    );
    let v = &f.validation;
    let val_nms = NmsConfig {
        conf_threshold: v.conf_threshold,
        iou_threshold: v.iou_threshold,
        max_detections: v.max_detections,
        ..model_config.nms.clone()
    };
    let per_epoch = train.len().div_ceil(f.batch_size);
    let total = per_epoch * f.epochs;
    let mut tb = TensorBoardLogger::new(opts.out.join(TENSORBOARD_DIR))?
        .with_table(EpochTable::open(opts.out.join(METRICS_CSV), Some(resume_epoch))?);
    let metric = f.best_metric;
    // Rebuilt from the history on resume, so a resumed run keeps and stops as an uninterrupted one.
    let mut judge = EpochJudge::new(metric, f.early_stopping.as_ref());
    let mut stop = false;
    for r in &history {
        stop = judge.observe(r).1;
    }
    let best_dir = opts.out.join(BEST_DIR);
    let meta = |history: &[EpochRecord], metrics: &DetectionMetrics, epoch: usize| {
        serde_json::json!({
            "task": "detection",
            "config": config.file,
            "data": data_root,
            "train_split": f.data.train_split,
            "val_split": f.data.val_split,
            "train_hash": train.hash,
            "val_hash": val.hash,
            "train_images": train.len(),
            "val_images": val.len(),
            "epochs": f.epochs,
            "epoch": epoch,
            "seed": f.seed,
            "best_metric": metric.name(),
            "val_map50": metrics.map50,
            "val_map50_95": metrics.map50_95,
            "val_per_class": metrics.per_class,
            "history": history,
            "init": init,
        })
    };
    let mut best_metrics: Option<DetectionMetrics> = None;
    let mut progress = ProgressRenderer::new(opts.label.clone(), opts.progress.clone());
    progress.start(f.epochs, resume_epoch + 1, Some(train.len()), None);
    let t_run = Instant::now();
    let mut step_seconds = 0.0;
    let mut last_metrics: Option<DetectionMetrics> = None;

    let mut epochs_completed = resume_epoch;
    for epoch in resume_epoch..f.epochs {
        if stop {
            break;
        }
        progress.update_epoch(epoch);
        let mut order: Vec<usize> = (0..train.len()).collect();
        order.shuffle(&mut ChaCha8Rng::seed_from_u64(
            f.seed ^ (epoch as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15),
        ));
        progress.start_split("train", train.len());
        let t_epoch = Instant::now();
        let (mut sums, mut seen) = ([0.0f64; 4], 0usize);
        let mut lr = f.optimizer.learning_rate;
        for (b, chunk) in order.chunks(f.batch_size).enumerate() {
            let iteration = epoch * per_epoch + b;
            lr = f.optimizer.learning_rate * lr_factor(&f.schedule, iteration, per_epoch, total);
            let batch = train.batch(chunk, Some((&f.augment, f.seed, epoch)), device);
            let out = loss_fn.forward(&model.forward(batch.images), &batch.targets);
            let parts =
                [scalar(&out.loss), scalar(&out.box_loss), scalar(&out.obj_loss), scalar(&out.cls_loss)];
            if !parts[0].is_finite() {
                return Err(TrainError::Diverged {
                    path: config.path.clone(),
                    epoch: epoch + 1,
                    message: format!(
                        "the loss is {} at iteration {iteration}, before that step; nothing of this epoch was \
                         saved: lower optimizer.learning_rate and `--resume` from epoch {epoch}",
                        parts[0]
                    ),
                });
            }
            let grads = GradientsParams::from_grads(out.loss.backward(), &model);
            model = optim.step(lr, model, grads);
            for (s, p) in sums.iter_mut().zip(parts) {
                *s += p as f64 * chunk.len() as f64;
            }
            seen += chunk.len();
            tb.scalar("train/loss", parts[0] as f64, iteration);
            tb.scalar("train/learning_rate", lr, iteration);
            progress.update_split(seen);
        }
        let train_seconds = t_epoch.elapsed().as_secs_f64();
        // The last step's BatchNorm statistics are still pending: merge them before validating
        // and checkpointing, or a resumed run starts one statistics update behind.
        model.sync_running_stats();
        step_seconds += train_seconds;
        progress.end_split();
        let means = sums.map(|s| s / seen.max(1) as f64);
        let validate = (epoch + 1) % v.every == 0 || epoch + 1 == f.epochs;
        let metrics = validate.then(|| {
            evaluate_split(&model.valid(), &model_config, &val, &val_nms, v.batch_size, &eval_device)
        });
        let record = EpochRecord {
            epoch: epoch + 1,
            loss: means[0],
            box_loss: means[1],
            obj_loss: means[2],
            cls_loss: means[3],
            learning_rate: lr,
            train_seconds,
            images_per_second: seen as f64 / train_seconds.max(1e-9),
            map50: metrics.as_ref().map(|m| m.map50),
            map50_95: metrics.as_ref().map(|m| m.map50_95),
        };
        log_epoch(&mut tb, &record, metrics.as_ref());
        opts.progress.note(&format!(
            "{} epoch {}/{}: loss {:.4} (box {:.4}, obj {:.4}, cls {:.4}), lr {:.2e}, {:.2} images/s{}",
            opts.label,
            epoch + 1,
            f.epochs,
            record.loss,
            record.box_loss,
            record.obj_loss,
            record.cls_loss,
            lr,
            record.images_per_second,
            metrics
                .as_ref()
                .map(|m| format!(", val mAP@0.5 {:.4}, mAP@0.5:0.95 {:.4}", m.map50, m.map50_95))
                .unwrap_or_default()
        ));
        let (improved, stop_now) = judge.observe(&record);
        stop = stop_now;
        if let (true, Some(m)) = (improved, &metrics) {
            // Written before the epoch checkpoint: a run killed in between redoes the epoch
            // and rewrites the same model here.
            let mut h = history.clone();
            h.push(record.clone());
            matmap_model::yolo::checkpoint::save(
                &best_dir,
                &model.valid(),
                &model_config,
                meta(&h, m, epoch + 1),
            )
            .map_err(|e| TrainError::invalid(&best_dir, e.to_string()))?;
            best_metrics = Some(m.clone());
        }
        history.push(record);
        if metrics.is_some() {
            last_metrics = metrics;
        }
        epochs_completed = epoch + 1;
        save_epoch(&ckpt_dir, &model_ckpt, &optim_ckpt, &model, &optim, epoch + 1, &history)?;
        if epoch + 1 > f.checkpoints_kept {
            delete_epoch(&ckpt_dir, &model_ckpt, &optim_ckpt, epoch + 1 - f.checkpoints_kept)?;
        }
    }
    progress.end();
    tb.flush();
    let wall_seconds = t_run.elapsed().as_secs_f64();
    let epochs_run = epochs_completed - resume_epoch;

    let last = match last_metrics {
        Some(m) => m,
        None => evaluate_split(&model.valid(), &model_config, &val, &val_nms, v.batch_size, &eval_device),
    };
    let last_dir = opts.out.join(LAST_DIR);
    matmap_model::yolo::checkpoint::save(
        &last_dir,
        &model.valid(),
        &model_config,
        meta(&history, &last, epochs_completed),
    )
    .map_err(|e| TrainError::invalid(&last_dir, e.to_string()))?;
    let (best_epoch, best_value) = judge.best.ok_or_else(|| {
        TrainError::invalid(&config.path, "no epoch was validated, so none can be kept as best/")
    })?;
    // A best epoch from before a resume: its figures are read back from the saved model.
    let metrics = match best_metrics {
        Some(m) => m,
        None => {
            let (kept, kept_meta) = matmap_model::yolo::checkpoint::load(&best_dir, &eval_device)
                .map_err(|e| TrainError::invalid(&best_dir, e.to_string()))?;
            if kept_meta.training.get("epoch").and_then(|e| e.as_u64()) != Some(best_epoch as u64) {
                return Err(TrainError::invalid(
                    &best_dir,
                    format!(
                        "holds another epoch than the history's best ({best_epoch}); retrain or remove it"
                    ),
                ));
            }
            evaluate_split(&kept, &model_config, &val, &val_nms, v.batch_size, &eval_device)
        }
    };
    let checkpoint = best_dir;
    let summary = DetectorTrainSummary {
        name: f.name.clone(),
        architecture: model_config.name.clone(),
        data: data_root,
        train_images: train.len(),
        val_images: val.len(),
        epochs: f.epochs,
        epochs_completed,
        stopped_early: epochs_completed < f.epochs,
        resumed_from: resume_epoch,
        best_epoch,
        best_metric: metric.name().to_string(),
        best_value,
        wall_seconds,
        images_per_second: (epochs_run * train.len()) as f64 / step_seconds.max(1e-9),
        map50: metrics.map50,
        map50_95: metrics.map50_95,
        validation: metrics,
        checkpoint,
        last_checkpoint: last_dir,
        init,
    };
    write_report(&opts.out.join("report.md"), &summary, &history)?;
    write_json(&opts.out.join("summary.json"), &summary)?;
    crate::train::commit_run_folder(&opts.out)?;
    Ok(summary)
}

fn log_epoch(tb: &mut TensorBoardLogger, r: &EpochRecord, metrics: Option<&DetectionMetrics>) {
    let e = r.epoch;
    tb.scalar("train/epoch/loss", r.loss, e);
    tb.scalar("train/epoch/box_loss", r.box_loss, e);
    tb.scalar("train/epoch/obj_loss", r.obj_loss, e);
    tb.scalar("train/epoch/cls_loss", r.cls_loss, e);
    tb.scalar("train/epoch/time_s", r.train_seconds, e);
    tb.scalar("train/epoch/images_per_second", r.images_per_second, e);
    tb.scalar("train/epoch/learning_rate", r.learning_rate, e);
    if let Some(m) = metrics {
        tb.scalar("valid/epoch/map50", m.map50, e);
        tb.scalar("valid/epoch/map50_95", m.map50_95, e);
        for c in &m.per_class {
            if let (Some(ap50), Some(ap)) = (c.ap50, c.ap50_95) {
                let tag = c.class.replace(' ', "_");
                tb.scalar(&format!("valid/epoch/ap50/{tag}"), ap50, e);
                tb.scalar(&format!("valid/epoch/ap50_95/{tag}"), ap, e);
            }
        }
    }
    tb.flush();
}

fn save_epoch(
    dir: &Path,
    model_ckpt: &AtomicFileCheckpointer,
    optim_ckpt: &AtomicFileCheckpointer,
    model: &Yolo,
    optim: &ModuleOptimizer,
    epoch: usize,
    history: &[EpochRecord],
) -> Result<()> {
    let err = |name: &str, e: burn::train::checkpoint::CheckpointerError| {
        TrainError::invalid(record_path(dir, name, epoch), e.to_string())
    };
    model_ckpt.save(epoch, model.clone().into_record()).map_err(|e| err("model", e))?;
    Checkpointer::<OptimizerRecord>::save(optim_ckpt, epoch, optim.to_record())
        .map_err(|e| err("optim", e))?;
    let state = LoopState { epoch, history: history.to_vec() };
    let path = state_path(dir, epoch);
    let json = serde_json::to_vec_pretty(&state).map_err(|e| TrainError::invalid(&path, e.to_string()))?;
    write_checked(&path, &json, model_ckpt.identity())
}

fn delete_epoch(
    dir: &Path,
    model_ckpt: &AtomicFileCheckpointer,
    optim_ckpt: &AtomicFileCheckpointer,
    epoch: usize,
) -> Result<()> {
    // The state file goes first, so the epoch stops counting as complete before its records go.
    let state = state_path(dir, epoch);
    for p in [check_path(&state), state] {
        if p.exists() {
            std::fs::remove_file(&p).map_err(|e| TrainError::io(&p, e))?;
        }
    }
    let err = |name: &str, e: burn::train::checkpoint::CheckpointerError| {
        TrainError::invalid(record_path(dir, name, epoch), e.to_string())
    };
    Checkpointer::<ModuleRecord>::delete(model_ckpt, epoch).map_err(|e| err("model", e))?;
    Checkpointer::<OptimizerRecord>::delete(optim_ckpt, epoch).map_err(|e| err("optim", e))
}
