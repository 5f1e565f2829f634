//! Randomly initialised checkpoint folders of both kinds, written with the real save functions,
//! for tests and timing runs of the OBJ + MCN path where no trained weights are at hand. Their
//! detections are meaningless; only shapes, formats and timings are.

use std::path::{Path, PathBuf};

use burn::tensor::Device;
use matmap_data::crops::CropConfig;
use matmap_model::material::{InputSpec, MaterialModelConfig};
use matmap_model::yolo::YoloConfig;
use matmap_model::{checkpoint, yolo};

use crate::error::{PerceptionError, Result};

/// Saves a fresh detector built from `config` into `dir`.
pub fn save_random_detector(dir: &Path, config: &YoloConfig, device: &Device) -> Result<()> {
    yolo::checkpoint::save(dir, &config.init(device), config, serde_json::json!({ "fixture": "random" }))
        .map_err(|e| PerceptionError::invalid(dir, e.to_string()))
}

/// Saves a fresh classifier built from `model` into `dir`, with `crops` as its training
/// preprocessing and the model's input spec derived from it as `matmap train` does.
pub fn save_random_classifier(
    dir: &Path,
    mut model: MaterialModelConfig,
    crops: &CropConfig,
    device: &Device,
) -> Result<()> {
    let encoding = serde_json::to_value(&crops.depth)
        .ok()
        .and_then(|v| v.get("encoding").and_then(|e| e.as_str()).map(str::to_string))
        .unwrap_or_default();
    model.input = InputSpec {
        crop_size: crops.crop_size,
        rgb_mean: crops.rgb.mean.map(f64::from),
        rgb_std: crops.rgb.std.map(f64::from),
        depth_encoding: encoding,
        depth_channels: crops.depth.channels(),
        depth_mean: 0.0,
        depth_std: 1.0,
    };
    let net = model.init(device).map_err(|e| PerceptionError::invalid(dir, e.to_string()))?;
    let training = serde_json::json!({ "fixture": "random", "data_format": "washington", "crops": crops });
    checkpoint::save(dir, &net, &model, training).map_err(|e| PerceptionError::invalid(dir, e.to_string()))
}

/// Sizes of the tiny checkpoint pair built from the shipped configs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TinyCheckpoints {
    /// Detector input side (a multiple of 32).
    pub input_size: usize,
    /// Classifier crop side (at least 32).
    pub crop_size: usize,
    /// The detector's stored `nms.conf_threshold`.
    pub conf_threshold: f32,
    /// The detector's stored `nms.max_detections`.
    pub max_detections: usize,
}

impl Default for TinyCheckpoints {
    /// The shipped configs' sizes: 160 px detector input, 64 px crops, YOLOv5's thresholds.
    fn default() -> Self {
        TinyCheckpoints { input_size: 160, crop_size: 64, conf_threshold: 0.25, max_detections: 300 }
    }
}

impl TinyCheckpoints {
    /// Writes both checkpoints, from `configs/model/yolo-tiny.toml`, `configs/model/cafn-tiny-64.toml`
    /// and `configs/crops-tiny.toml` under `configs` resized as `self` says, into `root/detector`
    /// and `root/classifier`, and returns the two folders.
    pub fn write(&self, root: &Path, configs: &Path, device: &Device) -> Result<(PathBuf, PathBuf)> {
        let yolo_path = configs.join("model/yolo-tiny.toml");
        let mut yolo =
            YoloConfig::load(&yolo_path).map_err(|e| PerceptionError::invalid(&yolo_path, e.to_string()))?;
        yolo.input_size = self.input_size;
        yolo.nms.conf_threshold = self.conf_threshold;
        yolo.nms.max_detections = self.max_detections;
        let model_path = configs.join("model/cafn-tiny-64.toml");
        let model = MaterialModelConfig::load_toml(&model_path)
            .map_err(|e| PerceptionError::invalid(&model_path, e.to_string()))?;
        let mut crops = CropConfig::load(&configs.join("crops-tiny.toml"))?;
        crops.crop_size = self.crop_size;
        let (det, cls) = (root.join("detector"), root.join("classifier"));
        save_random_detector(&det, &yolo, device)?;
        save_random_classifier(&cls, model, &crops, device)?;
        Ok((det, cls))
    }
}
