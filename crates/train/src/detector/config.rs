//! Detector training configs (`configs/train/yolo-*.toml`, `task = "detection"`): which YOLO
//! model, which YOLO-layout data, the optimiser (Adam or AdamW), the YOLOv5-like learning-rate
//! schedule (linear warm-up, then cosine or linear decay), the augmentation and the validation
//! settings. Paths inside a config are relative to the config file, like the material configs.

use matmap_data::config_file::{self, Overrides};
use std::path::{Path, PathBuf};

use matmap_model::yolo::YoloConfig;
use serde::{Deserialize, Serialize};

use crate::error::{Result, TrainError};

/// The file as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DetectorTrainConfigFile {
    /// Always `detection`: what tells `matmap train` this is not a material config.
    pub task: String,
    /// Run name (default output folder `runs/<name>`).
    pub name: String,
    /// YOLO model config (`configs/model/yolo-*.toml`), relative to this file.
    pub model: PathBuf,
    /// Overrides the model config's input size (a multiple of 32).
    #[serde(default)]
    pub input_size: Option<usize>,
    pub data: DetectorDataConfig,
    pub optimizer: DetectorOptimizerConfig,
    pub schedule: ScheduleConfig,
    pub augment: AugmentConfig,
    pub validation: ValidationConfig,
    pub epochs: usize,
    pub batch_size: usize,
    /// Seed of weight initialisation, of the epoch shuffles and of the augmentation.
    pub seed: u64,
    /// How many epoch checkpoints (model + optimiser + state) are kept for `--resume`.
    #[serde(default = "default_kept")]
    pub checkpoints_kept: usize,
    /// The validation metric whose best epoch is kept as `best/` (`map50` by default).
    #[serde(default)]
    pub best_metric: DetectionMetric,
    /// Stop before `epochs` when `metric` has not improved by more than `min_delta` over
    /// `patience` validated epochs; all `epochs` run when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub early_stopping: Option<DetectorEarlyStopping>,
    /// A YOLOv5 state dict (`.pt`, `.pth`, `.safetensors`) that initialises the detector before
    /// training; relative to this file. `--init` overrides it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub init: Option<PathBuf>,
}

/// A validation figure of the detector.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DetectionMetric {
    #[default]
    Map50,
    Map50_95,
}

impl DetectionMetric {
    /// Its column in `metrics.csv`.
    pub fn column(self) -> &'static str {
        match self {
            DetectionMetric::Map50 => "valid/map50",
            DetectionMetric::Map50_95 => "valid/map50_95",
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            DetectionMetric::Map50 => "map50",
            DetectionMetric::Map50_95 => "map50_95",
        }
    }

    /// Its value in an epoch record (`None` when the epoch was not validated).
    pub fn value(self, r: &super::train::EpochRecord) -> Option<f64> {
        match self {
            DetectionMetric::Map50 => r.map50,
            DetectionMetric::Map50_95 => r.map50_95,
        }
    }
}

/// `[early_stopping]` of a detector config.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DetectorEarlyStopping {
    pub metric: DetectionMetric,
    /// Validated epochs without improvement after which training stops (at least 1).
    pub patience: usize,
    #[serde(default)]
    pub min_delta: f64,
}

fn default_kept() -> usize {
    2
}

/// A YOLO text-layout dataset (as `matmap synth --parts yolo` writes into `<out>/yolo`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DetectorDataConfig {
    /// Default dataset folder when `--data` is not given (relative to the working directory).
    #[serde(default)]
    pub path: Option<PathBuf>,
    /// Training split folder name (`images/<train_split>`).
    #[serde(default = "default_train_split")]
    pub train_split: String,
    /// Validation split folder name.
    #[serde(default = "default_val_split")]
    pub val_split: String,
    /// Use only the first n training images (sorted by name); all when absent. For tests.
    #[serde(default)]
    pub max_train_images: Option<usize>,
    /// Use only the first n validation images; all when absent.
    #[serde(default)]
    pub max_val_images: Option<usize>,
}

