//! YOLOv5 `SPPF`: spatial pyramid pooling, fast. Three chained 5×5 max-pools equal SPP's
//! parallel 5/9/13 pools at lower cost; their concatenation gives P5 a multi-scale receptive
//! field (the feature pyramid of paper §III-A).

use burn::config::Config;
use burn::module::Module;
use burn::nn::PaddingConfig2d;
use burn::nn::pool::{MaxPool2d, MaxPool2dConfig};
use burn::tensor::{Device, Tensor};

use super::conv::{BnSettings, Conv, ConvConfig};

/// Configuration of an [`Sppf`] block.
#[derive(Config, Debug)]
pub struct SppfConfig {
    /// Input channels.
    pub c1: usize,
    /// Output channels.
    pub c2: usize,
    /// Pool kernel (stride 1, same padding).
    #[config(default = 5)]
    pub kernel: usize,
    /// BatchNorm settings.
    #[config(default = "BnSettings::new()")]
    pub bn: BnSettings,
}

/// `cv2(cat(x, m(x), m(m(x)), m(m(m(x)))))` with `x = cv1(input)`.
#[derive(Module, Debug)]
pub struct Sppf {
    /// 1×1 reduction to `c1 / 2`.
    pub cv1: Conv,
    /// 1×1 fusion of the four pyramid levels.
    pub cv2: Conv,
    /// The shared max-pool.
    pub m: MaxPool2d,
}

impl SppfConfig {
    /// Builds the block on `device`.
    pub fn init(&self, device: &Device) -> Sppf {
        let hidden = self.c1 / 2;
        let p = self.kernel / 2;
        Sppf {
            cv1: ConvConfig::new(self.c1, hidden).with_bn(self.bn).init(device),
            cv2: ConvConfig::new(4 * hidden, self.c2).with_bn(self.bn).init(device),
            m: MaxPool2dConfig::new([self.kernel, self.kernel])
                .with_strides([1, 1])
                .with_padding(PaddingConfig2d::Explicit(p, p, p, p))
                .init(),
        }
    }
}

impl Sppf {
    /// `[N, c1, H, W] → [N, c2, H, W]`.
    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let x = self.cv1.forward(x);
        let y1 = self.m.forward(x.clone());
        let y2 = self.m.forward(y1.clone());
        let y3 = self.m.forward(y2.clone());
        self.cv2.forward(Tensor::cat(vec![x, y1, y2, y3], 1))
    }
}
