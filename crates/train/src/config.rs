//! Training configs (`configs/train/*.toml`): which model, which crop preprocessing, which data
//! and the optimisation settings of paper §IV-A (Adam, lr 1e-5, weight decay 5e-4, batch 4,
//! 50 epochs for the paper config). Paths inside a config are relative to the config file.

use matmap_data::config_file::{self, Overrides};
use std::path::{Path, PathBuf};

use burn::lr_scheduler::cosine::CosineAnnealingLrSchedulerConfig;
use burn::lr_scheduler::linear::LinearLrSchedulerConfig;
use burn::lr_scheduler::module_lr_scheduler::ModuleLrScheduler;
use matmap_data::crops::CropConfig;
use matmap_model::MaterialModelConfig;
use serde::{Deserialize, Serialize};

use crate::error::{Result, TrainError};

/// The file as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfigFile {
    /// `material` or absent; `detection` configs are read by [`crate::detector::config`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub task: Option<String>,
    /// Run name (default output folder `runs/<name>`).
    pub name: String,
    /// Model config (`configs/model/*.toml`), relative to this file.
    pub model: PathBuf,
    /// Crop preprocessing config (`configs/crops*.toml`), relative to this file.
    pub crops: PathBuf,
    /// Overrides the model config's architecture (`cafn`, `rgb_only`, `depth_only`,
    /// `late_fusion`), so that one file serves the four methods of Table II.
    #[serde(default)]
    pub arch: Option<matmap_model::Architecture>,
    pub data: DataConfig,
    pub optimizer: OptimizerConfig,
    pub epochs: usize,
    pub batch_size: usize,
    /// Loader threads. 1 keeps the batch order, and so the run, deterministic: Burn's
    /// multi-threaded loader interleaves worker batches in completion order.
    pub num_workers: usize,
    /// Seed of weight initialisation, of the epoch shuffles and of the validation split.
    pub seed: u64,
    /// Weight of every deep-supervision (auxiliary) loss term relative to the final one
    /// (paper §III-B "intermediate supervision"; the paper gives no weights: 1.0 is ours).
    pub aux_weight: f64,
    /// How many epoch checkpoints (model + optimiser + scheduler) are kept for `--resume`.
    #[serde(default = "default_kept")]
    pub checkpoints_kept: usize,
    /// Learning-rate decay over the run (burn-optim's schedulers, stepped per iteration and
    /// saved with the epoch checkpoints); a constant `optimizer.learning_rate` when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lr_schedule: Option<LrScheduleConfig>,
    /// Stop before `epochs` when a validation metric stops improving
    /// ([`crate::early_stopping`]); all `epochs` run when absent (the paper's protocol).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub early_stopping: Option<crate::early_stopping::EarlyStoppingConfig>,
    /// The validation metric whose best epoch is kept as `best/` (`valid_accuracy` by default).
    #[serde(default)]
    pub best_metric: crate::early_stopping::ValidMetric,
    /// Class weights of the loss: `none` (the paper's), `inverse_frequency` or
    /// `inverse_sqrt_frequency` ([`crate::data::inverse_frequency_weights`]), so that rare
    /// materials are learnt.
    #[serde(default)]
    pub class_balance: ClassBalance,
    /// A torchvision ResNet state dict (`.pth`, `.pt`, `.safetensors`) that initialises every
    /// backbone before training ([`matmap_model::init`]); relative to this file. `--init`
    /// overrides it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub init: Option<PathBuf>,
    /// At most this many optimiser steps per epoch (the first batches of each epoch's shuffle),
    /// for a dry run; whole epochs when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_steps_per_epoch: Option<usize>,
}

/// How the training loss weighs the classes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ClassBalance {
    #[default]
    None,
    InverseFrequency,
    InverseSqrtFrequency,
}

impl ClassBalance {
    /// The power of `mean count / n_c` in [`crate::data::inverse_frequency_weights`]; `None` for
    /// the unweighted loss.
    pub fn power(self) -> Option<f32> {
        match self {
            ClassBalance::None => None,
            ClassBalance::InverseFrequency => Some(1.0),
            ClassBalance::InverseSqrtFrequency => Some(0.5),
        }
    }
}

/// How the learning rate decays from `optimizer.learning_rate` to `final_factor` times it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LrScheduleConfig {
    /// `cosine` (burn's `CosineAnnealingLrScheduler`) or `linear` (`LinearLrScheduler`).
    pub decay: LrDecay,
    /// The rate at the last iteration, as a fraction of the initial one, in [0, 1].
    pub final_factor: f64,
}

/// The decay curve of [`LrScheduleConfig`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LrDecay {
    Cosine,
    Linear,
}

