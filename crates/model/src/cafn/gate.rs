//! The complementarity-aware fusion gate of paper §III-B (after Chen & Li 2018, Wu et al. 2022):
//!
//! ```text
//! f_fuse  = f_RGB ⊙ f_Depth
//! α_RGB   = σ(W_RGB ∗ f_RGB),   α_Depth = σ(W_Depth ∗ f_Depth)
//! α_fuse  = α_RGB ⊙ α_Depth ⊙ σ(W_fuse ∗ f_fuse)
//! α       = α_fuse / (α_RGB + α_Depth − α_fuse)
//! ```
//!
//! α is a probabilistic intersection-over-union of the two modality attentions. Since
//! α_fuse ≤ α_RGB·α_Depth, the denominator is at least α_RGB + α_Depth − α_RGB·α_Depth > 0 and
//! α ∈ [0, 1); it only nears 0/0 when both attentions vanish, so it is clamped below by
//! `epsilon`. The W are single-output convolutions: the gates select complementary information
//! "in spatial dimension" (§III-B), one attention value per pixel broadcast over channels.
//!
//! The paper does not say what the gate outputs; [`FusionOutput`] names the choices.

use burn::config::Config;
use burn::module::Module;
use burn::nn::PaddingConfig2d;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::tensor::activation::{relu, sigmoid};
use burn::tensor::{Device, Tensor};
use serde::{Deserialize, Serialize};

use crate::conv2d::conv2d;

/// What a gate hands on as the fused feature map of its level (an interpretation: the paper
/// defines the attention maps only).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FusionOutput {
    /// Default. `F = α ⊙ f_fuse + (1 − α) ⊙ ½(α_RGB ⊙ f_RGB + α_Depth ⊙ f_Depth)`: the
    /// correlative part where both modalities agree, the attention-weighted modality-specific
    /// parts elsewhere ("the fused features retain not only information existing in both
    /// modalities but also modality-specific information").
    Complementary,
    /// `F = α ⊙ f_fuse`: the normalised attention applied to the fused map only.
    Attention,
}

#[derive(Config, Debug, PartialEq)]
pub struct CaFusionGateConfig {
    /// Cᵢ, the channels of both modality features at this level.
    pub channels: usize,
    /// Kernel of W_RGB, W_Depth, W_fuse (odd; "same" padding).
    #[config(default = 3)]
    pub kernel_size: usize,
    /// Lower bound of the denominator of α.
    #[config(default = 1e-6)]
    pub epsilon: f64,
    #[config(default = "FusionOutput::Complementary")]
    pub output: FusionOutput,
}

impl CaFusionGateConfig {
    pub fn init(&self, device: &Device) -> CaFusionGate {
        let p = self.kernel_size / 2;
        let conv = || {
            Conv2dConfig::new([self.channels, 1], [self.kernel_size, self.kernel_size])
                .with_padding(PaddingConfig2d::Explicit(p, p, p, p))
                .init(device)
        };
        CaFusionGate {
            w_rgb: conv(),
            w_depth: conv(),
            w_fuse: conv(),
            epsilon: self.epsilon,
            output: self.output,
        }
    }
}

#[derive(Module, Debug)]
pub struct CaFusionGate {
    pub w_rgb: Conv2d,
    pub w_depth: Conv2d,
    pub w_fuse: Conv2d,
    #[module(skip)]
    pub epsilon: f64,
    #[module(skip)]
    pub output: FusionOutput,
}

/// Every intermediate of one gate, so tests and visualisations can check the equations.
#[derive(Debug, Clone)]
pub struct GateOutput {
    pub alpha_rgb: Tensor<4>,
    pub alpha_depth: Tensor<4>,
    pub alpha_fuse: Tensor<4>,
    /// The normalised attention map α, `[N, 1, H, W]`.
    pub alpha: Tensor<4>,
    /// The level's fused features, `[N, C, H, W]`.
    pub fused: Tensor<4>,
}

impl CaFusionGate {
    /// Applies the gate to the modality feature maps f_RGB, f_Depth (`[N, C, H, W]` each).
    pub fn forward(&self, f_rgb: Tensor<4>, f_depth: Tensor<4>) -> GateOutput {
        let f_fuse = f_rgb.clone() * f_depth.clone();
        let alpha_rgb = sigmoid(conv2d(&self.w_rgb, f_rgb.clone()));
        let alpha_depth = sigmoid(conv2d(&self.w_depth, f_depth.clone()));
        let alpha_fuse =
            alpha_rgb.clone() * alpha_depth.clone() * sigmoid(conv2d(&self.w_fuse, f_fuse.clone()));
        // max(u, ε) written as relu(u − ε) + ε: the same value, and an op the ONNX exporter
        // lowers (burn-onnx 0.22 has no ClampMin).
        let union =
            relu(alpha_rgb.clone() + alpha_depth.clone() - alpha_fuse.clone() - self.epsilon) + self.epsilon;
        let alpha = alpha_fuse.clone() / union;
        let fused = match self.output {
            FusionOutput::Attention => alpha.clone() * f_fuse,
            FusionOutput::Complementary => {
                // α·f_fuse + (1 − α)·½(α_RGB·f_RGB + α_Depth·f_Depth), with the per-pixel
                // weights (1 − α)/2·α_RGB and (1 − α)/2·α_Depth formed on the one-channel maps
                // first: three broadcast products and two sums over the C-channel features
                // instead of five products and two sums.
                let rest = (alpha.clone().neg() + 1.0) * 0.5;
                let w_rgb = rest.clone() * alpha_rgb.clone();
                let w_depth = rest * alpha_depth.clone();
                alpha.clone() * f_fuse + w_rgb * f_rgb + w_depth * f_depth
            }
        };
        GateOutput { alpha_rgb, alpha_depth, alpha_fuse, alpha, fused }
    }
}

