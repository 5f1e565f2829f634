//! Inference: forward pass, decoding and class-aware NMS in one call (the OBJ step of the
//! paper's Algorithm 1, whose boxes trigger the material classifier).

use burn::tensor::Tensor;

use super::anchors::AnchorSet;
use super::decode::{DetectedBox, decode};
use super::model::Yolo;
use super::nms::{NmsConfig, nms};

impl Yolo {
    /// Detections per image for `[N, 3, S, S]` letterboxed images in [0, 1], in input pixels,
    /// highest score first.
    pub fn detect(
        &self,
        images: Tensor<4>,
        anchors: &AnchorSet,
        config: &NmsConfig,
    ) -> Vec<Vec<DetectedBox>> {
        let outputs = self.forward(images);
        decode(&outputs, anchors, config.conf_threshold, config.multi_label)
            .into_iter()
            .map(|candidates| nms(candidates, config))
            .collect()
    }
}