/// The scheduler for `iterations` optimiser steps: constant without `lr_schedule`.
pub fn lr_scheduler(
    file: &TrainConfigFile,
    iterations: usize,
) -> std::result::Result<ModuleLrScheduler, String> {
    let lr = file.optimizer.learning_rate;
    match &file.lr_schedule {
        None => Ok(lr.into()),
        Some(s) => {
            let final_lr = lr * s.final_factor;
            let iterations = iterations.max(1);
            match s.decay {
                LrDecay::Cosine => {
                    CosineAnnealingLrSchedulerConfig::new(lr, iterations).with_min_lr(final_lr).init()
                }
                LrDecay::Linear => LinearLrSchedulerConfig::new(lr, final_lr, iterations).init(),
            }
        }
    }
}

fn default_kept() -> usize {
    2
}

/// Where the samples come from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DataConfig {
    /// `washington`, `minc` or `fmd`.
    pub format: String,
    /// Default dataset folder when `--data` is not given (relative to the working directory).
    #[serde(default)]
    pub path: Option<PathBuf>,
    /// Material map file; by default the dataset's own `materials.toml` or the embedded table.
    #[serde(default)]
    pub materials: Option<PathBuf>,
    /// Fraction of the training samples held out for validation (whole instances for
    /// Washington-layout data).
    pub validation_fraction: f64,
    /// Washington: keep every n-th frame of each video (Lai et al.'s protocol uses 5).
    #[serde(default = "default_frame_step")]
    pub frame_step: u32,
    /// A dry run's subset: at most this many samples per material in each part (training,
    /// validation, test) of every split, spread over instances ([`splits::limit_per_class`]).
    /// Everything when absent.
    ///
    /// [`splits::limit_per_class`]: matmap_data::splits::limit_per_class
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_per_class: Option<usize>,
}

fn default_frame_step() -> u32 {
    1
}

/// Adam (paper §IV-A).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OptimizerConfig {
    pub learning_rate: f64,
    pub weight_decay: f64,
    #[serde(default = "default_beta1")]
    pub beta_1: f32,
    #[serde(default = "default_beta2")]
    pub beta_2: f32,
    #[serde(default = "default_eps")]
    pub epsilon: f32,
}

fn default_beta1() -> f32 {
    0.9
}
fn default_beta2() -> f32 {
    0.999
}
fn default_eps() -> f32 {
    1e-8
}

/// A loaded, checked training config with its model and crop configs resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainConfig {
    pub path: PathBuf,
    pub file: TrainConfigFile,
    /// The model config, with `input` rewritten from the crop config (see [`TrainConfig::load`]).
    pub model: MaterialModelConfig,
    pub crops: CropConfig,
}

impl TrainConfig {
    /// Reads the config and the two files it names. The crop config is the authority on
    /// preprocessing: the model config's `input` (which `model.json` records for inference) is
    /// set from it, so a checkpoint always states the normalisation it was trained with.
    pub fn load(path: &Path) -> Result<Self> {
        Self::load_with(path, &Overrides::default())
    }

    /// [`TrainConfig::load`] with `extends` chains and `--set` overrides; keys under `model.` and
    /// `crops.` go to the model and crop configs the file names.
    pub fn load_with(path: &Path, overrides: &Overrides) -> Result<Self> {
        match crate::detector::task_of(path)?.as_deref() {
            None | Some("material") => {}
            Some(crate::detector::DETECTION_TASK) => {
                return Err(TrainError::invalid(
                    path,
                    "a detection config (task = \"detection\"): `matmap train` runs it, this command takes material classifier configs",
                ));
            }
            Some(other) => {
                return Err(TrainError::invalid(
                    path,
                    format!("unknown task `{other}` (expected material or detection)"),
                ));
            }
        }
        let file: TrainConfigFile = config_file::load(path, &overrides.without_sections(&["model", "crops"]))
            .map_err(|e| TrainError::invalid(e.path, e.message))?;
        let mut file = file;
        let dir = path.parent().unwrap_or(Path::new("."));
        file.init = file.init.map(|p| dir.join(p));
        let model_path = dir.join(&file.model);
        let mut model = MaterialModelConfig::load_toml_with(&model_path, &overrides.section("model"))
            .map_err(|e| TrainError::invalid(&model_path, e.to_string()))?;
        let crops_path = dir.join(&file.crops);
        let mut crops = CropConfig::load_with(&crops_path, &overrides.section("crops"))?;
        crops.loader.batch_size = file.batch_size;
        crops.loader.num_workers = file.num_workers;
        crops.loader.shuffle_seed = file.seed;
        crops.loader.augment_seed = file.seed.wrapping_add(1);
        if let Some(arch) = file.arch {
            model.arch = arch;
        }
        model.input = input_spec(&crops);
        model.validate().map_err(|e| TrainError::invalid(&model_path, e.to_string()))?;
        let config = TrainConfig { path: path.to_path_buf(), file, model, crops };
        config.validate()?;
        Ok(config)
    }

