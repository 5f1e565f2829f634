//! Detector checkpoint folders, the detector's twin of the material checkpoint (docs/formats.md,
//! [`crate::checkpoint`]): `model.bpk` (Burnpack weights) and `model.json` (architecture, the
//! full [`YoloConfig`] with classes, input size, anchors and NMS settings, and free-form training
//! metadata), so that the folder alone runs the OBJ step of the paper's Algorithm 1 (§III-A).
//! Both files are written atomically, weights first: `model.json` appearing is the commit point.
//!
//! The two checkpoint kinds share file names, so `model.json` carries a `format` string and both
//! loaders check it before anything else: loading a material checkpoint as a detector (or the
//! reverse) is one error naming the file and both formats.

use std::path::{Path, PathBuf};

use burn::store::{BurnpackStore, ModuleSnapshot};
use burn::tensor::{Device, Tensor, TensorData};
use image::RgbImage;
use serde::{Deserialize, Serialize};

use super::batch::{Letterbox, image_to_chw};
use super::config::YoloConfig;
use super::decode::DetectedBox;
use super::error::YoloError;
use super::model::Yolo;
use crate::checkpoint::{META_FILE, WEIGHTS_FILE, WeightsCheck, resolve_dir, verify_run_folder};

/// The `format` of a detector's `model.json`.
pub const DETECTOR_FORMAT: &str = "matmap-detector-checkpoint/1";

/// The `architecture` of every detector checkpoint.
pub const ARCHITECTURE: &str = "yolov5";

/// The contents of a detector's `model.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DetectorMeta {
    /// Always [`DETECTOR_FORMAT`].
    pub format: String,
    /// Always [`ARCHITECTURE`].
    pub architecture: String,
    /// The full model config (classes, input size, anchors, loss, NMS).
    pub config: YoloConfig,
    /// Copy of `config.classes`, for tools that read only this.
    pub classes: Vec<String>,
    /// Copy of `config.input_size`.
    pub input_size: u32,
    /// The weight file, relative to the folder.
    pub weights: String,
    /// Size and FNV-1a of the weight file (absent in older checkpoints, which load unchecked).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weights_check: Option<WeightsCheck>,
    /// Anything the trainer wants to keep (epochs, mAP, data, seed, ...).
    #[serde(default)]
    pub training: serde_json::Value,
}

/// Writes `model` and its metadata into `dir` (created if needed).
pub fn save(
    dir: &Path,
    model: &Yolo,
    config: &YoloConfig,
    training: serde_json::Value,
) -> Result<(), YoloError> {
    config.validate(&dir.join(META_FILE).display().to_string())?;
    std::fs::create_dir_all(dir).map_err(|e| YoloError::io(dir, e))?;
    model.sync_running_stats();
    let weights = dir.join(WEIGHTS_FILE);
    let tmp = dir.join(format!(".{WEIGHTS_FILE}.tmp{}", std::process::id()));
    let mut store = BurnpackStore::from_file(&tmp).auto_extension(false).overwrite(true);
    model
        .save_into(&mut store)
        .map_err(|e| YoloError::Weights { path: tmp.clone(), message: e.to_string() })?;
    let check = WeightsCheck::of(&tmp).map_err(|e| YoloError::io(&tmp, e))?;
    std::fs::rename(&tmp, &weights).map_err(|e| YoloError::io(&weights, e))?;
    let meta = DetectorMeta {
        format: DETECTOR_FORMAT.to_string(),
        architecture: ARCHITECTURE.to_string(),
        config: config.clone(),
        classes: config.classes.clone(),
        input_size: config.input_size as u32,
        weights: WEIGHTS_FILE.to_string(),
        weights_check: Some(check),
        training,
    };
    let path = dir.join(META_FILE);
    let json = serde_json::to_vec_pretty(&meta).map_err(|e| YoloError::parse(&path, e.to_string()))?;
    crate::error::write_atomic(&path, &json).map_err(|e| YoloError::parse(&path, e.to_string()))
}

/// The `format` string of `<dir>/model.json`, if the file exists and is a JSON object with one.
fn format_of(dir: &Path) -> Option<String> {
    let dir = &resolve_dir(dir);
    let text = std::fs::read_to_string(dir.join(META_FILE)).ok()?;
    let value: serde_json::Value = serde_json::from_str(&text).ok()?;
    value.get("format")?.as_str().map(String::from)
}

