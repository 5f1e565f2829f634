//! The detector's configuration: YOLOv5 v6 model scaling (depth/width multiples), input size,
//! class list and anchors (paper §III-A uses YOLOv5; the class list is COCO-80 plus the paper's
//! board, door, mat, robot and trash bin, or the synthetic world's classes). Values live in
//! `configs/model/yolo-*.toml`; nothing here is a hidden constant.

use matmap_data::config_file::{self, Overrides};
use std::path::Path;

use burn::config::Config;
use burn::tensor::Device;

use super::anchors::AnchorSet;
use super::error::YoloError;
use super::loss::YoloLossConfig;
use super::model::Yolo;
use super::nms::NmsConfig;

/// The three output strides of the YOLOv5 P3/P4/P5 heads. They are fixed by the architecture
/// (three stride-2 stages after P3), not a tuning knob.
pub const STRIDES: [usize; 3] = [8, 16, 32];

/// A YOLOv5 v6+ detector: `yolov5n` is depth 0.33 / width 0.25, `yolov5s` 0.33 / 0.50.
#[derive(Config, Debug)]
pub struct YoloConfig {
    /// A name for reports (`yolov5n`, `yolov5s`, `yolo-tiny`).
    pub name: String,
    /// YOLOv5 `depth_multiple`: the number of bottlenecks in each C3 is `max(round(n·d), 1)`.
    pub depth_multiple: f64,
    /// YOLOv5 `width_multiple`: channel counts are `ceil(c·w / 8)·8`.
    pub width_multiple: f64,
    /// Square network input side in pixels; a multiple of 32 (the coarsest stride).
    pub input_size: usize,
    /// Class names, in output order.
    pub classes: Vec<String>,
    /// Anchors per scale P3, P4, P5 as `[w0, h0, w1, h1, w2, h2]` pixels at
    /// `anchor_reference_size` (YOLOv5's defaults are for 640).
    pub anchors: Vec<[f32; 6]>,
    /// The input side the anchors are given for; anchors are scaled by
    /// `input_size / anchor_reference_size` so that a small CPU input keeps the same anchor
    /// shapes relative to the image (our interpretation; YOLOv5 itself runs autoanchor).
    #[config(default = 640)]
    pub anchor_reference_size: usize,
    /// BatchNorm epsilon (YOLOv5 sets 1e-3).
    #[config(default = 1e-3)]
    pub bn_eps: f64,
    /// BatchNorm momentum (YOLOv5 sets 0.03).
    #[config(default = 0.03)]
    pub bn_momentum: f64,
    /// Loss gains and target-assignment settings.
    pub loss: YoloLossConfig,
    /// Confidence threshold, IoU threshold and detection cap for inference.
    pub nms: NmsConfig,
}

