//! YOLOv5 `Conv`: convolution (no bias) → BatchNorm → SiLU, the unit every other block is built
//! from (YOLOv5 v6 replaced LeakyReLU with SiLU and Focus with a 6×6/2 convolution).

use burn::config::Config;
use burn::module::Module;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{BatchNorm, BatchNormConfig, PaddingConfig2d};
use burn::tensor::activation::silu;
use burn::tensor::{Device, Tensor};

/// BatchNorm settings shared by every block (YOLOv5 uses eps 1e-3, momentum 0.03).
#[derive(Config, Debug, Copy)]
pub struct BnSettings {
    /// Numerical-stability epsilon.
    #[config(default = 1e-3)]
    pub eps: f64,
    /// Running-statistics momentum (PyTorch convention: weight of the new batch).
    #[config(default = 0.03)]
    pub momentum: f64,
}

/// Configuration of a [`Conv`] block.
#[derive(Config, Debug)]
pub struct ConvConfig {
    /// Input channels.
    pub c1: usize,
    /// Output channels.
    pub c2: usize,
    /// Square kernel side.
    #[config(default = 1)]
    pub kernel: usize,
    /// Stride.
    #[config(default = 1)]
    pub stride: usize,
    /// Symmetric padding; `None` is YOLOv5's `autopad`: `kernel / 2`.
    #[config(default = "None")]
    pub padding: Option<usize>,
    /// BatchNorm settings.
    #[config(default = "BnSettings::new()")]
    pub bn: BnSettings,
}

/// conv → BN → SiLU.
#[derive(Module, Debug)]
pub struct Conv {
    /// The convolution (bias-free: BN supplies the shift).
    pub conv: Conv2d,
    /// The batch normalisation.
    pub bn: BatchNorm,
}

impl ConvConfig {
    /// Builds the block on `device`.
    pub fn init(&self, device: &Device) -> Conv {
        let p = self.padding.unwrap_or(self.kernel / 2);
        let conv = Conv2dConfig::new([self.c1, self.c2], [self.kernel, self.kernel])
            .with_stride([self.stride, self.stride])
            .with_padding(PaddingConfig2d::Explicit(p, p, p, p))
            .with_bias(false)
            .init(device);
        let bn = BatchNormConfig::new(self.c2)
            .with_epsilon(self.bn.eps)
            .with_momentum(self.bn.momentum)
            .init(device);
        Conv { conv, bn }
    }
}

impl Conv {
    /// `SiLU(BN(W ∗ x))`; `[N, c1, H, W] → [N, c2, H', W']`.
    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        silu(self.bn.forward(crate::conv2d::conv2d(&self.conv, x)))
    }
}
