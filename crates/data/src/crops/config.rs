//! Crop preprocessing configuration: data loaded from `configs/crops.toml`, not constants in code.
//!
//! The paper (§III-B, §IV-A) feeds the CAFN an RGB crop and its depth crop but says nothing about
//! their size, depth encoding, normalisation or augmentation. Every one of those choices is an
//! interpretation and is therefore a named option here, with the default documented.

use crate::config_file::{self, Overrides};
use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{DataError, Result};

/// Everything that turns a [`MaterialSample`](crate::sample::MaterialSample) into network input.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CropConfig {
    /// Side of the square network input in pixels. 224 (the ImageNet size of the ResNet
    /// backbones) is our default; the paper does not state one.
    pub crop_size: usize,
    /// How a crop of arbitrary aspect ratio becomes `crop_size`².
    pub resize: ResizeMethod,
    /// Zero the background (mask = 0) in every input channel, when the sample has a mask. A mask
    /// without any object pixel is ignored (the crop is used whole) rather than blanking the input.
    pub apply_mask: bool,
    pub rgb: RgbNormalization,
    pub depth: DepthEncoding,
    /// Intrinsics used for normals and HHA when a dataset does not give its own.
    pub intrinsics: DefaultIntrinsics,
    /// Per-dataset file conventions, keyed by [`MaterialDataset::format`](crate::sample::MaterialDataset).
    pub datasets: BTreeMap<String, DatasetIo>,
    /// Train-time augmentation (ignored for evaluation datasets).
    pub augment: AugmentConfig,
    pub loader: LoaderConfig,
}

/// Resize policy (our choice; the paper does not say).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ResizeMethod {
    /// Scale the longer side to `crop_size`, keep the aspect ratio, centre it and pad; padding is
    /// zero in every input channel (the RGB mean after normalisation, invalid depth).
    Pad,
    /// Scale each axis independently to `crop_size` (distorts the aspect ratio).
    Stretch,
}

/// Per-channel RGB normalisation `(c / 255 − mean) / std`; ImageNet statistics by default,
/// matching ImageNet-pretrained backbones.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RgbNormalization {
    pub mean: [f32; 3],
    pub std: [f32; 3],
}

/// How metric depth (metres, 0 = invalid) becomes the depth branch's input. Invalid pixels are 0
/// in every channel of every encoding.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "encoding", rename_all = "snake_case", deny_unknown_fields)]
pub enum DepthEncoding {
    /// One channel: `z / max_range_m`, clamped to [0, 1].
    RawMetric {
        #[serde(default = "default_max_range")]
        max_range_m: f32,
    },
    /// One channel: `(z − z_min) / (z_max − z_min)` over the crop's valid pixels (0.5 when the crop
    /// is flat), so the network sees shape rather than distance.
    MinMax,
    /// Three channels: the unit surface normal from the back-projected depth gradients, facing the
    /// camera, mapped from [−1, 1] to [0, 1].
    Normals,
    /// Three channels in the spirit of Gupta et al. (ECCV 2014) HHA: horizontal disparity
    /// `min_depth_m / z`, height above the crop's lowest point divided by `height_range_m`, and the
    /// angle between the normal and "up" divided by π, all clamped to [0, 1]. Approximation: gravity
    /// is taken to be the camera's +y axis (an upright, level camera) instead of being estimated
    /// from the scene as Gupta et al. do.
    Hha {
        #[serde(default = "default_min_depth")]
        min_depth_m: f32,
        #[serde(default = "default_height_range")]
        height_range_m: f32,
    },
}

impl DepthEncoding {
    /// Channels of the encoded depth tensor.
    pub fn channels(&self) -> usize {
        match self {
            DepthEncoding::RawMetric { .. } | DepthEncoding::MinMax => 1,
            DepthEncoding::Normals | DepthEncoding::Hha { .. } => 3,
        }
    }
}

/// Intrinsics for datasets that publish none: focal length in pixels of the original crop,
/// principal point at the crop centre.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DefaultIntrinsics {
    pub focal_px: f32,
}

