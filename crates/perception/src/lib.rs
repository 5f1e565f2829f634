//! Detections from checkpoints: OBJ (YOLO) boxes → RGB + depth crops → MCN (material
//! classifier), the first two stages of the paper's Algorithm 1, as a [`DetectionSource`] for
//! the mapper and as the engine of `matmap detect`.
//!
//! Per frame the detector runs once on the RGB image; every box with pixels in the frame is cut
//! from the RGB and the registered depth ([`FrameCrop`]) and all crops go through the classifier
//! in one batch. OBJ and MCN are timed separately (the paper's profile reports both).

mod classifier;
mod detector;
pub mod error;
pub mod fixture;
mod reclassify;
#[cfg(test)]
mod tests;

use std::path::{Path, PathBuf};
use std::time::Instant;

use burn::tensor::Device;
use matmap_data::crops::FrameCrop;
use matmap_data::detections::{Detection, DetectionError, DetectionSource, FrameDetections, TimedDetections};
use matmap_data::{Camera, RgbdFrame, RgbdSource};
use rayon::prelude::*;

pub use classifier::{MaterialClassifier, MaterialDecision};
pub use detector::{DetectorOptions, ObjectDetector};
pub use error::{PerceptionError, Result};
pub use reclassify::ClassifiedBoxes;

use matmap_data::profile::{KeyframeTimes, Profile};

/// A detector and a material classifier checkpoint on one device.
pub struct CheckpointDetections {
    detector: ObjectDetector,
    classifier: MaterialClassifier,
    camera: Camera,
    device: Device,
}

impl CheckpointDetections {
    /// Opens both checkpoint folders; `camera` is the sequence's (crop intrinsics follow it).
    pub fn open(
        detector: &Path,
        classifier: &Path,
        options: &DetectorOptions,
        camera: Camera,
        device: &Device,
    ) -> Result<Self> {
        Ok(CheckpointDetections {
            detector: ObjectDetector::open(detector, options, device)?,
            classifier: MaterialClassifier::open(classifier, device)?,
            camera,
            device: device.clone(),
        })
    }

    pub fn detector(&self) -> &ObjectDetector {
        &self.detector
    }

    pub fn classifier(&self) -> &MaterialClassifier {
        &self.classifier
    }

    /// Detections of one frame with their materials, and the OBJ and MCN milliseconds.
    pub fn detect_frame(&self, frame: &RgbdFrame) -> Result<TimedDetections> {
        let origin = PathBuf::from(format!("frame {:.6}", frame.timestamp));
        let (w, h) = (frame.width(), frame.height());
        if frame.depth.len() != (w * h) as usize {
            return Err(PerceptionError::invalid(
                &origin,
                format!("{} depth values for a {w}x{h} RGB image", frame.depth.len()),
            ));
        }
        let t0 = Instant::now();
        let boxes = self.detector.detect(&frame.rgb, &self.device);
        let obj_ms = t0.elapsed().as_secs_f64() * 1e3;

        let t1 = Instant::now();
        // Boxes without a pixel in the frame cannot be classified (nor mapped) and are dropped.
        let (boxes, crops): (Vec<_>, Vec<_>) = boxes
            .into_par_iter()
            .filter_map(|b| FrameCrop::cut(frame, &self.camera, b.bbox).map(|c| (b, c)))
            .unzip();
        let materials = self.classifier.classify(&crops, &origin, &self.device)?;
        let mcn_ms = t1.elapsed().as_secs_f64() * 1e3;

        let detections = boxes
            .iter()
            .zip(materials)
            .map(|(b, m)| {
                let class = self.detector.class_name(b.class).ok_or_else(|| {
                    PerceptionError::invalid(
                        self.detector.dir(),
                        format!("class index {} out of range", b.class),
                    )
                })?;
                Ok(Detection {
                    bbox: b.bbox,
                    class: class.to_string(),
                    score: b.score,
                    material: m.material,
                    material_probs: Some(m.probs),
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(TimedDetections { detections, obj_ms, mcn_ms })
    }
}

impl DetectionSource for CheckpointDetections {
    fn detect(&mut self, frame: &RgbdFrame) -> Result<TimedDetections, DetectionError> {
        Ok(self.detect_frame(frame)?)
    }
}

/// What [`run_detection`] produced: one [`FrameDetections`] per detected frame (the lines of a
/// `detections.jsonl`) and the OBJ/MCN profile over those frames.
pub struct DetectionRun {
    pub frames: Vec<FrameDetections>,
    /// Frames read from the source (detected or not).
    pub frames_read: usize,
    pub profile: Profile,
}

/// Runs `provider` on every `every`-th frame of `source` (the first frame included).
/// `progress(frames_read, frames_hint)` is called after every frame. Frames that were not
/// detected get no line, so a mapper reading the file never mistakes them for empty frames.
pub fn run_detection(
    source: &mut dyn RgbdSource,
    provider: &mut dyn DetectionSource,
    every: usize,
    mut progress: impl FnMut(usize, Option<usize>),
) -> Result<DetectionRun> {
    if every == 0 {
        return Err(PerceptionError::Config("detect on every n-th frame needs n >= 1".into()));
    }
    let hint = source.len_hint();
    let (mut frames, mut times, mut read) = (Vec::new(), Vec::new(), 0usize);
    while let Some(frame) = source.next_frame() {
        let frame = frame?;
        if read.is_multiple_of(every) {
            let r = provider.detect(&frame).map_err(PerceptionError::Source)?;
            times.push(KeyframeTimes { obj: r.obj_ms, mcn: r.mcn_ms, ..KeyframeTimes::default() });
            frames.push(FrameDetections { timestamp: frame.timestamp, detections: r.detections });
        }
        read += 1;
        progress(read, hint);
    }
    if read == 0 {
        return Err(PerceptionError::Config("the sequence has no frames".into()));
    }
    let mut profile = Profile::from_keyframes(&times, read);
    profile.unit = "ms per detected frame".into();
    Ok(DetectionRun { frames, frames_read: read, profile })
}