/// Whether `dir` holds a detector checkpoint (its `model.json` has [`DETECTOR_FORMAT`]), so that
/// a tool given a folder can tell the two checkpoint kinds apart without an error.
pub fn is_detector_checkpoint(dir: &Path) -> bool {
    format_of(dir).as_deref() == Some(DETECTOR_FORMAT)
}

/// Reads and checks a detector's `model.json`.
pub fn read_meta(dir: &Path) -> Result<DetectorMeta, YoloError> {
    let given = dir;
    let dir = &resolve_dir(dir);
    verify_run_folder(given, dir).map_err(|e| YoloError::parse(given, e.to_string()))?;
    let path = dir.join(META_FILE);
    let text = std::fs::read_to_string(&path).map_err(|e| YoloError::io(&path, e))?;
    let value: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| YoloError::parse(&path, e.to_string()))?;
    match value.get("format").and_then(|f| f.as_str()) {
        Some(DETECTOR_FORMAT) => {}
        Some(other) => {
            let hint =
                if other == crate::checkpoint::FORMAT { " (a material classifier checkpoint)" } else { "" };
            return Err(YoloError::parse(
                &path,
                format!("format `{other}`{hint}, expected `{DETECTOR_FORMAT}` (a detector checkpoint)"),
            ));
        }
        None => {
            return Err(YoloError::parse(&path, format!("no `format` string, expected `{DETECTOR_FORMAT}`")));
        }
    }
    let meta: DetectorMeta =
        serde_json::from_value(value).map_err(|e| YoloError::parse(&path, e.to_string()))?;
    if meta.architecture != ARCHITECTURE {
        return Err(YoloError::parse(
            &path,
            format!("architecture `{}`, expected `{ARCHITECTURE}`", meta.architecture),
        ));
    }
    if meta.classes != meta.config.classes || meta.input_size as usize != meta.config.input_size {
        return Err(YoloError::parse(&path, "classes/input_size disagree with config"));
    }
    meta.config.validate(&path.display().to_string())?;
    Ok(meta)
}

/// Loads the detector a checkpoint folder describes.
pub fn load(dir: &Path, device: &Device) -> Result<(Yolo, DetectorMeta), YoloError> {
    let meta = read_meta(dir)?;
    let dir = &resolve_dir(dir);
    let mut model = meta.config.init(device);
    let weights: PathBuf = dir.join(&meta.weights);
    if !weights.is_file() {
        return Err(YoloError::io(
            &weights,
            std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
        ));
    }
    if let Some(check) = &meta.weights_check {
        check.verify(&weights).map_err(|message| YoloError::Weights { path: weights.clone(), message })?;
    }
    let mut store = BurnpackStore::from_file(&weights).auto_extension(false).allow_partial(true);
    let result = model
        .load_from(&mut store)
        .map_err(|e| YoloError::Weights { path: weights.clone(), message: e.to_string() })?;
    if !result.missing.is_empty() || !result.errors.is_empty() || !result.unused.is_empty() {
        let mut lines: Vec<String> = result.missing.iter().map(|(p, _)| format!("missing {p}")).collect();
        lines.extend(result.unused.iter().map(|p| format!("unexpected {p}")));
        lines.extend(result.errors.iter().map(|e| e.to_string()));
        return Err(YoloError::Weights {
            path: weights,
            message: format!("weights do not match the detector: {}", lines.join("; ")),
        });
    }
    Ok((model, meta))
}

/// Detections in source-image pixels for each image: letterbox to the checkpoint's input size,
/// [`Yolo::detect`] with the checkpoint's anchors and NMS settings, and boxes mapped back with
/// [`Letterbox::bbox_to_source`]. Images may differ in size; they run as one batch.
pub fn detect_images(
    model: &Yolo,
    meta: &DetectorMeta,
    images: &[RgbImage],
    device: &Device,
) -> Vec<Vec<DetectedBox>> {
    if images.is_empty() {
        return Vec::new();
    }
    let s = meta.config.input_size;
    let boxes: Vec<Letterbox> =
        images.iter().map(|im| Letterbox::new(im.width(), im.height(), s as u32)).collect();
    let mut pixels = Vec::with_capacity(images.len() * 3 * s * s);
    for (image, lb) in images.iter().zip(&boxes) {
        pixels.extend(image_to_chw(&lb.apply(image)));
    }
    let input = Tensor::from_data(TensorData::new(pixels, [images.len(), 3, s, s]), device);
    let detections = model.detect(input, &meta.config.anchor_set(), &meta.config.nms);
    detections
        .into_iter()
        .zip(&boxes)
        .map(|(dets, lb)| {
            dets.into_iter().map(|d| DetectedBox { bbox: lb.bbox_to_source(d.bbox), ..d }).collect()
        })
        .collect()
}

