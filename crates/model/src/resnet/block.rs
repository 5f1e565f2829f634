//! Residual blocks in torchvision's layout (`conv1`, `bn1`, …, `downsample`), so that
//! torchvision parameter names map onto ours 1:1 (only `downsample.0/1` become
//! `downsample.conv/bn`, see [`super::import`]).

use burn::config::Config;
use burn::module::Module;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{BatchNorm, BatchNormConfig, PaddingConfig2d};
use burn::tensor::activation::relu;
use burn::tensor::{Device, Tensor};

use super::fuse::{conv_bn, fold};

/// 3×3 convolution without bias; `padding = dilation` keeps the size at stride 1, as torchvision.
fn conv3x3(cin: usize, cout: usize, stride: usize, dilation: usize, device: &Device) -> Conv2d {
    Conv2dConfig::new([cin, cout], [3, 3])
        .with_stride([stride, stride])
        .with_dilation([dilation, dilation])
        .with_padding(PaddingConfig2d::Explicit(dilation, dilation, dilation, dilation))
        .with_bias(false)
        .init(device)
}

fn conv1x1(cin: usize, cout: usize, stride: usize, device: &Device) -> Conv2d {
    Conv2dConfig::new([cin, cout], [1, 1]).with_stride([stride, stride]).with_bias(false).init(device)
}

/// `None` only in a model folded by `fuse_for_inference` (see [`super::fuse`]); an `Option`
/// adds no path segment, so weight keys stay `bn1.gamma`, … for the unfused model.
fn bn(channels: usize, device: &Device) -> Option<BatchNorm> {
    Some(BatchNormConfig::new(channels).init(device))
}

/// The projection shortcut of the first block of a stage (torchvision `downsample.0/1`).
#[derive(Module, Debug)]
pub struct Downsample {
    pub conv: Conv2d,
    pub bn: Option<BatchNorm>,
}

impl Downsample {
    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        conv_bn(&self.conv, &self.bn, x)
    }

    pub fn fuse_for_inference(mut self) -> Self {
        fold(&mut self.conv, &mut self.bn);
        self
    }
}

/// Shape of one residual block: input/output channels, stride and dilation of its 3×3 conv.
#[derive(Config, Debug)]
pub struct BlockConfig {
    pub in_channels: usize,
    /// torchvision's `planes`: the block's inner width.
    pub planes: usize,
    #[config(default = 1)]
    pub stride: usize,
    #[config(default = 1)]
    pub dilation: usize,
    /// Bottleneck (ResNet-50/101, expansion 4) or basic block (ResNet-18/34, expansion 1).
    #[config(default = false)]
    pub bottleneck: bool,
}

impl BlockConfig {
    pub fn expansion(&self) -> usize {
        if self.bottleneck { 4 } else { 1 }
    }

    pub fn out_channels(&self) -> usize {
        self.planes * self.expansion()
    }

    pub fn init(&self, device: &Device) -> Block {
        let out = self.out_channels();
        let downsample = (self.stride != 1 || self.in_channels != out).then(|| Downsample {
            conv: conv1x1(self.in_channels, out, self.stride, device),
            bn: bn(out, device),
        });
        let (p, s, d) = (self.planes, self.stride, self.dilation);
        if self.bottleneck {
            Block::Bottleneck(Bottleneck {
                conv1: conv1x1(self.in_channels, p, 1, device),
                bn1: bn(p, device),
                conv2: conv3x3(p, p, s, d, device),
                bn2: bn(p, device),
                conv3: conv1x1(p, out, 1, device),
                bn3: bn(out, device),
                downsample,
            })
        } else {
            Block::Basic(BasicBlock {
                conv1: conv3x3(self.in_channels, p, s, d, device),
                bn1: bn(p, device),
                conv2: conv3x3(p, p, 1, d, device),
                bn2: bn(p, device),
                downsample,
            })
        }
    }
}

/// ResNet-18/34 block: two 3×3 convolutions. torchvision refuses dilation here; we dilate both
/// 3×3 convolutions (the DeepLab convention) so the paper's dilated last stages exist for
/// ResNet-18 too.
#[derive(Module, Debug)]
pub struct BasicBlock {
    pub conv1: Conv2d,
    pub bn1: Option<BatchNorm>,
    pub conv2: Conv2d,
    pub bn2: Option<BatchNorm>,
    pub downsample: Option<Downsample>,
}

impl BasicBlock {
    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let identity = match &self.downsample {
            Some(d) => d.forward(x.clone()),
            None => x.clone(),
        };
        let out = relu(conv_bn(&self.conv1, &self.bn1, x));
        let out = conv_bn(&self.conv2, &self.bn2, out);
        relu(out + identity)
    }

    pub fn fuse_for_inference(mut self) -> Self {
        fold(&mut self.conv1, &mut self.bn1);
        fold(&mut self.conv2, &mut self.bn2);
        self.downsample = self.downsample.map(Downsample::fuse_for_inference);
        self
    }
}

/// ResNet-50/101 block (torchvision "v1.5": the stride sits on the 3×3 convolution).
#[derive(Module, Debug)]
pub struct Bottleneck {
    pub conv1: Conv2d,
    pub bn1: Option<BatchNorm>,
    pub conv2: Conv2d,
    pub bn2: Option<BatchNorm>,
    pub conv3: Conv2d,
    pub bn3: Option<BatchNorm>,
    pub downsample: Option<Downsample>,
}

impl Bottleneck {
    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let identity = match &self.downsample {
            Some(d) => d.forward(x.clone()),
            None => x.clone(),
        };
        let out = relu(conv_bn(&self.conv1, &self.bn1, x));
        let out = relu(conv_bn(&self.conv2, &self.bn2, out));
        let out = conv_bn(&self.conv3, &self.bn3, out);
        relu(out + identity)
    }

    pub fn fuse_for_inference(mut self) -> Self {
        fold(&mut self.conv1, &mut self.bn1);
        fold(&mut self.conv2, &mut self.bn2);
        fold(&mut self.conv3, &mut self.bn3);
        self.downsample = self.downsample.map(Downsample::fuse_for_inference);
        self
    }
}

/// One residual block of either kind. Weight import skips the variant name in parameter paths.
#[derive(Module, Debug)]
#[allow(clippy::large_enum_variant)]
pub enum Block {
    Basic(BasicBlock),
    Bottleneck(Bottleneck),
}

impl Block {
    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        match self {
            Block::Basic(b) => b.forward(x),
            Block::Bottleneck(b) => b.forward(x),
        }
    }

    /// Folds every BatchNorm into its convolution (inference only, see [`super::fuse`]).
    pub fn fuse_for_inference(self) -> Self {
        match self {
            Block::Basic(b) => Block::Basic(b.fuse_for_inference()),
            Block::Bottleneck(b) => Block::Bottleneck(b.fuse_for_inference()),
        }
    }
}
