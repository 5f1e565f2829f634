//! The MCN stage from a material checkpoint (paper §III-B and Algorithm 1: every OBJ box is
//! cropped from the RGB and the aligned depth image and classified by the CAFN).
//!
//! The crops are prepared with the checkpoint's own training preprocessing (`training.crops` of
//! its `model.json`, [`CropConfig::from_checkpoint_training`]), exactly as `matmap predict` does;
//! augmentation is off. The detector boxes carry no mask, so the whole box is the object. The
//! `other` rule (paper §IV-A) uses the checkpoint's threshold.

use std::path::{Path, PathBuf};

use burn::tensor::Device;
use matmap_data::Material;
use matmap_data::crops::{CropBatcher, CropConfig, CropPreprocessor, FrameCrop, PreparedCrop};
use matmap_model::MaterialModel;
use matmap_model::checkpoint::{self, CheckpointMeta};
use matmap_model::material::Prediction;
use matmap_model::yolo::checkpoint::is_detector_checkpoint;
use rayon::prelude::*;

use crate::error::{PerceptionError, Result};

/// A material classifier checkpoint ready for inference (BatchNorm folded into the
/// convolutions, `MaterialModel::fuse_for_inference`).
pub struct MaterialClassifier {
    model: MaterialModel,
    meta: CheckpointMeta,
    preprocessor: CropPreprocessor,
    /// Taxonomy index of each of the model's output classes.
    taxonomy: Vec<usize>,
    dir: PathBuf,
}

/// The material of one crop in taxonomy terms.
#[derive(Debug, Clone, PartialEq)]
pub struct MaterialDecision {
    /// The top class, or [`Material::Other`] when its probability is below the threshold.
    pub material: Material,
    /// Softmax probabilities over [`Material::WITH_OTHER`] (11 entries; classes the model does
    /// not predict, `other` included, are 0).
    pub probs: Vec<f32>,
}

impl MaterialClassifier {
    /// Loads the checkpoint folder `dir` (`model.json` + `model.bpk` from `matmap train`) on
    /// `device`. A detector checkpoint, a folder without a checkpoint, or a `model.json` whose
    /// classes are not taxonomy materials is one error naming the folder.
    pub fn open(dir: &Path, device: &Device) -> Result<Self> {
        if !dir.is_dir() {
            return Err(PerceptionError::invalid(
                dir,
                "not a folder (expected a material classifier checkpoint)",
            ));
        }
        if is_detector_checkpoint(dir) {
            return Err(PerceptionError::invalid(
                dir,
                "this is a detector (YOLO) checkpoint, not a material classifier checkpoint",
            ));
        }
        let (model, meta) = checkpoint::load(dir, device)
            .map_err(|e| PerceptionError::invalid(dir, format!("material classifier checkpoint: {e}")))?;
        let meta_path = dir.join(checkpoint::META_FILE);
        let crops = CropConfig::from_checkpoint_training(&meta.training, &meta_path)?;
        if crops.crop_size != meta.input.crop_size || crops.depth.channels() != meta.input.depth_channels {
            return Err(PerceptionError::invalid(
                &meta_path,
                format!(
                    "input says {}px crops with {} depth channels but training.crops says {}px with {}",
                    meta.input.crop_size,
                    meta.input.depth_channels,
                    crops.crop_size,
                    crops.depth.channels()
                ),
            ));
        }
        let taxonomy = taxonomy_indices(&meta, &meta_path)?;
        // Inference only: BatchNorm folded into the convolutions gives the eval-mode output
        // (tests/fuse.rs in matmap-model: relative error < 1e-4) without flex's four
        // BatchNorm passes per layer.
        Ok(MaterialClassifier {
            model: model.fuse_for_inference(),
            meta,
            preprocessor: CropPreprocessor::new(crops),
            taxonomy,
            dir: dir.to_path_buf(),
        })
    }

    pub fn meta(&self) -> &CheckpointMeta {
        &self.meta
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Classifies every crop in one batched forward pass. `origin` names the frame in errors.
    pub fn classify(
        &self,
        crops: &[FrameCrop],
        origin: &Path,
        device: &Device,
    ) -> Result<Vec<MaterialDecision>> {
        if crops.is_empty() {
            return Ok(Vec::new());
        }
        let prepared: Vec<PreparedCrop> = crops
            .par_iter()
            .map(|c| self.preprocessor.prepare(c.input(origin), None))
            .collect::<std::result::Result<_, _>>()?;
        let refs: Vec<&PreparedCrop> = prepared.iter().collect();
        let (rgb, depth, _) = CropBatcher::stack(&refs, device);
        let predictions = self
            .model
            .predict(rgb, depth, &self.meta.classes, &self.meta.other)
            .map_err(|e| PerceptionError::invalid(&self.dir, e.to_string()))?;
        Ok(predictions.iter().map(|p| self.decision(p)).collect())
    }

    /// A prediction in taxonomy terms: its material, and its softmax row spread onto the 11
    /// taxonomy entries.
    fn decision(&self, p: &Prediction) -> MaterialDecision {
        let row = &p.probabilities;
        let material = match self.taxonomy.get(p.index) {
            Some(&t) => Material::WITH_OTHER[t],
            None => Material::Other,
        };
        let mut probs = vec![0.0; Material::WITH_OTHER.len()];
        for (&t, &v) in self.taxonomy.iter().zip(row) {
            probs[t] = v;
        }
        MaterialDecision { material, probs }
    }
}

/// The taxonomy index of each class of the checkpoint; its `other` label must be `other`.
fn taxonomy_indices(meta: &CheckpointMeta, meta_path: &Path) -> Result<Vec<usize>> {
    if meta.other.label.parse::<Material>().ok() != Some(Material::Other) {
        return Err(PerceptionError::invalid(
            meta_path,
            format!("other.label is `{}`, expected `other`", meta.other.label),
        ));
    }
    meta.classes
        .iter()
        .map(|c| match c.parse::<Material>() {
            Ok(m) if Material::CLASSES.contains(&m) => Ok(m.index() as usize),
            _ => Err(PerceptionError::invalid(
                meta_path,
                format!("class `{c}` is not one of the taxonomy's ten materials"),
            )),
        })
        .collect()
}
