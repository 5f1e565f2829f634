//! The Complementarity-aware Fusion Network (paper §III-B): two symmetric ResNet backbones for
//! RGB and depth, five cascaded [`CaFusionGate`]s over their stage outputs F¹…F⁵, level-wise
//! supervision heads and a final head over the materials.

use burn::config::Config;
use burn::module::Module;
use burn::tensor::{Device, Tensor};
use serde::{Deserialize, Serialize};

use super::cascade::{Cascade, CrossModalResidual};
use super::gate::{CaFusionGate, CaFusionGateConfig, FusionOutput, GateOutput};
use crate::head::ClassifierHead;
use crate::resnet::{ResNet, ResNetConfig};

/// What `f = I ⊙ F` (paper §III-B) means at a level whose features are not image-sized.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GateInput {
    /// Default: `fⁱ = Fⁱ`. "CNN feature maps obtained by element-wise multiplication with their
    /// unimodal features" is read as: fⁱ is the backbone's feature map of image I at level i.
    Features,
    /// Literal reading: `fⁱ = Īⁱ ⊙ Fⁱ`, with Īⁱ the input image area-resized to Hᵢ×Wᵢ and averaged
    /// over its channels, broadcast over the Cᵢ feature channels.
    ImageMask,
}

/// The fusion part of a CAFN (gates, cascade, heads); the backbones come from the model config.
#[derive(Config, Debug, PartialEq)]
pub struct CaFusionConfig {
    #[config(default = "GateInput::Features")]
    pub gate_input: GateInput,
    #[config(default = "FusionOutput::Complementary")]
    pub output: FusionOutput,
    #[config(default = "Cascade::Residual")]
    pub cascade: Cascade,
    #[config(default = 3)]
    pub kernel_size: usize,
    #[config(default = 1e-6)]
    pub epsilon: f64,
}

#[derive(Config, Debug)]
pub struct CafnConfig {
    pub rgb: ResNetConfig,
    pub depth: ResNetConfig,
    pub fusion: CaFusionConfig,
    pub classes: usize,
}

impl CafnConfig {
    pub fn init(&self, device: &Device) -> Cafn {
        let channels = self.rgb.level_channels();
        let gates = channels
            .iter()
            .map(|&c| {
                CaFusionGateConfig::new(c)
                    .with_kernel_size(self.fusion.kernel_size)
                    .with_epsilon(self.fusion.epsilon)
                    .with_output(self.fusion.output)
                    .init(device)
            })
            .collect();
        let residuals = match self.fusion.cascade {
            Cascade::Residual => {
                channels.windows(2).map(|w| CrossModalResidual::new(w[0], w[1], device)).collect()
            }
            Cascade::Independent => Vec::new(),
        };
        Cafn {
            rgb: self.rgb.init(device),
            depth: self.depth.init(device),
            gates,
            residuals,
            aux_heads: channels[..4].iter().map(|&c| ClassifierHead::new(c, self.classes, device)).collect(),
            head: ClassifierHead::new(channels[4], self.classes, device),
            gate_input: self.fusion.gate_input,
        }
    }
}

#[derive(Module, Debug)]
pub struct Cafn {
    pub rgb: ResNet,
    pub depth: ResNet,
    /// One gate per level i = 1…5.
    pub gates: Vec<CaFusionGate>,
    /// P₂…P₅ of the residual cascade (empty for [`Cascade::Independent`]).
    pub residuals: Vec<CrossModalResidual>,
    /// Deep-supervision heads on the fused maps of levels 1…4.
    pub aux_heads: Vec<ClassifierHead>,
    /// Final head on the level-5 fused map.
    pub head: ClassifierHead,
    #[module(skip)]
    pub gate_input: GateInput,
}

/// Everything a CAFN forward pass produces.
#[derive(Debug, Clone)]
pub struct CafnOutput {
    pub logits: Tensor<2>,
    /// Logits of the level-wise heads, levels 1…4.
    pub aux_logits: Vec<Tensor<2>>,
    /// Each level's gate intermediates; `fused` is the level's output after the cascade.
    pub levels: Vec<GateOutput>,
}

fn image_mask(image: &Tensor<4>, features: Tensor<4>) -> Tensor<4> {
    let [_, _, h, w] = features.dims();
    let mask = super::cascade::pool_to(image.clone(), [h, w]).mean_dim(1);
    features * mask
}

impl Cafn {
    /// Both backbones and the cascade projections with BatchNorm folded into their
    /// convolutions, for inference (see [`crate::resnet::fuse`]); the gates have no BatchNorm.
    pub fn fuse_for_inference(self) -> Self {
        Cafn {
            rgb: self.rgb.fuse_for_inference(),
            depth: self.depth.fuse_for_inference(),
            residuals: self.residuals.into_iter().map(CrossModalResidual::fuse_for_inference).collect(),
            ..self
        }
    }

    /// `rgb`: `[N, 3, S, S]`, `depth`: `[N, C_depth, S, S]`.
    pub fn forward(&self, rgb: Tensor<4>, depth: Tensor<4>) -> CafnOutput {
        let f_rgb = self.rgb.features(rgb.clone()).levels;
        let f_depth = self.depth.features(depth.clone()).levels;
        let mut levels: Vec<GateOutput> = Vec::with_capacity(5);
        for (i, (fr, fd)) in f_rgb.into_iter().zip(f_depth).enumerate() {
            let (fr, fd) = match self.gate_input {
                GateInput::Features => (fr, fd),
                GateInput::ImageMask => (image_mask(&rgb, fr), image_mask(&depth, fd)),
            };
            let mut out = self.gates[i].forward(fr, fd);
            if let (Some(prev), Some(res)) =
                (levels.last(), i.checked_sub(1).and_then(|j| self.residuals.get(j)))
            {
                let [_, _, h, w] = out.fused.dims();
                out.fused = out.fused + res.forward(prev.fused.clone(), [h, w]);
            }
            levels.push(out);
        }
        let aux_logits =
            self.aux_heads.iter().zip(&levels).map(|(h, l)| h.forward(l.fused.clone())).collect();
        let logits = self.head.forward(levels[4].fused.clone());
        CafnOutput { logits, aux_logits, levels }
    }
}
