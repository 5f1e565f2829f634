//! The paper's Table II baselines: a single backbone + head on RGB or on depth, and late fusion
//! in its two usual forms: of features (two backbones whose high-level features are concatenated
//! before one head, no gates) and of predictions (each modality classified on its own, the class
//! probabilities averaged: the reference of Table II, after Ding et al. 2019).

use burn::module::Module;
use burn::tensor::activation::log_softmax;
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

/// Late fusion of predictions: one classifier per modality, their softmax probabilities
/// averaged, `p = ½ (softmax(z_RGB) + softmax(z_Depth))`. The output is `log p` (valid logits:
/// their softmax is `p`), computed as a log-sum-exp of the two log-softmaxes so that no
/// probability underflows to `log 0`.
#[derive(Module, Debug)]
pub struct LateFusionScores {
    pub rgb: SingleBranch,
    pub depth: SingleBranch,
}

impl LateFusionScores {
    pub fn new(rgb: &ResNetConfig, depth: &ResNetConfig, classes: usize, device: &Device) -> Self {
        Self {
            rgb: SingleBranch::new(rgb, classes, device),
            depth: SingleBranch::new(depth, classes, device),
        }
    }

    pub fn fuse_for_inference(self) -> Self {
        Self { rgb: self.rgb.fuse_for_inference(), depth: self.depth.fuse_for_inference() }
    }

    /// `(log p, [z_RGB, z_Depth])`: the fused log-probabilities and each stream's own logits
    /// (supervised on their own in training, as two-stream networks are).
    pub fn forward(&self, rgb: Tensor<4>, depth: Tensor<4>) -> (Tensor<2>, [Tensor<2>; 2]) {
        let (zr, zd) = (self.rgb.forward(rgb), self.depth.forward(depth));
        let (lr, ld) = (log_softmax(zr.clone(), 1), log_softmax(zd.clone(), 1));
        let m = lr.clone().max_pair(ld.clone());
        let sum = (lr - m.clone()).exp() + (ld - m.clone()).exp();
        (m + sum.log().sub_scalar(std::f64::consts::LN_2), [zr, zd])
    }
}