/// How one dataset stores its files.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DatasetIo {
    /// Units of the 16-bit depth PNGs per metre (Washington: 1000 = millimetres; TUM: 5000).
    /// Required when the dataset has depth: a wrong scale silently rescales every crop.
    pub depth_units_per_metre: Option<f32>,
    /// Mask pixels above this value are foreground (0 for binary PNG masks, ~127 for JPEG masks).
    pub mask_threshold: u8,
    /// Focal length in pixels of the full frame the crops came from.
    pub focal_px: Option<f32>,
    /// Principal point `[cx, cy]` of the full frame (0-based pixels). With the sample's `loc`
    /// (1-based top-left of the crop, Washington `loc.txt`) it gives the crop's principal point.
    pub principal_point: Option<[f32; 2]>,
}

/// Train-time augmentation. Each item's random draws depend only on (seed, epoch, sample index),
/// so a run is reproducible whatever the number of loader threads.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AugmentConfig {
    pub enabled: bool,
    /// Probability of a horizontal flip (RGB, depth and mask together).
    pub flip_prob: f32,
    /// Brightness factor drawn from [1 − b, 1 + b].
    pub brightness: f32,
    /// Contrast factor drawn from [1 − c, 1 + c] (blend with the crop's mean grey).
    pub contrast: f32,
    /// Saturation factor drawn from [1 − s, 1 + s] (blend with each pixel's grey).
    pub saturation: f32,
    /// Multiplier of the axial Kinect noise σ(z) = 0.0012 + 0.0019 (z − 0.4)² m
    /// (Nguyen, Izadi, Lovell 2012, without the angle term); 0 disables it.
    pub depth_noise_scale: f32,
    /// Probability that an item gets depth dropout patches (set to invalid).
    pub dropout_prob: f32,
    /// At most this many patches per item (at least one when dropout happens).
    pub dropout_max_patches: usize,
    /// Patch side as a fraction of the crop side, drawn from [min, max].
    pub dropout_min_frac: f32,
    pub dropout_max_frac: f32,
    /// Crop jitter: before resizing, the crop is cut to a random window whose width and height
    /// are each drawn from [1 − j, 1] of the crop's, at a random position, as a detector's box
    /// is loose or tight around the object at run time. 0 (default) keeps the whole crop.
    pub crop_jitter: f32,
    /// Probability that an item's RGB is blurred (motion and defocus of a hand-held camera), with a
    /// Gaussian of σ drawn from [0.5, `blur_sigma_max`] input pixels. 0 (default) never blurs.
    pub blur_prob: f32,
    pub blur_sigma_max: f32,
}

/// Data-loader settings (Burn's `DataLoaderBuilder`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LoaderConfig {
    pub batch_size: usize,
    /// Background loading threads (0 = load on the calling thread).
    pub num_workers: usize,
    /// Seed of the per-epoch shuffle of training data.
    pub shuffle_seed: u64,
    /// Seed of the augmentation draws.
    pub augment_seed: u64,
}

fn default_max_range() -> f32 {
    4.0
}
fn default_min_depth() -> f32 {
    0.4
}
fn default_height_range() -> f32 {
    1.0
}

impl Default for CropConfig {
    fn default() -> Self {
        CropConfig {
            crop_size: 224,
            resize: ResizeMethod::Pad,
            apply_mask: true,
            rgb: RgbNormalization::default(),
            depth: DepthEncoding::Hha {
                min_depth_m: default_min_depth(),
                height_range_m: default_height_range(),
            },
            intrinsics: DefaultIntrinsics::default(),
            datasets: BTreeMap::new(),
            augment: AugmentConfig::default(),
            loader: LoaderConfig::default(),
        }
    }
}

impl Default for RgbNormalization {
    fn default() -> Self {
        RgbNormalization { mean: [0.485, 0.456, 0.406], std: [0.229, 0.224, 0.225] }
    }
}

impl Default for DefaultIntrinsics {
    /// 570.3 px: the Kinect v1 focal length Washington RGB-D publishes.
    fn default() -> Self {
        DefaultIntrinsics { focal_px: 570.3 }
    }
}

impl Default for AugmentConfig {
    fn default() -> Self {
        AugmentConfig {
            enabled: true,
            flip_prob: 0.5,
            brightness: 0.2,
            contrast: 0.2,
            saturation: 0.2,
            depth_noise_scale: 1.0,
            dropout_prob: 0.3,
            dropout_max_patches: 3,
            dropout_min_frac: 0.05,
            dropout_max_frac: 0.25,
            crop_jitter: 0.0,
            blur_prob: 0.0,
            blur_sigma_max: 1.5,
        }
    }
}