/// [`detect_images`] for one image.
pub fn detect_image(model: &Yolo, meta: &DetectorMeta, rgb: &RgbImage, device: &Device) -> Vec<DetectedBox> {
    detect_images(model, meta, std::slice::from_ref(rgb), device).pop().unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiny() -> YoloConfig {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/model");
        let mut c = YoloConfig::load(root.join("yolo-tiny.toml")).unwrap();
        c.input_size = 64;
        c.nms.conf_threshold = 0.0;
        c.nms.max_detections = 5;
        c
    }

    #[test]
    fn save_load_round_trip_gives_identical_outputs() {
        let dir = tempfile::tempdir().unwrap();
        let device = Device::flex();
        let config = tiny();
        let model = config.init(&device);
        save(dir.path(), &model, &config, serde_json::json!({"epochs": 2})).unwrap();
        assert!(is_detector_checkpoint(dir.path()));
        let (loaded, meta) = load(dir.path(), &device).unwrap();
        assert_eq!(meta.classes, config.classes);
        assert_eq!((meta.input_size, meta.training["epochs"].as_u64()), (64, Some(2)));
        let x = Tensor::<4>::random([1, 3, 64, 64], burn::tensor::Distribution::Default, &device);
        for (a, b) in model.forward(x.clone()).into_iter().zip(loaded.forward(x)) {
            let (a, b) =
                (a.into_data().try_to_vec::<f32>().unwrap(), b.into_data().try_to_vec::<f32>().unwrap());
            assert_eq!(a, b);
        }
        // Detections of a non-square image come back in its own pixels.
        let rgb = RgbImage::from_fn(96, 48, |x, y| image::Rgb([(x * 2) as u8, (y * 5) as u8, 90]));
        let dets = detect_image(&loaded, &meta, &rgb, &device);
        assert_eq!(dets, detect_image(&model, &meta, &rgb, &device));
        assert_eq!(dets.len(), 5);
        for d in &dets {
            assert!(d.bbox[0] >= 0.0 && d.bbox[2] <= 96.0 && d.bbox[1] >= 0.0 && d.bbox[3] <= 48.0, "{d:?}");
        }
    }

    #[test]
    fn material_checkpoint_is_not_a_detector() {
        let dir = tempfile::tempdir().unwrap();
        let text = format!("{{\"format\": \"{}\", \"architecture\": \"cafn\"}}", crate::checkpoint::FORMAT);
        std::fs::write(dir.path().join(META_FILE), text).unwrap();
        assert!(!is_detector_checkpoint(dir.path()));
        let err = load(dir.path(), &Device::flex()).unwrap_err().to_string();
        assert!(err.contains("model.json"), "{err}");
        assert!(err.contains(crate::checkpoint::FORMAT) && err.contains(DETECTOR_FORMAT), "{err}");
        assert!(!is_detector_checkpoint(&dir.path().join("missing")));
    }

    #[test]
    fn detector_checkpoint_is_not_a_material_model() {
        let dir = tempfile::tempdir().unwrap();
        let device = Device::flex();
        let config = tiny();
        save(dir.path(), &config.init(&device), &config, serde_json::Value::Null).unwrap();
        let err = crate::checkpoint::load(dir.path(), &device).unwrap_err().to_string();
        assert!(err.contains("model.json"), "{err}");
        assert!(err.contains(crate::checkpoint::FORMAT) && err.contains(DETECTOR_FORMAT), "{err}");
    }

    #[test]
    fn missing_weights_and_edited_meta_are_named() {
        let dir = tempfile::tempdir().unwrap();
        let device = Device::flex();
        let config = tiny();
        save(dir.path(), &config.init(&device), &config, serde_json::Value::Null).unwrap();
        let meta_path = dir.path().join(META_FILE);
        let text = std::fs::read_to_string(&meta_path).unwrap();
        let mut edited: serde_json::Value = serde_json::from_str(&text).unwrap();
        edited["input_size"] = 96.into();
        std::fs::write(&meta_path, edited.to_string()).unwrap();
        let err = load(dir.path(), &device).unwrap_err().to_string();
        assert!(err.contains("model.json") && err.contains("disagree"), "{err}");
        std::fs::write(&meta_path, text).unwrap();
        std::fs::remove_file(dir.path().join(WEIGHTS_FILE)).unwrap();
        let err = load(dir.path(), &device).unwrap_err().to_string();
        assert!(err.contains("model.bpk"), "{err}");
    }
}
