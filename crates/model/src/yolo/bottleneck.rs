//! YOLOv5 `Bottleneck`: 1×1 then 3×3 `Conv`, with a residual add when shapes allow.

use burn::config::Config;
use burn::module::Module;
use burn::tensor::{Device, Tensor};

use super::conv::{BnSettings, Conv, ConvConfig};

/// Configuration of a [`Bottleneck`].
#[derive(Config, Debug)]
pub struct BottleneckConfig {
    /// Input channels.
    pub c1: usize,
    /// Output channels.
    pub c2: usize,
    /// Residual connection (used only when `c1 == c2`).
    #[config(default = true)]
    pub shortcut: bool,
    /// Hidden-channel expansion `e`: hidden = `c2 · e`.
    #[config(default = 0.5)]
    pub expansion: f64,
    /// BatchNorm settings.
    #[config(default = "BnSettings::new()")]
    pub bn: BnSettings,
}

/// `x + cv2(cv1(x))` (or without `x` when there is no shortcut).
#[derive(Module, Debug)]
pub struct Bottleneck {
    /// 1×1 reduction.
    pub cv1: Conv,
    /// 3×3 convolution.
    pub cv2: Conv,
    /// Whether the residual add is applied.
    pub add: bool,
}

impl BottleneckConfig {
    /// Builds the block on `device`.
    pub fn init(&self, device: &Device) -> Bottleneck {
        let hidden = (self.c2 as f64 * self.expansion) as usize;
        Bottleneck {
            cv1: ConvConfig::new(self.c1, hidden).with_bn(self.bn).init(device),
            cv2: ConvConfig::new(hidden, self.c2).with_kernel(3).with_bn(self.bn).init(device),
            add: self.shortcut && self.c1 == self.c2,
        }
    }
}

impl Bottleneck {
    /// `[N, c1, H, W] → [N, c2, H, W]`.
    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let y = self.cv2.forward(self.cv1.forward(x.clone()));
        if self.add { x + y } else { y }
    }
}