impl Default for LoaderConfig {
    fn default() -> Self {
        LoaderConfig { batch_size: 16, num_workers: 2, shuffle_seed: 42, augment_seed: 7 }
    }
}

impl CropConfig {
    /// Parses and validates a TOML config; `origin` names the file in errors.
    pub fn from_toml_str(text: &str, origin: &Path) -> Result<Self> {
        let cfg: CropConfig = toml::from_str(text).map_err(|e| DataError::parse(origin, e.to_string()))?;
        cfg.validate(origin)?;
        Ok(cfg)
    }

    pub fn load(path: &Path) -> Result<Self> {
        Self::load_with(path, &Overrides::default())
    }

    /// [`CropConfig::load`] with its `extends` chain and `--set` overrides.
    pub fn load_with(path: &Path, overrides: &Overrides) -> Result<Self> {
        let cfg: CropConfig = config_file::load(path, overrides)?;
        cfg.validate(path)?;
        Ok(cfg)
    }

    /// The crop config a material checkpoint was trained with: the `crops` entry of the
    /// `training` object in its `model.json` (written by `matmap train`). Inference (`matmap
    /// predict`, `matmap detect`, the mapper's MCN stage) prepares crops with exactly this config,
    /// so the classifier sees what it was trained on. `meta_path` names `model.json` in errors.
    pub fn from_checkpoint_training(training: &serde_json::Value, meta_path: &Path) -> Result<Self> {
        let value = training
            .get("crops")
            .ok_or_else(|| DataError::parse(meta_path, "no training.crops: not written by matmap train"))?;
        let cfg: CropConfig = serde_json::from_value(value.clone())
            .map_err(|e| DataError::parse(meta_path, format!("training.crops: {e}")))?;
        cfg.validate(meta_path)?;
        Ok(cfg)
    }

    /// The conventions of dataset `format` (defaults when the config has no table for it).
    pub fn dataset_io(&self, format: &str) -> DatasetIo {
        self.datasets.get(format).cloned().unwrap_or_default()
    }

