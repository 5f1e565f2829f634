//! Boxes from elsewhere, materials from the classifier: MCN without OBJ. The boxes of a
//! `detections.jsonl` (an external detector's, or the synthetic ground truth) are cut from the
//! frame and classified, so a map can isolate the classifier from the detector (the demo's
//! ground-truth-boxes + trained-classifier map) or pair any detector with a matmap classifier.

use std::path::PathBuf;
use std::time::Instant;

use burn::tensor::Device;
use matmap_data::crops::FrameCrop;
use matmap_data::detections::Detection;
use matmap_data::{Camera, RgbdFrame};

use super::MaterialClassifier;
use crate::error::Result;
use matmap_data::detections::{DetectionError, DetectionSource, TimedDetections};

/// A box source whose materials are replaced by the classifier's decisions and probabilities.
pub struct ClassifiedBoxes {
    boxes: Box<dyn DetectionSource>,
    classifier: MaterialClassifier,
    camera: Camera,
    device: Device,
}

impl ClassifiedBoxes {
    pub fn new(
        boxes: Box<dyn DetectionSource>,
        classifier: MaterialClassifier,
        camera: Camera,
        device: &Device,
    ) -> Self {
        ClassifiedBoxes { boxes, classifier, camera, device: device.clone() }
    }
}

impl DetectionSource for ClassifiedBoxes {
    fn detect(&mut self, frame: &RgbdFrame) -> Result<TimedDetections, DetectionError> {
        let mut result = self.boxes.detect(frame)?;
        let t = Instant::now();
        // A box with no pixel in the frame cannot be classified (nor mapped): dropped, as the
        // checkpoint pipeline drops it.
        let (kept, crops): (Vec<Detection>, Vec<FrameCrop>) = std::mem::take(&mut result.detections)
            .into_iter()
            .filter_map(|d| FrameCrop::cut(frame, &self.camera, d.bbox).map(|c| (d, c)))
            .unzip();
        let origin = PathBuf::from(format!("frame {:.6}", frame.timestamp));
        let materials = self.classifier.classify(&crops, &origin, &self.device)?;
        result.detections = kept
            .into_iter()
            .zip(materials)
            .map(|(d, m)| Detection { material: m.material, material_probs: Some(m.probs), ..d })
            .collect();
        result.mcn_ms += t.elapsed().as_secs_f64() * 1e3;
        Ok(result)
    }
}
