//! The material classifier as the rest of matmap sees it: one config selects CAFN or a
//! baseline (paper Table II), one forward returns logits + auxiliary logits so training treats
//! them alike, and inference applies the `other` rule (paper §IV-A: top softmax probability
//! below 0.5 → `other`). The class list is data in the config: `matmap-data` (the taxonomy's
//! home) is not a dependency of this crate.

use matmap_data::config_file::{self, Overrides};
use std::path::Path;

use burn::config::Config;
use burn::module::Module;
use burn::tensor::activation::softmax;
use burn::tensor::{Device, Tensor};
use serde::{Deserialize, Serialize};

use crate::baselines::{LateFusion, LateFusionScores, SingleBranch};
use crate::cafn::{CaFusionConfig, Cafn, CafnConfig};
use crate::error::{ModelError, Result};
use crate::resnet::ResNetConfig;

/// Which network: the paper's CAFN or one of its Table II baselines.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Architecture {
    Cafn,
    RgbOnly,
    DepthOnly,
    LateFusion,
    /// Late fusion of predictions (the class probabilities of two single-modality networks
    /// averaged): the late-fusion reference of the paper's Table II.
    LateFusionScores,
}

impl Architecture {
    /// Every architecture, in the column order of the paper's Table II (the two readings of late
    /// fusion side by side, CA fusion last).
    pub const ALL: [Architecture; 5] = [
        Architecture::RgbOnly,
        Architecture::DepthOnly,
        Architecture::LateFusion,
        Architecture::LateFusionScores,
        Architecture::Cafn,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Architecture::Cafn => "cafn",
            Architecture::RgbOnly => "rgb_only",
            Architecture::DepthOnly => "depth_only",
            Architecture::LateFusion => "late_fusion",
            Architecture::LateFusionScores => "late_fusion_scores",
        }
    }

    pub fn uses_rgb(self) -> bool {
        !matches!(self, Architecture::DepthOnly)
    }

    pub fn uses_depth(self) -> bool {
        !matches!(self, Architecture::RgbOnly)
    }
}

/// The `other` rule: predictions whose top probability is below `threshold` become `label`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OtherRule {
    pub label: String,
    pub threshold: f64,
}

/// How crops are turned into input tensors; stored in checkpoints so that inference needs
/// nothing else.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InputSpec {
    /// Square crop side in pixels.
    pub crop_size: usize,
    /// Per-channel mean and std of RGB in [0, 1] (ImageNet's for torchvision weights).
    pub rgb_mean: [f64; 3],
    pub rgb_std: [f64; 3],
    /// Name of the depth encoding (interpreted by the data crate), e.g. `metres` (1 channel).
    pub depth_encoding: String,
    /// Channels of the encoded depth image: 1, or 3 for colourised encodings.
    pub depth_channels: usize,
    /// Normalisation applied to every depth channel after encoding.
    pub depth_mean: f64,
    pub depth_std: f64,
}

#[derive(Config, Debug, PartialEq)]
pub struct MaterialModelConfig {
    pub arch: Architecture,
    /// The RGB branch; the depth branch is the same network with `input.depth_channels` inputs.
    pub backbone: ResNetConfig,
    /// Gates and cascade (used by `cafn` only).
    pub fusion: CaFusionConfig,
    /// The materials the heads predict, in taxonomy order (without `other`).
    pub classes: Vec<String>,
    pub other: OtherRule,
    pub input: InputSpec,
}

impl MaterialModelConfig {
    /// Reads a TOML model config (`configs/model/*.toml`).
    pub fn load_toml(path: &Path) -> Result<Self> {
        Self::load_toml_with(path, &Overrides::default())
    }

    /// [`MaterialModelConfig::load_toml`] with its `extends` chain and `--set` overrides.
    pub fn load_toml_with(path: &Path, overrides: &Overrides) -> Result<Self> {
        let config: Self =
            config_file::load(path, overrides).map_err(|e| ModelError::parse(e.path, e.message))?;
        config.validate().map_err(|e| ModelError::parse(path, e.to_string()))?;
        Ok(config)
    }

