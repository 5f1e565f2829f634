//! Classification head: global average pooling and one linear layer over the materials, used for
//! the final prediction and for the level-wise (deep-supervision) heads.

use burn::module::Module;
use burn::nn::{Linear, LinearConfig};
use burn::tensor::module::adaptive_avg_pool2d;
use burn::tensor::{Device, Tensor};

#[derive(Module, Debug)]
pub struct ClassifierHead {
    pub fc: Linear,
}

impl ClassifierHead {
    pub fn new(channels: usize, classes: usize, device: &Device) -> Self {
        Self { fc: LinearConfig::new(channels, classes).init(device) }
    }

    /// `[N, C, H, W]` → logits `[N, classes]`.
    pub fn forward(&self, x: Tensor<4>) -> Tensor<2> {
        self.fc.forward(adaptive_avg_pool2d(x, [1, 1]).flatten(1, 3))
    }
}