#[cfg(test)]
mod tests {
    use burn::module::Param;
    use burn::tensor::TensorData;

    use super::*;

    fn sig(x: f32) -> f32 {
        1.0 / (1.0 + (-x).exp())
    }

    /// 1×1 single-channel filters with chosen weight and bias, so every equation of §III-B can
    /// be checked by hand.
    fn gate(output: FusionOutput, w: [f32; 3], b: [f32; 3], device: &Device) -> CaFusionGate {
        let mut g = CaFusionGateConfig::new(1).with_kernel_size(1).with_output(output).init(device);
        for (conv, (w, b)) in
            [&mut g.w_rgb, &mut g.w_depth, &mut g.w_fuse].into_iter().zip(w.into_iter().zip(b))
        {
            conv.weight =
                Param::from_tensor(Tensor::from_data(TensorData::new(vec![w], [1, 1, 1, 1]), device));
            conv.bias = Some(Param::from_tensor(Tensor::from_data(TensorData::new(vec![b], [1]), device)));
        }
        g
    }

    fn values(t: Tensor<4>) -> Vec<f32> {
        t.into_data().convert::<f32>().try_into_vec::<f32>().unwrap()
    }

    #[test]
    fn gate_computes_the_papers_attention_equations() {
        let device = Device::flex();
        let rgb = [0.5f32, -1.0, 2.0, 0.0, 3.0, -2.0];
        let depth = [1.5f32, 0.25, -0.5, 4.0, 1.0, -3.0];
        let (w, b) = ([0.8, -1.2, 0.5], [0.1, 0.3, -0.2]);
        let t = |v: &[f32]| Tensor::<4>::from_data(TensorData::new(v.to_vec(), [1, 1, 2, 3]), &device);
        for output in [FusionOutput::Complementary, FusionOutput::Attention] {
            let out = gate(output, w, b, &device).forward(t(&rgb), t(&depth));
            let (ar, ad, af, a, fused) = (
                values(out.alpha_rgb),
                values(out.alpha_depth),
                values(out.alpha_fuse),
                values(out.alpha),
                values(out.fused),
            );
            for i in 0..6 {
                let f_fuse = rgb[i] * depth[i];
                let e_ar = sig(w[0] * rgb[i] + b[0]);
                let e_ad = sig(w[1] * depth[i] + b[1]);
                let e_af = e_ar * e_ad * sig(w[2] * f_fuse + b[2]);
                let e_a = e_af / (e_ar + e_ad - e_af);
                let e_fused = match output {
                    FusionOutput::Attention => e_a * f_fuse,
                    FusionOutput::Complementary => {
                        e_a * f_fuse + (1.0 - e_a) * 0.5 * (e_ar * rgb[i] + e_ad * depth[i])
                    }
                };
                for (got, want, what) in [
                    (ar[i], e_ar, "α_RGB"),
                    (ad[i], e_ad, "α_Depth"),
                    (af[i], e_af, "α_fuse"),
                    (a[i], e_a, "α"),
                    (fused[i], e_fused, "fused"),
                ] {
                    assert!((got - want).abs() < 1e-5, "{what}[{i}] = {got}, formula gives {want}");
                }
                assert!((0.0..1.0).contains(&a[i]), "α must lie in [0, 1)");
            }
        }
    }

    #[test]
    fn denominator_guard_keeps_alpha_finite_when_both_attentions_vanish() {
        let device = Device::flex();
        // Bias −100 drives α_RGB and α_Depth to ~0 (sigmoid underflows to exactly 0 in f32).
        let g = gate(FusionOutput::Attention, [0.0; 3], [-100.0, -100.0, 0.0], &device);
        let x = Tensor::<4>::ones([1, 1, 2, 2], &device);
        let out = g.forward(x.clone(), x);
        assert!(values(out.alpha).iter().all(|v| v.is_finite() && *v >= 0.0));
        assert!(values(out.fused).iter().all(|v| v.is_finite()));
    }
}