impl YoloConfig {
    /// Reads and validates a config TOML.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, YoloError> {
        Self::load_with(path.as_ref(), &Overrides::default())
    }

    /// [`YoloConfig::load`] with its `extends` chain and `--set` overrides.
    pub fn load_with(path: &Path, overrides: &Overrides) -> Result<Self, YoloError> {
        let config: Self = config_file::load(path, overrides)
            .map_err(|e| YoloError::Parse { path: e.path, message: e.message })?;
        config.validate(&path.display().to_string())?;
        Ok(config)
    }

    /// Parses and validates a config from TOML text; `origin` names it in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, YoloError> {
        let config: Self = toml::from_str(text)
            .map_err(|e| YoloError::Parse { path: origin.into(), message: e.to_string() })?;
        config.validate(origin)?;
        Ok(config)
    }

    /// Checks that the values can make a detector; `origin` names the config in the error.
    pub fn validate(&self, origin: &str) -> Result<(), YoloError> {
        let fail = |message: String| Err(YoloError::Config { origin: origin.to_string(), message });
        if self.classes.is_empty() {
            return fail("`classes` is empty".into());
        }
        if let Some(i) = self.classes.iter().position(|c| c.trim().is_empty()) {
            return fail(format!("class {i} has an empty name"));
        }
        if !(self.depth_multiple > 0.0 && self.depth_multiple.is_finite()) {
            return fail(format!("depth_multiple must be > 0, got {}", self.depth_multiple));
        }
        if !(self.width_multiple > 0.0 && self.width_multiple.is_finite()) {
            return fail(format!("width_multiple must be > 0, got {}", self.width_multiple));
        }
        if self.input_size == 0 || !self.input_size.is_multiple_of(STRIDES[2]) {
            return fail(format!(
                "input_size must be a positive multiple of {}, got {}",
                STRIDES[2], self.input_size
            ));
        }
        if self.anchors.len() != STRIDES.len() {
            return fail(format!(
                "`anchors` needs {} rows (P3, P4, P5), got {}",
                STRIDES.len(),
                self.anchors.len()
            ));
        }
        if self.anchors.iter().flatten().any(|a| !(a.is_finite() && *a > 0.0)) {
            return fail("anchor sizes must be finite and > 0".into());
        }
        if self.anchor_reference_size == 0 {
            return fail("anchor_reference_size must be > 0".into());
        }
        if !(self.bn_eps > 0.0 && (0.0..=1.0).contains(&self.bn_momentum)) {
            return fail("bn_eps must be > 0 and bn_momentum in [0, 1]".into());
        }
        self.loss.validate().or_else(fail)?;
        self.nms.validate().or_else(fail)?;
        Ok(())
    }

    /// Number of classes `C`; the head predicts `5 + C` values per anchor.
    pub fn num_classes(&self) -> usize {
        self.classes.len()
    }

    /// YOLOv5 `make_divisible(c · width_multiple, 8)`.
    pub fn width(&self, channels: usize) -> usize {
        let scaled = channels as f64 * self.width_multiple;
        ((scaled / 8.0).ceil() as usize).max(1) * 8
    }

    /// YOLOv5 `max(round(n · depth_multiple), 1)` for a repeated block.
    pub fn depth(&self, repeats: usize) -> usize {
        if repeats > 1 { ((repeats as f64 * self.depth_multiple).round() as usize).max(1) } else { repeats }
    }

    /// Anchors in input pixels, scaled from `anchor_reference_size` to `input_size`.
    pub fn anchor_set(&self) -> AnchorSet {
        let scale = self.input_size as f32 / self.anchor_reference_size as f32;
        let mut anchors = [[[0.0f32; 2]; 3]; 3];
        for (level, row) in self.anchors.iter().take(3).enumerate() {
            for a in 0..3 {
                anchors[level][a] = [row[2 * a] * scale, row[2 * a + 1] * scale];
            }
        }
        AnchorSet::new(anchors, STRIDES.map(|s| s as f32))
    }

    /// Builds the detector on `device`.
    ///
    /// # Panics
    /// When the config does not pass [`YoloConfig::validate`]; configs read with
    /// [`YoloConfig::load`] are validated already.
    pub fn init(&self, device: &Device) -> Yolo {
        if let Err(e) = self.validate("<in-memory>") {
            panic!("{e}");
        }
        Yolo::new(self, device)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(text: &str) -> Result<YoloConfig, YoloError> {
        YoloConfig::from_toml_str(text, "test.toml")
    }

    #[test]
    fn shipped_configs_parse_and_scale_like_yolov5() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/model");
        let n = YoloConfig::load(root.join("yolo-n.toml")).unwrap();
        let s = YoloConfig::load(root.join("yolo-s.toml")).unwrap();
        let tiny = YoloConfig::load(root.join("yolo-tiny.toml")).unwrap();
        assert_eq!(n.num_classes(), 85);
        assert_eq!(n.classes[80..], ["board", "door", "mat", "robot", "trash bin"]);
        // yolov5n channels 16/32/64/128/256, yolov5s twice that; C3 repeats 3/6/9 -> 1/2/3.
        assert_eq!([64, 128, 1024].map(|c| n.width(c)), [16, 32, 256]);
        assert_eq!([64, 128, 1024].map(|c| s.width(c)), [32, 64, 512]);
        assert_eq!([3, 6, 9].map(|r| s.depth(r)), [1, 2, 3]);
        assert_eq!(tiny.input_size % 32, 0);
        assert!(tiny.input_size >= 160 && tiny.input_size <= 320);
    }

    #[test]
    fn anchors_scale_with_the_input() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/model");
        let mut c = YoloConfig::load(root.join("yolo-s.toml")).unwrap();
        assert_eq!(c.anchor_set().pixels(0, 0), [10.0, 13.0]);
        c.input_size = 320;
        assert_eq!(c.anchor_set().pixels(2, 2), [186.5, 163.0]);
    }

    #[test]
    fn bad_configs_are_named_errors() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/model");
        let good = std::fs::read_to_string(root.join("yolo-s.toml")).unwrap();
        let bad_size = good.replace("input_size = 640", "input_size = 100");
        assert_ne!(bad_size, good, "fixture must contain input_size = 640");
        let err = config(&bad_size).unwrap_err().to_string();
        assert!(err.contains("test.toml") && err.contains("multiple of 32"), "{err}");
        let err = config("name = 3").unwrap_err().to_string();
        assert!(err.starts_with("test.toml:"), "{err}");
    }
}