    pub fn validate(&self) -> Result<()> {
        self.backbone.validate()?;
        let bad = |m: String| Err(ModelError::Config(m));
        if self.classes.len() < 2 {
            return bad(format!("need at least 2 classes, got {}", self.classes.len()));
        }
        if self.classes.iter().any(|c| c == &self.other.label) {
            return bad(format!("`{}` is the other label and cannot be a predicted class", self.other.label));
        }
        if !(0.0..=1.0).contains(&self.other.threshold) {
            return bad(format!("other.threshold must be in [0, 1], got {}", self.other.threshold));
        }
        if self.backbone.in_channels != 3 {
            return bad(format!(
                "backbone.in_channels is the RGB branch and must be 3, got {}",
                self.backbone.in_channels
            ));
        }
        if !matches!(self.input.depth_channels, 1 | 3) {
            return bad(format!("input.depth_channels must be 1 or 3, got {}", self.input.depth_channels));
        }
        if self.input.crop_size < 32 {
            return bad(format!("input.crop_size must be at least 32, got {}", self.input.crop_size));
        }
        if self.input.rgb_std.iter().chain([&self.input.depth_std]).any(|s| s.is_nan() || *s <= 0.0) {
            return bad("input standard deviations must be positive".into());
        }
        if self.fusion.kernel_size.is_multiple_of(2) {
            return bad(format!("fusion.kernel_size must be odd, got {}", self.fusion.kernel_size));
        }
        Ok(())
    }

    /// The depth branch's backbone config.
    pub fn depth_backbone(&self) -> ResNetConfig {
        self.backbone.clone().with_in_channels(self.input.depth_channels)
    }

    /// Builds the network (fresh weights). Fails on an invalid config.
    pub fn init(&self, device: &Device) -> Result<MaterialModel> {
        self.validate()?;
        let n = self.classes.len();
        Ok(match self.arch {
            Architecture::Cafn => MaterialModel::Cafn(
                CafnConfig::new(self.backbone.clone(), self.depth_backbone(), self.fusion.clone(), n)
                    .init(device),
            ),
            Architecture::RgbOnly => MaterialModel::RgbOnly(SingleBranch::new(&self.backbone, n, device)),
            Architecture::DepthOnly => {
                MaterialModel::DepthOnly(SingleBranch::new(&self.depth_backbone(), n, device))
            }
            Architecture::LateFusion => {
                MaterialModel::LateFusion(LateFusion::new(&self.backbone, &self.depth_backbone(), n, device))
            }
            Architecture::LateFusionScores => MaterialModel::LateFusionScores(LateFusionScores::new(
                &self.backbone,
                &self.depth_backbone(),
                n,
                device,
            )),
        })
    }
}

/// The four architectures behind one forward.
#[derive(Module, Debug)]
#[allow(clippy::large_enum_variant)]
pub enum MaterialModel {
    Cafn(Cafn),
    RgbOnly(SingleBranch),
    DepthOnly(SingleBranch),
    LateFusion(LateFusion),
    LateFusionScores(LateFusionScores),
}

/// Logits `[N, classes]` and the deep-supervision logits (CAFN levels 1…4; empty for baselines).
#[derive(Debug, Clone)]
pub struct MaterialOutput {
    pub logits: Tensor<2>,
    pub aux_logits: Vec<Tensor<2>>,
}

/// One crop's decision.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Prediction {
    /// Index into `classes`, or `classes.len()` for `other`.
    pub index: usize,
    pub label: String,
    /// Top softmax probability.
    pub confidence: f32,
    /// Softmax over `classes`.
    pub probabilities: Vec<f32>,
    /// The network's logits over `classes` (empty where only probabilities were given).
    pub logits: Vec<f32>,
}

impl MaterialModel {
    pub fn architecture(&self) -> Architecture {
        match self {
            MaterialModel::Cafn(_) => Architecture::Cafn,
            MaterialModel::RgbOnly(_) => Architecture::RgbOnly,
            MaterialModel::DepthOnly(_) => Architecture::DepthOnly,
            MaterialModel::LateFusion(_) => Architecture::LateFusion,
            MaterialModel::LateFusionScores(_) => Architecture::LateFusionScores,
        }
    }