    /// Rejects values that would give NaNs or empty tensors later.
    pub fn validate(&self, origin: &Path) -> Result<()> {
        let bad = |m: String| Err(DataError::parse(origin, m));
        if !(8..=4096).contains(&self.crop_size) {
            return bad(format!("crop_size must be in 8..=4096, got {}", self.crop_size));
        }
        if self.rgb.std.iter().any(|s| !s.is_finite() || *s <= 0.0)
            || self.rgb.mean.iter().any(|m| !m.is_finite())
        {
            return bad(format!("rgb.std must be positive and rgb.mean finite, got {:?}", self.rgb));
        }
        let positive = |v: f32| v.is_finite() && v > 0.0;
        match &self.depth {
            DepthEncoding::RawMetric { max_range_m } if !positive(*max_range_m) => {
                return bad(format!("depth.max_range_m must be positive, got {max_range_m}"));
            }
            DepthEncoding::Hha { min_depth_m, height_range_m }
                if !positive(*min_depth_m) || !positive(*height_range_m) =>
            {
                return bad(format!(
                    "depth.min_depth_m and depth.height_range_m must be positive, got {min_depth_m}, {height_range_m}"
                ));
            }
            _ => {}
        }
        if !positive(self.intrinsics.focal_px) {
            return bad(format!("intrinsics.focal_px must be positive, got {}", self.intrinsics.focal_px));
        }
        for (name, io) in &self.datasets {
            if io.depth_units_per_metre.is_some_and(|s| !positive(s))
                || io.focal_px.is_some_and(|f| !positive(f))
            {
                return bad(format!("datasets.{name}: depth_units_per_metre and focal_px must be positive"));
            }
        }
        let a = &self.augment;
        let prob = |p: f32| (0.0..=1.0).contains(&p);
        let frac = |f: f32| (0.0..1.0).contains(&f);
        if !prob(a.flip_prob) || !prob(a.dropout_prob) {
            return bad("augment.flip_prob and augment.dropout_prob must be in [0, 1]".into());
        }
        if !frac(a.brightness) || !frac(a.contrast) || !frac(a.saturation) {
            return bad("augment.brightness/contrast/saturation must be in [0, 1)".into());
        }
        if !(a.depth_noise_scale.is_finite() && a.depth_noise_scale >= 0.0) {
            return bad("augment.depth_noise_scale must be >= 0".into());
        }
        if !(a.dropout_min_frac > 0.0
            && a.dropout_min_frac <= a.dropout_max_frac
            && a.dropout_max_frac <= 1.0)
        {
            return bad("augment: need 0 < dropout_min_frac <= dropout_max_frac <= 1".into());
        }
        if !(0.0..=1.0).contains(&a.blur_prob) {
            return bad(format!("augment.blur_prob must be in [0, 1], got {}", a.blur_prob));
        }
        if !(0.5..=8.0).contains(&a.blur_sigma_max) {
            return bad(format!(
                "augment.blur_sigma_max must be in [0.5, 8] pixels, got {}",
                a.blur_sigma_max
            ));
        }
        if !(0.0..=0.9).contains(&a.crop_jitter) {
            return bad(format!("augment.crop_jitter must be in [0, 0.9], got {}", a.crop_jitter));
        }
        if a.dropout_prob > 0.0 && a.dropout_max_patches == 0 {
            return bad("augment.dropout_max_patches must be >= 1 when dropout_prob > 0".into());
        }
        if self.loader.batch_size == 0 {
            return bad("loader.batch_size must be >= 1".into());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_config_parses_and_matches_the_documented_defaults() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/crops.toml");
        let cfg = CropConfig::load(&path).unwrap();
        assert_eq!(cfg.crop_size, 224);
        assert_eq!(cfg.rgb, RgbNormalization::default());
        assert_eq!(cfg.dataset_io("washington").depth_units_per_metre, Some(1000.0));
        assert_eq!(cfg.dataset_io("minc").depth_units_per_metre, None);
        assert_eq!(cfg.depth.channels(), 3);
    }

    #[test]
    fn checkpoint_training_crops_round_trip_and_errors_name_the_file() {
        let p = Path::new("ckpt/model.json");
        let cfg = CropConfig::from_toml_str("crop_size = 48\n[depth]\nencoding = \"normals\"\n", p).unwrap();
        let training = serde_json::json!({ "epochs": 3, "crops": cfg });
        assert_eq!(CropConfig::from_checkpoint_training(&training, p).unwrap(), cfg);
        let err = CropConfig::from_checkpoint_training(&serde_json::json!({}), p).unwrap_err().to_string();
        assert!(err.contains("ckpt/model.json") && err.contains("training.crops"), "{err}");
        let bad = serde_json::json!({ "crops": { "crop_size": 0 } });
        let err = CropConfig::from_checkpoint_training(&bad, p).unwrap_err().to_string();
        assert!(err.contains("ckpt/model.json") && err.contains("crop_size"), "{err}");
    }

    #[test]
    fn encodings_parse_from_toml_and_bad_values_name_the_file() {
        let p = Path::new("x.toml");
        let c =
            CropConfig::from_toml_str("[depth]\nencoding = \"raw_metric\"\nmax_range_m = 6.0\n", p).unwrap();
        assert_eq!(c.depth, DepthEncoding::RawMetric { max_range_m: 6.0 });
        assert_eq!(c.depth.channels(), 1);
        let c = CropConfig::from_toml_str("[depth]\nencoding = \"min_max\"\n", p).unwrap();
        assert_eq!(c.depth, DepthEncoding::MinMax);
        let err = CropConfig::from_toml_str("[depth]\nencoding = \"sonar\"\n", p).unwrap_err().to_string();
        assert!(err.contains("x.toml") && err.contains("sonar"), "{err}");
        let err = CropConfig::from_toml_str("crop_size = 0\n", p).unwrap_err().to_string();
        assert!(err.contains("x.toml") && err.contains("crop_size"), "{err}");
        let err = CropConfig::from_toml_str("[rgb]\nstd = [0.2, 0.0, 0.2]\n", p).unwrap_err().to_string();
        assert!(err.contains("rgb.std"), "{err}");
        let err = CropConfig::from_toml_str("crop_sise = 64\n", p).unwrap_err().to_string();
        assert!(err.contains("crop_sise"), "{err}");
    }
}
