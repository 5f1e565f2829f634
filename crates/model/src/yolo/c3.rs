//! YOLOv5 `C3`: a CSP block with three convolutions. One path runs `n` bottlenecks, the other
//! is a 1×1 projection; the concatenation is fused by a last 1×1 `Conv` (CSPNet's split-merge,
//! which keeps gradient paths short at half the bottleneck width).

use burn::config::Config;
use burn::module::Module;
use burn::tensor::{Device, Tensor};

use super::bottleneck::{Bottleneck, BottleneckConfig};
use super::conv::{BnSettings, Conv, ConvConfig};

/// Configuration of a [`C3`] block.
#[derive(Config, Debug)]
pub struct C3Config {
    /// Input channels.
    pub c1: usize,
    /// Output channels.
    pub c2: usize,
    /// Number of bottlenecks (already scaled by `depth_multiple`).
    #[config(default = 1)]
    pub n: usize,
    /// Residual bottlenecks (true in the backbone, false in the neck).
    #[config(default = true)]
    pub shortcut: bool,
    /// BatchNorm settings.
    #[config(default = "BnSettings::new()")]
    pub bn: BnSettings,
}

/// `cv3(cat(m(cv1(x)), cv2(x)))`.
#[derive(Module, Debug)]
pub struct C3 {
    /// 1×1 into the bottleneck path.
    pub cv1: Conv,
    /// 1×1 bypass path.
    pub cv2: Conv,
    /// 1×1 fusion of both paths.
    pub cv3: Conv,
    /// The bottlenecks.
    pub m: Vec<Bottleneck>,
}

impl C3Config {
    /// Builds the block on `device`.
    pub fn init(&self, device: &Device) -> C3 {
        let hidden = self.c2 / 2;
        let conv = |c1, c2| ConvConfig::new(c1, c2).with_bn(self.bn).init(device);
        C3 {
            cv1: conv(self.c1, hidden),
            cv2: conv(self.c1, hidden),
            cv3: conv(2 * hidden, self.c2),
            m: (0..self.n)
                .map(|_| {
                    BottleneckConfig::new(hidden, hidden)
                        .with_shortcut(self.shortcut)
                        .with_expansion(1.0)
                        .with_bn(self.bn)
                        .init(device)
                })
                .collect(),
        }
    }
}

impl C3 {
    /// `[N, c1, H, W] → [N, c2, H, W]`.
    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let mut y = self.cv1.forward(x.clone());
        for block in &self.m {
            y = block.forward(y);
        }
        self.cv3.forward(Tensor::cat(vec![y, self.cv2.forward(x)], 1))
    }
}
