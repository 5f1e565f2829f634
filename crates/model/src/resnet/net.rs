//! The ResNet backbone of the CAFN (paper §III-B): torchvision's ResNet-18/34/50/101 with the
//! paper's changes — average pooling and the fully connected layer removed, the last two stages
//! dilated (stride 1, dilation 2 and 4) to keep spatial resolution, and the five stage outputs
//! exposed as the hierarchical features F¹…F⁵.

use burn::config::Config;
use burn::module::Module;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::pool::{MaxPool2d, MaxPool2dConfig};
use burn::nn::{BatchNorm, BatchNormConfig, Linear, LinearConfig, PaddingConfig2d};
use burn::tensor::activation::relu;
use burn::tensor::module::adaptive_avg_pool2d;
use burn::tensor::{Device, Tensor};
use serde::{Deserialize, Serialize};

use super::block::{Block, BlockConfig};
use super::fuse::{conv_bn, fold};
use crate::error::{ModelError, Result};

/// The torchvision depths the paper's backbone can take.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ResNetDepth {
    ResNet18,
    ResNet34,
    ResNet50,
    ResNet101,
}

impl ResNetDepth {
    /// Blocks per stage (torchvision `layers`).
    pub fn layers(self) -> [usize; 4] {
        match self {
            ResNetDepth::ResNet18 => [2, 2, 2, 2],
            ResNetDepth::ResNet34 | ResNetDepth::ResNet50 => [3, 4, 6, 3],
            ResNetDepth::ResNet101 => [3, 4, 23, 3],
        }
    }

    pub fn bottleneck(self) -> bool {
        matches!(self, ResNetDepth::ResNet50 | ResNetDepth::ResNet101)
    }
}

/// Configuration of one backbone branch.
#[derive(Config, Debug, PartialEq)]
pub struct ResNetConfig {
    pub depth: ResNetDepth,
    /// 3 for RGB; 1 or 3 for the depth branch, by depth encoding.
    #[config(default = 3)]
    pub in_channels: usize,
    /// Scales every stage width (torchvision = 1.0). Below 1 gives tiny CPU models; torchvision's
    /// published weights exist only at 1.0.
    #[config(default = 1.0)]
    pub width_multiplier: f64,
    /// The paper's change: stages 4 and 5 at stride 1 with dilation 2 and 4 (torchvision
    /// `replace_stride_with_dilation=[False, True, True]`).
    #[config(default = true)]
    pub dilated: bool,
    /// Keep torchvision's global pooling + `fc` (for parity tests against torchvision logits).
    #[config(default = "None")]
    pub fc_classes: Option<usize>,
}

impl ResNetConfig {
    /// The same backbone with torchvision's classification head of `classes` outputs.
    pub fn with_fc(self, classes: usize) -> Self {
        self.with_fc_classes(Some(classes))
    }

    /// Width of the stem and of the first stage's `planes` (64 in torchvision).
    pub fn base_width(&self) -> usize {
        ((64.0 * self.width_multiplier).round() as usize).max(1)
    }

    /// Channels C₁…C₅ of F¹…F⁵.
    pub fn level_channels(&self) -> [usize; 5] {
        let e = if self.depth.bottleneck() { 4 } else { 1 };
        let w = self.base_width();
        [w, w * e, 2 * w * e, 4 * w * e, 8 * w * e]
    }

    /// Overall stride of F¹…F⁵ relative to the input.
    pub fn level_strides(&self) -> [usize; 5] {
        if self.dilated { [2, 4, 8, 8, 8] } else { [2, 4, 8, 16, 32] }
    }

    pub fn validate(&self) -> Result<()> {
        if self.in_channels == 0 {
            return Err(ModelError::Config("resnet in_channels must be at least 1".into()));
        }
        if !(self.width_multiplier.is_finite() && self.width_multiplier > 0.0) {
            return Err(ModelError::Config(format!(
                "resnet width_multiplier must be positive, got {}",
                self.width_multiplier
            )));
        }
        Ok(())
    }

