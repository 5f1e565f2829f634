//! Checkpoint folders (docs/formats.md): `model.bpk` (Burnpack weights, burn-store) and `model.json`
//! (architecture, full config, class list, `other` rule, input normalisation, crop size, depth
//! encoding and free-form training metadata), so that the folder alone is enough to run
//! inference. Both files are written atomically, weights first: `model.json` appearing is the
//! commit point. `model.json` names the weights' size and FNV-1a checksum, so a damaged or
//! swapped weight file is refused by name.
//!
//! A training run folder (`best/`, `last/`, the metrics and the summary) is committed as one set
//! by its `manifest.json` ([`RUN_FORMAT`], written last by the trainers); a run folder given in
//! place of a checkpoint folder is read only when its manifest verifies.

use std::path::{Path, PathBuf};

use burn::store::{BurnpackStore, ModuleSnapshot};
use burn::tensor::Device;
use serde::{Deserialize, Serialize};

use crate::error::{ModelError, Result, write_atomic};
use crate::material::{InputSpec, MaterialModel, MaterialModelConfig, OtherRule};

pub const WEIGHTS_FILE: &str = "model.bpk";
pub const META_FILE: &str = "model.json";
pub const FORMAT: &str = "matmap-material-checkpoint/1";
/// The `format` of a training run folder's `manifest.json`.
pub const RUN_FORMAT: &str = "matmap-training-run/1";

/// The contents of `model.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckpointMeta {
    pub format: String,
    pub architecture: String,
    pub config: MaterialModelConfig,
    /// Copies of `config.classes` / `config.other` / `config.input`, for tools that read only these.
    pub classes: Vec<String>,
    pub other: OtherRule,
    pub input: InputSpec,
    pub weights: String,
    /// Size and FNV-1a of the weight file (absent in checkpoints of older versions, which load
    /// unchecked).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weights_check: Option<WeightsCheck>,
    /// Anything the trainer wants to keep (epochs, metrics, data, seed, ...).
    #[serde(default)]
    pub training: serde_json::Value,
}

/// The size and checksum of a checkpoint's weight file, as `model.json` records them.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WeightsCheck {
    pub bytes: u64,
    /// FNV-1a, 16 hex digits.
    pub fnv1a64: String,
}

impl WeightsCheck {
    /// Of the file at `path`.
    pub fn of(path: &Path) -> std::io::Result<Self> {
        let bytes = std::fs::read(path)?;
        Ok(WeightsCheck {
            bytes: bytes.len() as u64,
            fnv1a64: format!("{:016x}", matmap_data::manifest::fnv1a64(&bytes)),
        })
    }

    /// Whether `path` is the file this check describes; the error says what differs.
    pub fn verify(&self, path: &Path) -> std::result::Result<(), String> {
        let now = WeightsCheck::of(path).map_err(|e| e.to_string())?;
        if &now == self {
            Ok(())
        } else {
            Err(format!(
                "damaged or replaced: {} bytes with checksum {}, but model.json records {} bytes with {}",
                now.bytes, now.fnv1a64, self.bytes, self.fnv1a64
            ))
        }
    }
}

/// Writes `model` and its metadata into `dir` (created if needed).
pub fn save(
    dir: &Path,
    model: &MaterialModel,
    config: &MaterialModelConfig,
    training: serde_json::Value,
) -> Result<()> {
    if model.is_fused() {
        // Its parameters (conv biases, no BatchNorm) no longer match the config's layout.
        return Err(ModelError::Config(
            "a model folded by fuse_for_inference is inference-only and cannot be saved".into(),
        ));
    }
    std::fs::create_dir_all(dir).map_err(|e| ModelError::io(dir, e))?;
    if model.architecture() != config.arch {
        return Err(ModelError::Config(format!(
            "model is {} but config says {}",
            model.architecture().name(),
            config.arch.name()
        )));
    }
    let weights = dir.join(WEIGHTS_FILE);
    let tmp = dir.join(format!(".{WEIGHTS_FILE}.tmp{}", std::process::id()));
    let mut store = BurnpackStore::from_file(&tmp).auto_extension(false).overwrite(true);
    model.save_into(&mut store).map_err(|e| ModelError::parse(&tmp, e.to_string()))?;
    let check = WeightsCheck::of(&tmp).map_err(|e| ModelError::io(&tmp, e))?;
    std::fs::rename(&tmp, &weights).map_err(|e| ModelError::io(&weights, e))?;
    let meta = CheckpointMeta {
        format: FORMAT.to_string(),
        architecture: config.arch.name().to_string(),
        config: config.clone(),
        classes: config.classes.clone(),
        other: config.other.clone(),
        input: config.input.clone(),
        weights: WEIGHTS_FILE.to_string(),
        weights_check: Some(check),
        training,
    };
    let json = serde_json::to_vec_pretty(&meta)
        .map_err(|e| ModelError::parse(dir.join(META_FILE), e.to_string()))?;
    write_atomic(&dir.join(META_FILE), &json)
}