fn default_train_split() -> String {
    "train".into()
}
fn default_val_split() -> String {
    "val".into()
}

/// Which Adam.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum OptimizerKind {
    /// Adam with L2 weight decay added to the gradient.
    Adam,
    /// AdamW: decoupled weight decay (YOLOv5's `--optimizer AdamW`).
    Adamw,
}

/// Adam / AdamW settings. YOLOv5 uses `beta_1` = its momentum 0.937.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DetectorOptimizerConfig {
    pub kind: OptimizerKind,
    /// Peak learning rate (YOLOv5 `lr0`).
    pub learning_rate: f64,
    pub weight_decay: f64,
    #[serde(default = "default_beta1")]
    pub beta_1: f32,
    #[serde(default = "default_beta2")]
    pub beta_2: f32,
    #[serde(default = "default_eps")]
    pub epsilon: f32,
    /// Clip the gradient norm to this value (YOLOv5 clips at 10); none when absent.
    #[serde(default)]
    pub grad_clip_norm: Option<f32>,
}

fn default_beta1() -> f32 {
    0.937
}
fn default_beta2() -> f32 {
    0.999
}
fn default_eps() -> f32 {
    1e-8
}

/// How the learning rate decays after the warm-up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Decay {
    /// YOLOv5 `--cos-lr`: `((1 − cos(π t)) / 2)·(f − 1) + 1`.
    Cosine,
    /// YOLOv5's default: `(1 − t)·(1 − f) + f`.
    Linear,
    /// No decay.
    Constant,
}

/// The learning-rate schedule, as a factor of `optimizer.learning_rate` per iteration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScheduleConfig {
    /// Warm-up length in epochs (YOLOv5 `warmup_epochs` 3); may be fractional, 0 for none.
    pub warmup_epochs: f64,
    /// Factor at the first iteration of the warm-up, rising linearly to 1.
    pub warmup_start_factor: f64,
    pub decay: Decay,
    /// Factor at the end of training (YOLOv5 `lrf` 0.01).
    pub final_factor: f64,
}

/// Training-time augmentation (YOLOv5 `hyp.scratch-low.yaml` names), applied to the letterboxed
/// image, seeded per (seed, epoch, image).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AugmentConfig {
    /// Probability of a horizontal flip (`fliplr`).
    pub flip_lr: f64,
    /// Hue gain: the hue is shifted by up to ± this fraction of the circle (`hsv_h`).
    pub hsv_h: f64,
    /// Saturation gain: scaled by a factor in [1 − g, 1 + g] (`hsv_s`).
    pub hsv_s: f64,
    /// Value gain: scaled by a factor in [1 − g, 1 + g] (`hsv_v`).
    pub hsv_v: f64,
}

/// Validation: which epochs, and the detection thresholds of the mAP pass (YOLOv5 `val.py`
/// uses conf 0.001, IoU 0.6, 300 boxes, so that the precision–recall curve is complete).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ValidationConfig {
    /// Validate every n epochs (the last epoch always).
    pub every: usize,
    pub conf_threshold: f32,
    pub iou_threshold: f32,
    pub max_detections: usize,
    /// Images per validation forward pass.
    #[serde(default = "default_val_batch")]
    pub batch_size: usize,
}

fn default_val_batch() -> usize {
    8
}

/// A loaded, checked detector training config with its model config resolved.
#[derive(Debug, Clone)]
pub struct DetectorTrainConfig {
    pub path: PathBuf,
    pub file: DetectorTrainConfigFile,
    /// The model config, with `input_size` overridden when the train config sets one. Its
    /// classes are replaced by the dataset's at training time.
    pub model: YoloConfig,
}

/// `task = "detection"` marks a detector config; material configs have no `task` (or
/// `task = "material"`).
pub const DETECTION_TASK: &str = "detection";