    /// Builds the backbone with torchvision's layer structure. Call [`Self::validate`] first on
    /// user-supplied configs; `init` assumes a valid one.
    pub fn init(&self, device: &Device) -> ResNet {
        let w = self.base_width();
        let bottleneck = self.depth.bottleneck();
        let conv1 = Conv2dConfig::new([self.in_channels, w], [7, 7])
            .with_stride([2, 2])
            .with_padding(PaddingConfig2d::Explicit(3, 3, 3, 3))
            .with_bias(false)
            .init(device);
        let maxpool = MaxPool2dConfig::new([3, 3])
            .with_strides([2, 2])
            .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
            .init();
        // torchvision `_make_layer`: a dilated stage keeps stride 1; its first block uses the
        // previous dilation and the rest the new one.
        let mut inplanes = w;
        let mut dilation = 1;
        let mut stages: Vec<Vec<Block>> = Vec::with_capacity(4);
        for (i, &blocks) in self.depth.layers().iter().enumerate() {
            let planes = w << i;
            let mut stride = if i == 0 { 1 } else { 2 };
            let previous_dilation = dilation;
            if self.dilated && i >= 2 {
                dilation *= stride;
                stride = 1;
            }
            let mut stage = Vec::with_capacity(blocks);
            for b in 0..blocks {
                let cfg = BlockConfig::new(inplanes, planes)
                    .with_bottleneck(bottleneck)
                    .with_stride(if b == 0 { stride } else { 1 })
                    .with_dilation(if b == 0 { previous_dilation } else { dilation });
                inplanes = cfg.out_channels();
                stage.push(cfg.init(device));
            }
            stages.push(stage);
        }
        let mut stages = stages.into_iter();
        let mut next = || stages.next().unwrap_or_default();
        ResNet {
            conv1,
            bn1: Some(BatchNormConfig::new(w).init(device)),
            maxpool,
            layer1: next(),
            layer2: next(),
            layer3: next(),
            layer4: next(),
            fc: self.fc_classes.map(|n| LinearConfig::new(inplanes, n).init(device)),
        }
    }
}

/// ResNet backbone with torchvision parameter names.
#[derive(Module, Debug)]
pub struct ResNet {
    pub conv1: Conv2d,
    /// `None` once folded into `conv1` by [`ResNet::fuse_for_inference`].
    pub bn1: Option<BatchNorm>,
    pub maxpool: MaxPool2d,
    pub layer1: Vec<Block>,
    pub layer2: Vec<Block>,
    pub layer3: Vec<Block>,
    pub layer4: Vec<Block>,
    pub fc: Option<Linear>,
}

/// The hierarchical features {Fⁱ | i = 1…5} of paper §III-B: stem (after ReLU, before max
/// pooling), then the outputs of layer1…layer4.
#[derive(Debug, Clone)]
pub struct ResNetFeatures {
    pub levels: [Tensor<4>; 5],
}

fn run_stage(stage: &[Block], x: Tensor<4>) -> Tensor<4> {
    stage.iter().fold(x, |x, b| b.forward(x))
}

impl ResNet {
    /// F¹…F⁵ for an input `[N, C_in, H, W]`.
    pub fn features(&self, x: Tensor<4>) -> ResNetFeatures {
        let f1 = relu(conv_bn(&self.conv1, &self.bn1, x));
        let f2 = run_stage(&self.layer1, self.maxpool.forward(f1.clone()));
        let f3 = run_stage(&self.layer2, f2.clone());
        let f4 = run_stage(&self.layer3, f3.clone());
        let f5 = run_stage(&self.layer4, f4.clone());
        ResNetFeatures { levels: [f1, f2, f3, f4, f5] }
    }

    /// torchvision's classification output (global average pool + `fc`), `None` without `fc`.
    pub fn logits(&self, x: Tensor<4>) -> Option<Tensor<2>> {
        let fc = self.fc.as_ref()?;
        let [.., f5] = self.features(x).levels;
        Some(fc.forward(adaptive_avg_pool2d(f5, [1, 1]).flatten(1, 3)))
    }

    /// The same network with every BatchNorm folded into the convolution before it, for
    /// inference: the eval-mode output up to rounding, without the BatchNorm passes (see
    /// [`super::fuse`]). The result cannot be trained further or saved as a checkpoint.
    pub fn fuse_for_inference(mut self) -> Self {
        fold(&mut self.conv1, &mut self.bn1);
        let fuse = |stage: Vec<Block>| stage.into_iter().map(Block::fuse_for_inference).collect();
        self.layer1 = fuse(self.layer1);
        self.layer2 = fuse(self.layer2);
        self.layer3 = fuse(self.layer3);
        self.layer4 = fuse(self.layer4);
        self
    }

    /// Whether [`Self::fuse_for_inference`] has been applied.
    pub fn is_fused(&self) -> bool {
        self.bn1.is_none()
    }

    /// Learnable parameters as torchvision counts them (BatchNorm running statistics excluded).
    pub fn params(&self) -> usize {
        crate::params::count_params(self)
    }

    /// Learnable parameters of the stem and the four stages (everything but `fc`).
    pub fn backbone_params(&self) -> usize {
        self.params() - self.fc.as_ref().map_or(0, |fc| fc.num_params())
    }
}
