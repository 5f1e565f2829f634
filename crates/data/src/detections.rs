//! `detections.jsonl` (docs/formats.md): one JSON object per RGB frame, written by `matmap detect` and the
//! synthetic world, read by `matmap map --detections`, so any external detector can feed the mapper.

use std::io::Write;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::associate::nearest;
use crate::error::{DataError, Result};
use crate::frame::RgbdFrame;
use crate::taxonomy::Material;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Detection {
    /// `[x_min, y_min, x_max, y_max]` in RGB pixel coordinates.
    pub bbox: [f32; 4],
    pub class: String,
    pub score: f32,
    pub material: Material,
    /// Probabilities over the 11 entries of [`Material::WITH_OTHER`], when the classifier gave them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub material_probs: Option<Vec<f32>>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameDetections {
    pub timestamp: f64,
    pub detections: Vec<Detection>,
}

/// Reads a `detections.jsonl`; a bad line is an error naming file and line.
pub fn read_detections(path: &Path) -> Result<Vec<FrameDetections>> {
    let bytes = std::fs::read(path).map_err(|e| DataError::io(path, e))?;
    let text = std::str::from_utf8(&bytes)
        .map_err(|e| DataError::parse(path, format!("not UTF-8 text (byte {})", e.valid_up_to())))?;
    parse_detections(text, path)
}

/// The frames of a `detections.jsonl` text; errors name `origin` and the line.
pub fn parse_detections(text: &str, origin: &Path) -> Result<Vec<FrameDetections>> {
    let path = origin;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let fd: FrameDetections =
            serde_json::from_str(line).map_err(|e| DataError::parse(path, format!("line {}: {e}", i + 1)))?;
        for d in &fd.detections {
            let [x0, y0, x1, y1] = d.bbox;
            if !(x0.is_finite() && y0.is_finite() && x1 > x0 && y1 > y0) {
                return Err(DataError::parse(
                    path,
                    format!("line {}: bbox {:?} is not [x_min, y_min, x_max, y_max]", i + 1, d.bbox),
                ));
            }
            if let Some(p) = &d.material_probs
                && p.len() != Material::WITH_OTHER.len()
            {
                return Err(DataError::parse(
                    path,
                    format!("line {}: material_probs has {} entries, expected 11", i + 1, p.len()),
                ));
            }
        }
        out.push(fd);
    }
    Ok(out)
}

/// Writes a `detections.jsonl` atomically.
pub fn write_detections(path: &Path, frames: &[FrameDetections]) -> Result<()> {
    let mut buf = Vec::new();
    for f in frames {
        serde_json::to_writer(&mut buf, f).map_err(|e| DataError::parse(path, e.to_string()))?;
        buf.write_all(b"\n").map_err(|e| DataError::io(path, e))?;
    }
    crate::fsutil::write_atomic(path, &buf)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_errors() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("detections.jsonl");
        let frames = vec![FrameDetections {
            timestamp: 1305031102.175304,
            detections: vec![Detection {
                bbox: [10.0, 20.0, 110.0, 220.0],
                class: "chair".into(),
                score: 0.93,
                material: Material::Wood,
                material_probs: Some(vec![0.0; 11]),
            }],
        }];
        write_detections(&p, &frames).unwrap();
        assert_eq!(read_detections(&p).unwrap(), frames);
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(text.contains("\"material\":\"wood\""), "{text}");
        std::fs::write(&p, "{\"timestamp\":1.0,\"detections\":[{\"bbox\":[5,5,1,1],\"class\":\"x\",\"score\":1,\"material\":\"wood\"}]}\n").unwrap();
        let e = read_detections(&p).unwrap_err().to_string();
        assert!(e.contains("line 1") && e.contains("bbox"), "{e}");
    }
}

/// What a detection source failed with: its own typed error, boxed so that sources from any
/// crate (a file here, networks in `matmap-perception`) drive the same mapper.
pub type DetectionError = Box<dyn std::error::Error + Send + Sync>;

/// Detections of one frame plus the time spent detecting (OBJ) and classifying (MCN).
#[derive(Debug, Clone, Default)]
pub struct TimedDetections {
    pub detections: Vec<Detection>,
    pub obj_ms: f64,
    pub mcn_ms: f64,
}

/// A stream of detections for the frames of a sequence: a `detections.jsonl` ([`FileDetections`])
/// or networks run on each frame.
pub trait DetectionSource {
    fn detect(&mut self, frame: &RgbdFrame) -> Result<TimedDetections, DetectionError>;
}

/// Detections read from a `detections.jsonl`, matched to frames by RGB timestamp.
pub struct FileDetections {
    frames: Vec<FrameDetections>,
    tolerance: f64,
}

impl FileDetections {
    pub fn new(mut frames: Vec<FrameDetections>, tolerance: f64) -> Self {
        frames.sort_by(|a, b| a.timestamp.total_cmp(&b.timestamp));
        FileDetections { frames, tolerance }
    }
}

impl DetectionSource for FileDetections {
    fn detect(&mut self, frame: &RgbdFrame) -> Result<TimedDetections, DetectionError> {
        let detections = nearest(&self.frames, frame.timestamp, |f| f.timestamp)
            .filter(|(_, d)| *d <= self.tolerance)
            .map(|(i, _)| self.frames[i].detections.clone())
            .unwrap_or_default();
        Ok(TimedDetections { detections, obj_ms: 0.0, mcn_ms: 0.0 })
    }
}