/// The `task` of a training config file: `Some("detection")`, `Some("material")` or `None`.
pub fn task_of(path: &Path) -> Result<Option<String>> {
    let (value, _) = config_file::read_layered(path).map_err(|e| TrainError::invalid(e.path, e.message))?;
    match value.get("task") {
        None => Ok(None),
        Some(toml::Value::String(s)) => Ok(Some(s.clone())),
        Some(other) => Err(TrainError::invalid(path, format!("`task` must be a string, got {other}"))),
    }
}

impl DetectorTrainConfig {
    /// Reads the config and the model config it names.
    pub fn load(path: &Path) -> Result<Self> {
        Self::load_with(path, &Overrides::default())
    }

    /// [`DetectorTrainConfig::load`] with `extends` chains and `--set` overrides; keys under
    /// `model.` go to the model config the file names.
    pub fn load_with(path: &Path, overrides: &Overrides) -> Result<Self> {
        let file: DetectorTrainConfigFile = config_file::load(path, &overrides.without_sections(&["model"]))
            .map_err(|e| TrainError::invalid(e.path, e.message))?;
        let mut file = file;
        let dir = path.parent().unwrap_or(Path::new("."));
        file.init = file.init.map(|p| dir.join(p));
        let model_path = dir.join(&file.model);
        let mut model = YoloConfig::load_with(&model_path, &overrides.section("model"))
            .map_err(|e| TrainError::invalid(&model_path, e.to_string()))?;
        if let Some(size) = file.input_size {
            model.input_size = size;
        }
        model.validate(&path.display().to_string()).map_err(|e| TrainError::Config(e.to_string()))?;
        let config = DetectorTrainConfig { path: path.to_path_buf(), file, model };
        config.validate()?;
        Ok(config)
    }

    fn validate(&self) -> Result<()> {
        let f = &self.file;
        let bad = |m: String| Err(TrainError::invalid(&self.path, m));
        if f.task != DETECTION_TASK {
            return bad(format!("task must be `{DETECTION_TASK}`, got `{}`", f.task));
        }
        if f.epochs == 0 || f.batch_size == 0 || f.checkpoints_kept == 0 {
            return bad("epochs, batch_size and checkpoints_kept must be at least 1".into());
        }
        let o = &f.optimizer;
        let positive = |x: f64| x > 0.0 && x.is_finite();
        if !(positive(o.learning_rate) && (positive(o.weight_decay) || o.weight_decay == 0.0)) {
            return bad("optimizer.learning_rate must be > 0 and weight_decay >= 0".into());
        }
        if o.grad_clip_norm.is_some_and(|c| !positive(c as f64)) {
            return bad("optimizer.grad_clip_norm must be > 0".into());
        }
        let s = &f.schedule;
        let factor_ok = |x: f64| x > 0.0 && x <= 1.0;
        let warmup_ok = s.warmup_epochs == 0.0 || positive(s.warmup_epochs);
        if !(warmup_ok && factor_ok(s.warmup_start_factor) && factor_ok(s.final_factor)) {
            return bad(
                "schedule: warmup_epochs must be >= 0, warmup_start_factor and final_factor in (0, 1]".into(),
            );
        }
        let a = &f.augment;
        if !(0.0..=1.0).contains(&a.flip_lr)
            || [a.hsv_h, a.hsv_s, a.hsv_v].iter().any(|g| !(0.0..=1.0).contains(g))
        {
            return bad("augment: flip_lr and the hsv gains must be in [0, 1]".into());
        }
        let v = &f.validation;
        if v.every == 0 || v.batch_size == 0 || v.max_detections == 0 {
            return bad("validation: every, batch_size and max_detections must be at least 1".into());
        }
        if !(0.0..1.0).contains(&v.conf_threshold) || !(0.0..=1.0).contains(&v.iou_threshold) {
            return bad("validation: conf_threshold must be in [0, 1) and iou_threshold in [0, 1]".into());
        }
        if let Some(e) = &f.early_stopping
            && (e.patience == 0 || !(e.min_delta.is_finite() && e.min_delta >= 0.0))
        {
            return bad(format!(
                "early_stopping: patience must be at least 1 and min_delta finite and >= 0, got {} and {}",
                e.patience, e.min_delta
            ));
        }
        Ok(())
    }
}
