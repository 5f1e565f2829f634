//! The demo's stage records, `stages/<stage>.json` (docs/formats.md): the figures each stage
//! hands on to `summary.md`, typed, so that a resumed demo reads back exactly what a fresh one
//! would have kept. Floats that can be undefined (an accuracy over no samples, an AP without
//! ground truth) are `Option`s: JSON has no NaN.

use std::path::PathBuf;

use matmap_data::profile::Profile;
use serde::{Deserialize, Serialize};

use super::config::{DetectionsFrom, PosesFrom};

/// A finite value, or `None`.
pub fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// One record file: the stage's figures and its wall time.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StageRecord<T> {
    pub seconds: f64,
    #[serde(flatten)]
    pub figures: T,
}

/// Stage `world`: what the synthetic world wrote for training and for the held-out test room.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct WorldRecord {
    pub synth_config: PathBuf,
    pub train_seed: u64,
    pub test_seed: u64,
    /// Washington-layout views, object instances and categories of the training rooms.
    pub crop_views: usize,
    pub crop_instances: usize,
    pub crop_categories: usize,
    /// The YOLO set of the training rooms.
    pub yolo_train_images: usize,
    pub yolo_val_images: usize,
    pub yolo_boxes: usize,
    /// The held-out sequence.
    pub test_frames: usize,
    pub test_objects: usize,
    pub test_width: u32,
    pub test_height: u32,
    /// The held-out world's crop views and YOLO images (scored, never trained on).
    #[serde(default)]
    pub test_crop_views: usize,
    #[serde(default)]
    pub test_yolo_images: usize,
    /// Where the textures came from (`synth.json` has the file of every one).
    pub textures_found: usize,
    pub textures_missing: usize,
    /// The folder searched for GIMP patterns (`textures.gimp_dir`) and whether it was used.
    #[serde(default)]
    pub textures_dir: String,
    #[serde(default)]
    pub textures_enabled: bool,
    /// The test room wore only textures the training rooms did not.
    #[serde(default)]
    pub held_out_textures: bool,
    pub sequence_wall_s: f64,
}

impl WorldRecord {
    /// Which textures the world wore, in words (the demo prints it and its summary states it).
    pub fn texture_source(&self) -> String {
        let source = if !self.textures_enabled {
            "procedural only (textures.use_gimp = false)".into()
        } else if self.textures_found == 0 {
            format!(
                "procedural only: no GIMP pattern found in {} (scripts/setup.sh installs gimp-data and gimp-data-extras)",
                self.textures_dir
            )
        } else if self.textures_missing > 0 {
            format!(
                "{} GIMP photo textures from {}, {} named in the config not found (procedural stand-ins)",
                self.textures_found, self.textures_dir, self.textures_missing
            )
        } else {
            format!("{} GIMP photo textures from {}", self.textures_found, self.textures_dir)
        };
        if self.held_out_textures && self.textures_enabled && self.textures_found > 0 {
            source + "; the test room wears only held-out patterns, unseen in training"
        } else {
            source
        }
    }
}

/// Stage `detector`.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct DetectorRecord {
    pub name: String,
    pub epochs: usize,
    /// Epochs trained (fewer than `epochs` after early stopping) and the one kept as `best/`.
    #[serde(default)]
    pub epochs_completed: usize,
    #[serde(default)]
    pub best_epoch: usize,
    pub train_images: usize,
    pub map50: Option<f64>,
    pub map50_95: Option<f64>,
    /// On the held-out world's YOLO set (`held-out.json`).
    #[serde(default)]
    pub held_out_map50: Option<f64>,
    #[serde(default)]
    pub held_out_map50_95: Option<f64>,
    #[serde(default)]
    pub held_out_images: usize,
    pub images_per_second: Option<f64>,
    pub checkpoint: PathBuf,
}

