//! `configs/demo/*.toml`: which world, which training configs, which maps of the held-out
//! sequence. Paths are relative to the demo config's own folder, like the training configs'.

use std::path::{Path, PathBuf};

use matmap_data::config_file::{self, Overrides};
use matmap_eval::map_folder::MapAlignment;
use serde::{Deserialize, Serialize};

use crate::error::{PipelineError, Result};

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DemoConfig {
    pub name: String,
    /// Synthetic world config (`matmap synth --config`).
    pub synth: PathBuf,
    /// Seed of the training rooms (crops + YOLO set).
    pub train_seed: u64,
    /// Seed of the held-out test room and its sequence (must differ from `train_seed`).
    pub test_seed: u64,
    /// Training rooms wear only the materials' `patterns`, the test room only their
    /// `held_out_patterns` (`textures.split`), so the test measures unseen surfaces. Default true.
    #[serde(default = "yes")]
    pub held_out_textures: bool,
    /// Crop rooms of the held-out world (its crop and YOLO sets); half the training rooms when
    /// absent. Fixing it keeps the held-out sets the same when the training rooms change.
    #[serde(default)]
    pub held_out_rooms: Option<usize>,
    pub detector: TrainStage,
    pub classifier: ClassifierStage,
    pub export: ExportStage,
    pub mapping: MappingStage,
    pub maps: Vec<MapRunConfig>,
    pub eval: EvalStage,
    pub topdown: TopDownStage,
}

fn yes() -> bool {
    true
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainStage {
    pub config: PathBuf,
    /// Overrides the training config's epoch count (the CI config trains one epoch).
    pub epochs: Option<usize>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClassifierStage {
    pub config: PathBuf,
    pub epochs: Option<usize>,
    /// Folds of the cross-validation (instance-disjoint on the Washington-layout crops); 0 skips
    /// the stage, which costs about one training of the classifier.
    pub folds: usize,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExportStage {
    /// Fixed batch of the ONNX graph.
    pub batch: usize,
    /// Where to look for ONNX Runtime when `ORT_DYLIB_PATH` is not set (relative to the working
    /// directory: `scripts/setup.sh` unpacks the wheel there).
    pub ort_cache: PathBuf,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MappingStage {
    pub config: PathBuf,
    pub slam: PathBuf,
    /// Detector confidence threshold (overrides the checkpoint's).
    pub detector_conf: Option<f32>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PosesFrom {
    Slam,
    GroundTruth,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DetectionsFrom {
    /// The trained detector + classifier (the paper's pipeline).
    Checkpoints,
    /// The synthetic ground-truth boxes and materials (`detections.jsonl`): a reference.
    GroundTruth,
    /// The ground-truth boxes with the trained classifier's materials: the classifier without
    /// the detector's errors.
    GroundTruthBoxes,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapRunConfig {
    /// Folder name under `<out>/maps/`; the first run is also copied to `<out>/map`.
    pub name: String,
    pub poses: PosesFrom,
    pub detections: DetectionsFrom,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalStage {
    pub voxel: f32,
    pub frame_stride: usize,
    pub align: MapAlignment,
    /// RPE pose-pair distance in seconds.
    pub rpe_delta_s: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TopDownStage {
    pub size_px: u32,
    pub max_height_m: Option<f32>,
}

impl DemoConfig {
    pub fn load(path: &Path) -> Result<DemoConfig> {
        Self::load_with(path, &Overrides::default())
    }

    /// [`DemoConfig::load`] with its `extends` chain and `--set` overrides.
    pub fn load_with(path: &Path, overrides: &Overrides) -> Result<DemoConfig> {
        let mut c: DemoConfig = config_file::load(path, overrides)?;
        let dir = path.parent().unwrap_or(Path::new("."));
        for p in [
            &mut c.synth,
            &mut c.detector.config,
            &mut c.classifier.config,
            &mut c.mapping.config,
            &mut c.mapping.slam,
        ] {
            *p = dir.join(&*p);
        }
        let bad = |m: String| PipelineError::invalid(path, m);
        if c.train_seed == c.test_seed {
            return Err(bad("train_seed and test_seed must differ: the test room is held out".into()));
        }
        if c.held_out_rooms == Some(0) {
            return Err(bad("held_out_rooms must be at least 1".into()));
        }
        if c.classifier.folds == 1 {
            return Err(bad("classifier.folds must be 0 (no cross-validation) or at least 2, got 1".into()));
        }
        if c.maps.is_empty() {
            return Err(bad("no [[maps]]: at least one map of the test sequence is needed".into()));
        }
        for (i, m) in c.maps.iter().enumerate() {
            if m.name.is_empty() || m.name.contains(['/', '\\']) || m.name.starts_with('.') {
                return Err(bad(format!("maps[{i}].name `{}` must be a plain folder name", m.name)));
            }
            if c.maps[..i].iter().any(|o| o.name == m.name) {
                return Err(bad(format!("maps[{i}].name `{}` is used twice", m.name)));
            }
        }
        if c.export.batch == 0 || [c.detector.epochs, c.classifier.epochs].contains(&Some(0)) {
            return Err(bad("export.batch and epochs must be at least 1".into()));
        }
        Ok(c)
    }
}