    fn validate(&self) -> Result<()> {
        let f = &self.file;
        let bad = |m: String| Err(TrainError::invalid(&self.path, m));
        if f.epochs == 0 {
            return bad("epochs must be at least 1".into());
        }
        if f.batch_size == 0 {
            return bad("batch_size must be at least 1".into());
        }
        if f.max_steps_per_epoch == Some(0) {
            return bad("max_steps_per_epoch must be at least 1 (leave it out for whole epochs)".into());
        }
        if f.data.max_per_class == Some(0) {
            return bad("data.max_per_class must be at least 1 (leave it out for every sample)".into());
        }
        if !(f.data.validation_fraction > 0.0 && f.data.validation_fraction < 1.0) {
            return bad(format!(
                "data.validation_fraction must be in (0, 1), got {}",
                f.data.validation_fraction
            ));
        }
        if f.optimizer.learning_rate.is_nan()
            || f.optimizer.learning_rate <= 0.0
            || f.optimizer.weight_decay < 0.0
        {
            return bad("optimizer.learning_rate must be > 0 and weight_decay >= 0".into());
        }
        if f.aux_weight.is_nan() || f.aux_weight < 0.0 {
            return bad(format!("aux_weight must be >= 0, got {}", f.aux_weight));
        }
        if let Some(s) = &f.lr_schedule
            && !(0.0..=1.0).contains(&s.final_factor)
        {
            return bad(format!("lr_schedule.final_factor must be in [0, 1], got {}", s.final_factor));
        }
        if let Some(e) = &f.early_stopping {
            e.validate().map_err(|m| TrainError::invalid(&self.path, m))?;
        }
        if f.checkpoints_kept == 0 {
            return bad("checkpoints_kept must be at least 1".into());
        }
        if !matches!(f.data.format.as_str(), "washington" | "minc" | "fmd") {
            return bad(format!("data.format must be washington, minc or fmd, got `{}`", f.data.format));
        }
        let taxonomy: Vec<&str> = matmap_data::Material::CLASSES.iter().map(|m| m.name()).collect();
        let classes: Vec<&str> = self.model.classes.iter().map(String::as_str).collect();
        if classes != taxonomy {
            return bad(format!(
                "the model's classes must be the taxonomy's {} materials in order ({}), got {:?}",
                taxonomy.len(),
                taxonomy.join(", "),
                classes
            ));
        }
        Ok(())
    }
}

/// The model's input spec as the crop pipeline produces it: encodings are already in [0, 1],
/// so no further depth normalisation (mean 0, std 1).
pub fn input_spec(crops: &CropConfig) -> matmap_model::material::InputSpec {
    let name = serde_json::to_value(&crops.depth)
        .ok()
        .and_then(|v| v.get("encoding").and_then(|e| e.as_str()).map(str::to_string))
        .unwrap_or_else(|| "unknown".into());
    matmap_model::material::InputSpec {
        crop_size: crops.crop_size,
        rgb_mean: crops.rgb.mean.map(f64::from),
        rgb_std: crops.rgb.std.map(f64::from),
        depth_encoding: name,
        depth_channels: crops.depth.channels(),
        depth_mean: 0.0,
        depth_std: 1.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config_file(schedule: &str) -> TrainConfigFile {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/train/cafn-tiny.toml");
        let text = std::fs::read_to_string(root).unwrap() + schedule;
        toml::from_str(&text).unwrap()
    }

    #[test]
    fn lr_schedules_decay_to_the_final_factor() {
        let constant = config_file("");
        assert_eq!(constant.lr_schedule, None);
        let mut s = lr_scheduler(&constant, 10).unwrap();
        assert_eq!(s.step().base(), 2e-3);
        for (decay, mid) in [("cosine", 0.5 * (2e-3 + 2e-5)), ("linear", 2e-3 - 5.0 * (2e-3 - 2e-5) / 10.0)] {
            let f = config_file(&format!("\n[lr_schedule]\ndecay = \"{decay}\"\nfinal_factor = 0.01\n"));
            let mut s = lr_scheduler(&f, 10).unwrap();
            let lrs: Vec<f64> = (0..11).map(|_| s.step().base()).collect();
            assert!((lrs[0] - 2e-3).abs() < 1e-12, "{decay}: {lrs:?}");
            assert!((lrs[5] - mid).abs() < 1e-9, "{decay}: {lrs:?}");
            assert!((lrs[10] - 2e-5).abs() < 1e-9, "{decay}: {lrs:?}");
            assert!(lrs.windows(2).all(|w| w[1] <= w[0] + 1e-15), "{decay}: {lrs:?}");
        }
    }
}