    /// The model with every BatchNorm folded into the convolution before it: the eval-mode
    /// output up to rounding, faster on flex. Inference only — it cannot be trained further,
    /// and [`crate::checkpoint::save`] refuses it (see [`crate::resnet::fuse`]).
    pub fn fuse_for_inference(self) -> Self {
        match self {
            MaterialModel::Cafn(m) => MaterialModel::Cafn(m.fuse_for_inference()),
            MaterialModel::RgbOnly(m) => MaterialModel::RgbOnly(m.fuse_for_inference()),
            MaterialModel::DepthOnly(m) => MaterialModel::DepthOnly(m.fuse_for_inference()),
            MaterialModel::LateFusion(m) => MaterialModel::LateFusion(m.fuse_for_inference()),
            MaterialModel::LateFusionScores(m) => MaterialModel::LateFusionScores(m.fuse_for_inference()),
        }
    }

    /// Whether [`Self::fuse_for_inference`] has been applied.
    pub fn is_fused(&self) -> bool {
        match self {
            MaterialModel::Cafn(m) => m.rgb.is_fused(),
            MaterialModel::RgbOnly(m) | MaterialModel::DepthOnly(m) => m.backbone.is_fused(),
            MaterialModel::LateFusion(m) => m.rgb.is_fused(),
            MaterialModel::LateFusionScores(m) => m.rgb.backbone.is_fused(),
        }
    }

    /// `rgb`: `[N, 3, S, S]`, `depth`: `[N, depth_channels, S, S]`, both normalised; a
    /// single-modality model ignores the other input.
    pub fn forward(&self, rgb: Tensor<4>, depth: Tensor<4>) -> MaterialOutput {
        match self {
            MaterialModel::Cafn(m) => {
                let out = m.forward(rgb, depth);
                MaterialOutput { logits: out.logits, aux_logits: out.aux_logits }
            }
            MaterialModel::RgbOnly(m) => MaterialOutput { logits: m.forward(rgb), aux_logits: Vec::new() },
            MaterialModel::DepthOnly(m) => {
                MaterialOutput { logits: m.forward(depth), aux_logits: Vec::new() }
            }
            MaterialModel::LateFusion(m) => {
                MaterialOutput { logits: m.forward(rgb, depth), aux_logits: Vec::new() }
            }
            MaterialModel::LateFusionScores(m) => {
                let (logits, streams) = m.forward(rgb, depth);
                MaterialOutput { logits, aux_logits: streams.into() }
            }
        }
    }

    /// Whether the network reads its depth input (every architecture but `rgb_only`).
    pub fn uses_depth(&self) -> bool {
        !matches!(self, MaterialModel::RgbOnly(_))
    }

    /// Softmax decisions with the `other` rule over `classes`, one per batch item: the one
    /// inference path of the material classifier (`matmap predict`, the mapper's MCN stage).
    pub fn predict(
        &self,
        rgb: Tensor<4>,
        depth: Tensor<4>,
        classes: &[String],
        other: &OtherRule,
    ) -> Result<Vec<Prediction>> {
        let logits = self.forward(rgb, depth).logits;
        let probs = softmax(logits.clone(), 1);
        let [n, k] = probs.dims();
        let read = |t: Tensor<2>| {
            t.into_data()
                .convert::<f32>()
                .try_into_vec::<f32>()
                .map_err(|e| ModelError::Config(format!("cannot read the classifier output: {e:?}")))
        };
        let (logits, probs) = (read(logits)?, read(probs)?);
        Ok((0..n)
            .map(|i| {
                let mut p = decide(&probs[i * k..(i + 1) * k], classes, other);
                p.logits = logits[i * k..(i + 1) * k].to_vec();
                p
            })
            .collect())
    }
}

/// The `other` rule on one probability vector (paper §IV-A).
pub fn decide(probabilities: &[f32], classes: &[String], other: &OtherRule) -> Prediction {
    let (best, &p) = probabilities.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).unwrap_or((0, &0.0));
    let (index, label) = match classes.get(best) {
        Some(name) if !probabilities.is_empty() && (p as f64) >= other.threshold => (best, name.clone()),
        _ => (classes.len(), other.label.clone()),
    };
    Prediction { index, label, confidence: p, probabilities: probabilities.to_vec(), logits: Vec::new() }
}
