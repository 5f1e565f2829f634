//! The whole detector (paper §III-A, OBJ): CSP-Darknet backbone → PAN neck → Detect head.

use burn::module::{Module, ModuleVisitor, Param};
use burn::tensor::{Device, Tensor};

use super::backbone::CspDarknet;
use super::config::YoloConfig;
use super::head::Detect;
use super::neck::Pan;

/// A YOLOv5 v6 detector.
#[derive(Module, Debug)]
pub struct Yolo {
    /// CSP-Darknet with SPPF.
    pub backbone: CspDarknet,
    /// PAN feature pyramid.
    pub neck: Pan,
    /// Three-scale prediction head.
    pub detect: Detect,
}

impl Yolo {
    /// Builds the modules; use [`YoloConfig::init`], which validates the config first.
    pub(crate) fn new(config: &YoloConfig, device: &Device) -> Self {
        let channels = [config.width(256), config.width(512), config.width(1024)];
        Self {
            backbone: CspDarknet::new(config, device),
            neck: Pan::new(config, device),
            detect: Detect::new(config, channels, device),
        }
    }

    /// `[N, 3, S, S]` images (RGB in [0, 1]) → raw predictions per scale (strides 8, 16, 32),
    /// each `[N, 3, S/stride, S/stride, 5 + C]`.
    pub fn forward(&self, images: Tensor<4>) -> Vec<Tensor<5>> {
        let neck = self.neck.forward(self.backbone.forward(images));
        self.detect.forward([neck.n3, neck.n4, neck.n5])
    }

    /// [`Yolo::forward`] before the head's final permute: each scale `[N, 3, 5 + C, S/stride,
    /// S/stride]` ([`Detect::forward_anchor_major`]), the layout of the ONNX export.
    pub fn forward_anchor_major(&self, images: Tensor<4>) -> Vec<Tensor<5>> {
        let neck = self.neck.forward(self.backbone.forward(images));
        self.detect.forward_anchor_major([neck.n3, neck.n4, neck.n5])
    }
}

/// Counts float tensors, leaving out BatchNorm running statistics (recognised by field name
/// through the visitor's module path).
#[derive(Default)]
struct TrainableCounter {
    path: Vec<String>,
    count: usize,
}

impl ModuleVisitor for TrainableCounter {
    fn enter_module(&mut self, name: &str, _container_type: &str) {
        self.path.push(name.to_string());
    }

    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.path.pop();
    }

    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let last = self.path.last().map(String::as_str);
        if !matches!(last, Some("running_mean" | "running_var")) {
            self.count += param.shape().num_elements();
        }
    }
}

impl Yolo {
    /// Trainable parameters as PyTorch counts them (weights, biases, BN γ and β). Burn's
    /// `num_params` also counts the BN running mean and variance, which are state, not
    /// parameters; this count is the one comparable with YOLOv5's model summaries.
    pub fn num_trainable_params(&self) -> usize {
        let mut counter = TrainableCounter::default();
        self.visit(&mut counter);
        counter.count
    }
}
