//! The YOLOv5 `Detect` head: one 1×1 convolution per scale predicting, for each of the three
//! anchors of that scale and each grid cell, `5 + C` raw values (x, y, w, h, objectness, C class
//! logits). Decoding to boxes lives in `decode.rs`, the loss in `loss.rs`.

use burn::module::{Module, Param};
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::tensor::{Device, Tensor, TensorData};

use super::config::{STRIDES, YoloConfig};

/// Per-scale 1×1 prediction convolutions.
#[derive(Module, Debug)]
pub struct Detect {
    /// One convolution per scale P3, P4, P5 (`ch → A·(5 + C)`, with bias).
    pub m: Vec<Conv2d>,
    /// Anchors per scale `A`.
    pub num_anchors: usize,
    /// Values per anchor `5 + C`.
    pub num_outputs: usize,
}

impl Detect {
    /// Builds the head for input channels `channels` (one per scale).
    ///
    /// Biases start as YOLOv5's `_initialize_biases` (from the RetinaNet prior idea): objectness
    /// at `ln(8 / (S / s)²)` (about 8 objects per image) and class logits at
    /// `ln(0.6 / (C − 0.99999))`, with the image side `S = input_size` instead of YOLOv5's
    /// fixed 640 so that small inputs get the same prior per image.
    pub fn new(config: &YoloConfig, channels: [usize; 3], device: &Device) -> Self {
        let num_anchors = 3;
        let nc = config.num_classes();
        let num_outputs = 5 + nc;
        let m = channels
            .iter()
            .zip(STRIDES)
            .map(|(&ch, stride)| {
                let mut conv = Conv2dConfig::new([ch, num_anchors * num_outputs], [1, 1]).init(device);
                let cells = (config.input_size as f64 / stride as f64).powi(2);
                let obj_prior = (8.0 / cells).ln();
                let cls_prior = (0.6 / (nc as f64 - 0.99999)).ln();
                if let Some(bias) = conv.bias.take() {
                    let mut values: Vec<f32> = bias
                        .val()
                        .into_data()
                        .try_into_vec_as::<f32>()
                        .unwrap_or_else(|_| vec![0.0; num_anchors * num_outputs]);
                    for a in 0..num_anchors {
                        values[a * num_outputs + 4] += obj_prior as f32;
                        for c in 0..nc {
                            values[a * num_outputs + 5 + c] += cls_prior as f32;
                        }
                    }
                    let len = values.len();
                    conv.bias =
                        Some(Param::from_tensor(Tensor::from_data(TensorData::new(values, [len]), device)));
                }
                conv
            })
            .collect();
        Self { m, num_anchors, num_outputs }
    }

    /// Raw predictions per scale, each `[N, A, H, W, 5 + C]` (YOLOv5's training-mode output:
    /// `view(N, A, 5 + C, H, W).permute(0, 1, 3, 4, 2)`).
    pub fn forward(&self, features: [Tensor<4>; 3]) -> Vec<Tensor<5>> {
        self.forward_anchor_major(features).into_iter().map(|y| y.permute([0, 1, 3, 4, 2])).collect()
    }

    /// The same predictions before the permute, each `[N, A, 5 + C, H, W]` (YOLOv5's
    /// `view(N, A, 5 + C, H, W)`): the layout of the ONNX export, whose exporter has no
    /// Transpose lowering in burn-onnx 0.22.
    pub fn forward_anchor_major(&self, features: [Tensor<4>; 3]) -> Vec<Tensor<5>> {
        features
            .into_iter()
            .zip(&self.m)
            .map(|(x, conv)| {
                let y = crate::conv2d::conv2d(conv, x);
                let [n, _, h, w] = y.dims();
                y.reshape([n, self.num_anchors, self.num_outputs, h, w])
            })
            .collect()
    }
}
