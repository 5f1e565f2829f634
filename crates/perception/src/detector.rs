//! The OBJ stage from a detector checkpoint (paper §III-A: YOLO boxes on the RGB image). The
//! checkpoint's `model.json` gives classes, input size, anchors and NMS thresholds; only the
//! confidence threshold can be overridden (a freshly trained or tiny detector may need a lower
//! one than YOLOv5's 0.25).

use std::path::{Path, PathBuf};

use burn::tensor::Device;
use image::RgbImage;
use matmap_model::checkpoint as material_checkpoint;
use matmap_model::yolo::checkpoint::{self, DetectorMeta, detect_image};
use matmap_model::yolo::{DetectedBox, Yolo};

use crate::error::{PerceptionError, Result};

/// Inference settings that override the checkpoint's.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DetectorOptions {
    /// YOLO confidence threshold (objectness and `obj · cls`), instead of `nms.conf_threshold`.
    pub conf_threshold: Option<f32>,
}

/// A detector checkpoint ready for inference.
pub struct ObjectDetector {
    model: Yolo,
    meta: DetectorMeta,
    dir: PathBuf,
}

impl ObjectDetector {
    /// Loads the checkpoint folder `dir` on `device`. A material classifier checkpoint, a folder
    /// without a checkpoint or a bad override is one error naming the folder.
    pub fn open(dir: &Path, options: &DetectorOptions, device: &Device) -> Result<Self> {
        if !dir.is_dir() {
            return Err(PerceptionError::invalid(dir, "not a folder (expected a detector checkpoint)"));
        }
        if material_checkpoint::read_meta(dir).is_ok() {
            return Err(PerceptionError::invalid(
                dir,
                "this is a material classifier checkpoint, not a detector (YOLO) checkpoint",
            ));
        }
        let (model, mut meta) = checkpoint::load(dir, device)
            .map_err(|e| PerceptionError::invalid(dir, format!("detector checkpoint: {e}")))?;
        if let Some(conf) = options.conf_threshold {
            meta.config.nms.conf_threshold = conf;
            meta.config
                .nms
                .validate()
                .map_err(|m| PerceptionError::invalid(dir, format!("confidence threshold override: {m}")))?;
        }
        Ok(ObjectDetector { model, meta, dir: dir.to_path_buf() })
    }

    pub fn meta(&self) -> &DetectorMeta {
        &self.meta
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Boxes in `rgb`'s own pixels, highest score first.
    pub fn detect(&self, rgb: &RgbImage, device: &Device) -> Vec<DetectedBox> {
        detect_image(&self.model, &self.meta, rgb, device)
    }

    /// The name of class `index`.
    pub fn class_name(&self, index: usize) -> Option<&str> {
        self.meta.classes.get(index).map(String::as_str)
    }
}