/// Stage `classifier`.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct ClassifierRecord {
    pub name: String,
    pub architecture: String,
    pub epochs: usize,
    /// Epochs trained (fewer than `epochs` after early stopping) and the one kept as `best/`.
    #[serde(default)]
    pub epochs_completed: usize,
    #[serde(default)]
    pub best_epoch: usize,
    /// The validation metric that chose `best_epoch` (records without it: accuracy, the default).
    #[serde(default)]
    pub best_metric: matmap_train::early_stopping::ValidMetric,
    pub train_samples: usize,
    pub valid_samples: usize,
    pub valid_accuracy: Option<f64>,
    pub valid_macro_f1: Option<f64>,
    /// On the held-out world's crops (`held-out.json`, `held-out-confusion.png`).
    #[serde(default)]
    pub held_out_accuracy: Option<f64>,
    #[serde(default)]
    pub held_out_macro_f1: Option<f64>,
    #[serde(default)]
    pub held_out_samples: usize,
    #[serde(default)]
    pub held_out_per_class: Vec<(String, f64)>,
    pub images_per_second: Option<f64>,
    pub checkpoint: PathBuf,
}

/// One fold of the cross-validation.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct FoldRecord {
    pub fold: usize,
    pub accuracy: Option<f64>,
    pub macro_f1: Option<f64>,
    pub samples: usize,
}

/// Stage `cv`.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct CvRecord {
    pub method: String,
    pub folds: Vec<FoldRecord>,
    /// The merged report (`cv/report.md`).
    pub report_md: String,
}

/// Stage `export`.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct ExportRecord {
    pub onnx: PathBuf,
    pub bytes: usize,
    pub opset: Option<i64>,
    pub batch: usize,
    pub nodes: usize,
    pub architecture: String,
    /// The ONNX Runtime comparison, when its library was found.
    pub check: Option<OrtCheck>,
    /// Why the comparison was skipped.
    pub check_skipped: Option<String>,
}

#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct OrtCheck {
    pub max_abs_diff: f64,
    pub tolerance: f64,
}

/// Trajectory errors of one map against the sequence's ground truth.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct TrajectoryRecord {
    pub ate_rmse: Option<f64>,
    /// `None` when the sequence is shorter than the RPE interval.
    pub rpe_translation_rmse: Option<f64>,
    pub rpe_rotation_rmse_deg: Option<f64>,
}

/// Per-material map scores (the paper's Table IV row).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct MaterialRecord {
    pub material: String,
    pub gt_objects: usize,
    pub iou: Option<f64>,
    pub ap25: Option<f64>,
}

/// Map scores of one map against the ground truth.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct MapScoresRecord {
    pub detected_objects: usize,
    pub gt_objects: usize,
    pub mean_iou: Option<f64>,
    pub coverage: Option<f64>,
    pub map25_material: Option<f64>,
    pub map50_material: Option<f64>,
    /// Material accuracy on covered object voxels, the same points labelled perfectly, and the
    /// share of map voxels on ground-truth surface (docs/evaluation.md).
    #[serde(default)]
    pub material_accuracy: Option<f64>,
    #[serde(default)]
    pub ceiling_mean_iou: Option<f64>,
    #[serde(default)]
    pub geometric_agreement: Option<f64>,
    pub per_material: Vec<MaterialRecord>,
}

/// One map of the held-out sequence.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MapRunRecord {
    pub name: String,
    pub poses: PosesFrom,
    pub detections: DetectionsFrom,
    pub frames: usize,
    pub frames_without_pose: usize,
    pub keyframes: usize,
    pub points: usize,
    pub objects: usize,
    pub profile: Profile,
    pub trajectory: Option<TrajectoryRecord>,
    pub map: Option<MapScoresRecord>,
    /// Why the map could not be scored (SLAM lost track, too few poses to align).
    pub eval_error: Option<String>,
}

/// The top-down picture of the demo's map.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct TopDownRecord {
    pub metres_per_pixel: f64,
    pub points_drawn: usize,
    /// Materials drawn, with their point counts.
    pub materials: Vec<(String, usize)>,
    /// The frame it is drawn in.
    pub frame: String,
}

/// Stage `maps`.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct MapsRecord {
    pub runs: Vec<MapRunRecord>,
    pub topdown: TopDownRecord,
}

/// Stage `summary`.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct SummaryRecord {
    pub summary: PathBuf,
}

/// Every stage's record, as the summary reads them.
#[derive(Debug, Clone, Default)]
pub struct DemoRecords {
    pub seconds: Vec<(&'static str, f64)>,
    pub world: WorldRecord,
    pub detector: DetectorRecord,
    pub classifier: ClassifierRecord,
    /// `None` where the config skips cross-validation (`classifier.folds = 0`).
    pub cv: Option<CvRecord>,
    pub export: ExportRecord,
    pub maps: MapsRecord,
}
