//! Scoring a detector checkpoint on a YOLO-layout split (`matmap eval detect`): the validation
//! mAP of training, on any data, such as a world whose layouts and textures training never saw.
//! The NMS thresholds are the mAP convention of YOLOv5's `val.py` (confidence 0.001, IoU 0.6,
//! 300 detections), not the checkpoint's deployment thresholds, so figures compare with the
//! training's validation mAP.

use std::path::{Path, PathBuf};

use burn::tensor::Device;
use matmap_model::yolo::NmsConfig;
use serde::Serialize;

use super::data::LetterboxedSplit;
use super::train::evaluate_split;
use crate::detection_metrics::DetectionMetrics;
use crate::error::{Result, TrainError};

/// The outcome of [`eval_detect`].
#[derive(Debug, Clone, Serialize)]
pub struct DetectReport {
    pub checkpoint: PathBuf,
    pub data: PathBuf,
    pub split: String,
    pub images: usize,
    pub map50: f64,
    pub map50_95: f64,
    pub metrics: DetectionMetrics,
}

/// mAP@0.5 and mAP@0.5:0.95 of the detector in `checkpoint` (a checkpoint or run folder) on the
/// images of `data/images/<split>`. The dataset must name the checkpoint's classes, in order.
pub fn eval_detect(checkpoint: &Path, data: &Path, split: &str, device: &Device) -> Result<DetectReport> {
    let (model, meta) = matmap_model::yolo::checkpoint::load(checkpoint, device)
        .map_err(|e| TrainError::invalid(checkpoint, e.to_string()))?;
    let (images, classes) = LetterboxedSplit::load(data, split, meta.input_size, None)?;
    if classes != meta.classes {
        return Err(TrainError::invalid(
            data,
            format!("names the classes {classes:?}, the detector was trained on {:?}", meta.classes),
        ));
    }
    if images.is_empty() {
        return Err(TrainError::invalid(data.join("images").join(split), "no images to score"));
    }
    let nms = NmsConfig {
        conf_threshold: 0.001,
        iou_threshold: 0.6,
        max_detections: 300,
        ..meta.config.nms.clone()
    };
    let metrics = evaluate_split(&model, &meta.config, &images, &nms, 8, device);
    Ok(DetectReport {
        checkpoint: checkpoint.to_path_buf(),
        data: data.to_path_buf(),
        split: split.to_string(),
        images: images.len(),
        map50: metrics.map50,
        map50_95: metrics.map50_95,
        metrics,
    })
}