/// A training run folder stands for its kept model: when `dir` has no `model.json` but
/// `dir/best/model.json` exists, the checkpoint folder is `dir/best`; otherwise `dir` itself.
pub fn resolve_dir(dir: &Path) -> PathBuf {
    let best = dir.join("best");
    if !dir.join(META_FILE).is_file() && best.join(META_FILE).is_file() { best } else { dir.to_path_buf() }
}

/// For a run folder `dir` that [`resolve_dir`] turned into `resolved`: the run's manifest must
/// verify (the run finished, and nothing in it was replaced since). A checkpoint folder given
/// directly is not checked here.
pub fn verify_run_folder(dir: &Path, resolved: &Path) -> std::result::Result<(), matmap_data::DataError> {
    if resolved == dir { Ok(()) } else { matmap_data::manifest::verify(dir, RUN_FORMAT) }
}

/// Reads and checks `model.json` (of `dir`, or of a run folder's `best/`).
pub fn read_meta(dir: &Path) -> Result<CheckpointMeta> {
    let given = dir;
    let dir = &resolve_dir(dir);
    verify_run_folder(given, dir).map_err(|e| ModelError::Config(e.to_string()))?;
    let path = dir.join(META_FILE);
    let text = std::fs::read_to_string(&path).map_err(|e| ModelError::io(&path, e))?;
    // The format is checked before the fields, so that another checkpoint kind sharing the file
    // names (a detector) is named as such instead of failing on a missing field.
    let value: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| ModelError::parse(&path, e.to_string()))?;
    let format = value.get("format").and_then(|f| f.as_str()).unwrap_or("<none>");
    if format != FORMAT {
        let hint =
            if format == crate::yolo::checkpoint::DETECTOR_FORMAT { " (a detector checkpoint)" } else { "" };
        return Err(ModelError::parse(
            &path,
            format!("format `{format}`{hint}, expected `{FORMAT}` (a material classifier checkpoint)"),
        ));
    }
    let meta: CheckpointMeta =
        serde_json::from_value(value).map_err(|e| ModelError::parse(&path, e.to_string()))?;
    let consistent = meta.architecture == meta.config.arch.name()
        && meta.classes == meta.config.classes
        && meta.other == meta.config.other
        && meta.input == meta.config.input;
    if !consistent {
        return Err(ModelError::parse(&path, "architecture/classes/other/input disagree with config"));
    }
    meta.config.validate().map_err(|e| ModelError::parse(&path, e.to_string()))?;
    Ok(meta)
}

/// Loads the model a checkpoint folder describes.
pub fn load(dir: &Path, device: &Device) -> Result<(MaterialModel, CheckpointMeta)> {
    let meta = read_meta(dir)?;
    let dir = &resolve_dir(dir);
    let mut model = meta.config.init(device)?;
    let weights: PathBuf = dir.join(&meta.weights);
    if !weights.is_file() {
        return Err(ModelError::io(
            &weights,
            std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
        ));
    }
    if let Some(check) = &meta.weights_check {
        check.verify(&weights).map_err(|m| ModelError::parse(&weights, m))?;
    }
    let mut store = BurnpackStore::from_file(&weights).auto_extension(false).allow_partial(true);
    let result = model.load_from(&mut store).map_err(|e| ModelError::parse(&weights, e.to_string()))?;
    if !result.missing.is_empty() || !result.errors.is_empty() || !result.unused.is_empty() {
        let mut lines: Vec<String> = result.missing.iter().map(|(p, _)| format!("missing {p}")).collect();
        lines.extend(result.unused.iter().map(|p| format!("unexpected {p}")));
        lines.extend(result.errors.iter().map(|e| e.to_string()));
        return Err(ModelError::CheckpointMismatch { path: weights, message: lines.join("; ") });
    }
    Ok((model, meta))
}

/// Loads a checkpoint and fails unless it was saved with exactly `expected`; the error names
/// every differing config field.
pub fn load_expecting(
    dir: &Path,
    expected: &MaterialModelConfig,
    device: &Device,
) -> Result<(MaterialModel, CheckpointMeta)> {
    let meta = read_meta(dir)?;
    if &meta.config != expected {
        let a = serde_json::to_value(&meta.config).unwrap_or_default();
        let b = serde_json::to_value(expected).unwrap_or_default();
        let mut diffs = Vec::new();
        if let (Some(a), Some(b)) = (a.as_object(), b.as_object()) {
            for (k, va) in a {
                let vb = b.get(k).cloned().unwrap_or_default();
                if va != &vb {
                    diffs.push(format!("{k}: checkpoint {va}, requested {vb}"));
                }
            }
        }
        return Err(ModelError::CheckpointMismatch { path: dir.join(META_FILE), message: diffs.join("; ") });
    }
    load(dir, device)
}
