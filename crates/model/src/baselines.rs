//! The paper's Table II baselines: a single backbone + head on RGB or on depth, and late fusion
//! (two backbones whose high-level features are concatenated before one head, no gates; the
//! "late fusion" of §III-B, after Ding et al. 2019).

use burn::module::Module;
use burn::tensor::{Device, Tensor};

use crate::head::ClassifierHead;
use crate::resnet::{ResNet, ResNetConfig};

/// RGB-only or depth-only classifier: one backbone, head on F⁵.
#[derive(Module, Debug)]
pub struct SingleBranch {
    pub backbone: ResNet,
    pub head: ClassifierHead,
}

impl SingleBranch {
    pub fn new(backbone: &ResNetConfig, classes: usize, device: &Device) -> Self {
        Self {
            backbone: backbone.init(device),
            head: ClassifierHead::new(backbone.level_channels()[4], classes, device),
        }
    }

    /// The backbone with BatchNorm folded in, for inference (see [`crate::resnet::fuse`]).
    pub fn fuse_for_inference(self) -> Self {
        Self { backbone: self.backbone.fuse_for_inference(), ..self }
    }

    pub fn forward(&self, x: Tensor<4>) -> Tensor<2> {
        let [.., f5] = self.backbone.features(x).levels;
        self.head.forward(f5)
    }
}

/// Late fusion: F⁵_RGB and F⁵_Depth concatenated along channels, one head.
#[derive(Module, Debug)]
pub struct LateFusion {
    pub rgb: ResNet,
    pub depth: ResNet,
    pub head: ClassifierHead,
}

impl LateFusion {
    pub fn new(rgb: &ResNetConfig, depth: &ResNetConfig, classes: usize, device: &Device) -> Self {
        let c = rgb.level_channels()[4] + depth.level_channels()[4];
        Self {
            rgb: rgb.init(device),
            depth: depth.init(device),
            head: ClassifierHead::new(c, classes, device),
        }
    }

    /// Both backbones with BatchNorm folded in, for inference (see [`crate::resnet::fuse`]).
    pub fn fuse_for_inference(self) -> Self {
        Self { rgb: self.rgb.fuse_for_inference(), depth: self.depth.fuse_for_inference(), ..self }
    }

    pub fn forward(&self, rgb: Tensor<4>, depth: Tensor<4>) -> Tensor<2> {
        let [.., fr] = self.rgb.features(rgb).levels;
        let [.., fd] = self.depth.features(depth).levels;
        self.head.forward(Tensor::cat(vec![fr, fd], 1))
    }
}
