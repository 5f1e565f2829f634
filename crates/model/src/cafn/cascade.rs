//! The cascade between the five fusion levels ("five cascaded fusion modules", paper §III-B).
//!
//! The paper cascades the gates but does not say how level i's fused map reaches level i+1,
//! whose features have other channels and, before the dilated stages, half the resolution.
//! Our reading ([`Cascade::Residual`], default): a cross-modal residual connection — the
//! previous fused map is average-pooled to level i's size and projected to Cᵢ channels by a
//! 1×1 convolution + BatchNorm, then added to the gate's output,
//! `Fⁱ_fused = gateᵢ(fⁱ_RGB, fⁱ_Depth) + Pᵢ(pool(Fⁱ⁻¹_fused))`.

use burn::module::Module;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{BatchNorm, BatchNormConfig};
use burn::tensor::module::{adaptive_avg_pool2d, avg_pool2d};
use burn::tensor::ops::AvgPoolOptions;
use burn::tensor::{Device, Tensor};
use serde::{Deserialize, Serialize};

use crate::resnet::fuse::{conv_bn, fold};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Cascade {
    /// Default: previous fused map resampled, projected and added (module docs).
    Residual,
    /// Levels fused independently; only the deep-supervision heads tie them together.
    Independent,
}

/// Pᵢ: resample to `[Hᵢ, Wᵢ]` and project `Cᵢ₋₁ → Cᵢ`.
#[derive(Module, Debug)]
pub struct CrossModalResidual {
    pub proj: Conv2d,
    /// `None` once folded into `proj` by [`Self::fuse_for_inference`].
    pub bn: Option<BatchNorm>,
}

impl CrossModalResidual {
    pub fn new(in_channels: usize, out_channels: usize, device: &Device) -> Self {
        Self {
            proj: Conv2dConfig::new([in_channels, out_channels], [1, 1]).with_bias(false).init(device),
            bn: Some(BatchNormConfig::new(out_channels).init(device)),
        }
    }

    pub fn forward(&self, previous: Tensor<4>, size: [usize; 2]) -> Tensor<4> {
        let [_, _, h, w] = previous.dims();
        let resampled = if [h, w] == size { previous } else { pool_to(previous, size) };
        conv_bn(&self.proj, &self.bn, resampled)
    }

    /// Folds the BatchNorm into the projection (inference only, see [`crate::resnet::fuse`]).
    pub fn fuse_for_inference(mut self) -> Self {
        fold(&mut self.proj, &mut self.bn);
        self
    }
}

/// Average-pools `x` to `size`. Where the input is an integer multiple of `size` this is a plain
/// average pool with kernel = stride = the ratio — the same values as the adaptive pool, and an
/// op the ONNX exporter lowers (burn-onnx 0.22 has no adaptive pool to a size other than 1×1).
pub(crate) fn pool_to(x: Tensor<4>, size: [usize; 2]) -> Tensor<4> {
    let [_, _, h, w] = x.dims();
    if size[0] > 0 && size[1] > 0 && h % size[0] == 0 && w % size[1] == 0 {
        let k = [h / size[0], w / size[1]];
        avg_pool2d(x, AvgPoolOptions::new(k).with_stride(k))
    } else {
        adaptive_avg_pool2d(x, size)
    }
}
