//! `matmap eval classify` and `matmap predict`: a checkpoint folder alone (weights, `model.json`
//! with the crop preprocessing it was trained with) scores a dataset or classifies one crop.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use burn::data::dataloader::DataLoader;
use burn::tensor::Device;
use matmap_data::crops::{
    CropBatch, CropBatcher, CropConfig, CropInput, CropIntrinsics, CropPreprocessor, DepthMap,
};
use matmap_data::image_io::{read_depth16, read_rgb};
use matmap_model::MaterialModel;
use matmap_model::checkpoint::{self, CheckpointMeta};
use serde::Serialize;

use crate::config::DataConfig;
use crate::data::{eval_loader, load_dataset};
use crate::error::{Result, TrainError};
use crate::learner::MaterialLearner;
use crate::metrics::Confusion;

/// Something that maps a batch to logits (the learner during training, a bare model after).
pub trait Logits {
    fn logits(&self, batch: CropBatch) -> burn::tensor::Tensor<2>;
}

impl Logits for MaterialLearner {
    fn logits(&self, batch: CropBatch) -> burn::tensor::Tensor<2> {
        self.model.forward(batch.rgb, batch.depth).logits
    }
}

impl Logits for MaterialModel {
    fn logits(&self, batch: CropBatch) -> burn::tensor::Tensor<2> {
        self.forward(batch.rgb, batch.depth).logits
    }
}

/// Confusion of argmax predictions over every batch of `loader` (the `other` rule is not
/// applied: Tables I/II score the classifier's own decision).
pub fn evaluate_loader<M: Logits>(
    model: &M,
    loader: &Arc<dyn DataLoader<CropBatch>>,
    classes: &[String],
) -> Result<Confusion> {
    let mut confusion = Confusion::new(classes.to_vec());
    for batch in loader.iter() {
        let batch = batch.map_err(|e| TrainError::Config(format!("loading a batch: {e}")))?;
        let targets = read_ints(batch.targets.clone().into_data())?;
        let predicted = read_ints(model.logits(batch).argmax(1).flatten::<1>(0, 1).into_data())?;
        for (t, p) in targets.into_iter().zip(predicted) {
            confusion.add(t as usize, p as usize);
        }
    }
    Ok(confusion)
}

fn read_ints(data: burn::tensor::TensorData) -> Result<Vec<i64>> {
    data.convert::<i64>()
        .try_to_vec::<i64>()
        .map_err(|e| TrainError::Config(format!("reading a tensor: {e:?}")))
}

/// The crop config a checkpoint was trained with (from `model.json`; shared with the mapper's
/// MCN stage through [`CropConfig::from_checkpoint_training`]).
pub fn training_crops(dir: &Path, meta: &CheckpointMeta) -> Result<CropConfig> {
    Ok(CropConfig::from_checkpoint_training(&meta.training, &dir.join(checkpoint::META_FILE))?)
}

pub fn load_checkpoint(dir: &Path, device: &Device) -> Result<(MaterialModel, CheckpointMeta, CropConfig)> {
    let (model, meta) = checkpoint::load(dir, device).map_err(|e| TrainError::invalid(dir, e.to_string()))?;
    let crops = training_crops(dir, &meta)?;
    Ok((model, meta, crops))
}

/// `matmap eval classify --json`.
#[derive(Debug, Clone, Serialize)]
pub struct ClassifyReport {
    pub checkpoint: PathBuf,
    pub data: PathBuf,
    pub format: String,
    pub samples: u64,
    pub accuracy: f64,
    pub macro_f1: f64,
    /// Per-class accuracy (recall); classes without samples are left out.
    pub per_class: BTreeMap<String, f64>,
    pub confusion: Confusion,
}

/// Scores a checkpoint on every sample of the dataset at `data` (format from `format`, else the
/// one the checkpoint was trained on).
pub fn eval_classify(
    checkpoint_dir: &Path,
    data: &Path,
    format: Option<&str>,
    device: &Device,
) -> Result<ClassifyReport> {
    let (model, meta, crops) = load_checkpoint(checkpoint_dir, device)?;
    let format = match format {
        Some(f) => f.to_string(),
        None => meta.training.get("data_format").and_then(|v| v.as_str()).unwrap_or("washington").to_string(),
    };
    let data_config = DataConfig {
        format: format.clone(),
        path: None,
        materials: None,
        validation_fraction: 0.5,
        frame_step: 1,
        max_per_class: None,
    };
    let loaded = load_dataset(data, &data_config)?;
    let all: Vec<usize> = (0..loaded.dataset.samples.len()).collect();
    let loader = eval_loader(&loaded.dataset, &all, &crops, device)?;
    let confusion = evaluate_loader(&model, &loader, &meta.classes)?;
    let per_class = meta
        .classes
        .iter()
        .enumerate()
        .filter_map(|(i, c)| confusion.class_accuracy(i).map(|a| (c.clone(), a)))
        .collect();
    Ok(ClassifyReport {
        checkpoint: checkpoint_dir.to_path_buf(),
        data: data.to_path_buf(),
        format,
        samples: confusion.total(),
        accuracy: confusion.accuracy(),
        macro_f1: confusion.macro_f1(),
        per_class,
        confusion,
    })
}

/// `matmap predict --json` (docs/formats.md): `{material, probabilities: {name → p}, logits: [..]}`.
#[derive(Debug, Clone, Serialize)]
pub struct PredictReport {
    /// The decided material, `other` when the top probability is below the threshold.
    pub material: String,
    pub confidence: f32,
    pub probabilities: BTreeMap<String, f32>,
    /// Logits in taxonomy order.
    pub logits: Vec<f32>,
}

/// Classifies one crop. `depth` is a 16-bit PNG in the units of the training dataset
/// (millimetres for Washington-layout data); only an `rgb_only` checkpoint may go without it
/// (the others would classify zeros as depth).
pub fn predict(
    checkpoint_dir: &Path,
    rgb: &Path,
    depth: Option<&Path>,
    device: &Device,
) -> Result<PredictReport> {
    let (model, meta, crops) = load_checkpoint(checkpoint_dir, device)?;
    if depth.is_none() && model.uses_depth() {
        return Err(TrainError::invalid(
            checkpoint_dir,
            "this checkpoint's network reads depth: give the crop's depth image (--depth)",
        ));
    }
    let format = meta.training.get("data_format").and_then(|v| v.as_str()).unwrap_or("washington");
    let rgb_img = read_rgb(rgb)?;
    let depth_map = match depth {
        Some(p) => {
            let d = read_depth16(p)?;
            if d.dimensions() != rgb_img.dimensions() {
                return Err(TrainError::invalid(
                    p,
                    format!("depth is {:?} but the RGB image is {:?}", d.dimensions(), rgb_img.dimensions()),
                ));
            }
            let units = crops.dataset_io(format).depth_units_per_metre.unwrap_or(1000.0);
            Some(DepthMap::from_depth16(&d, units))
        }
        None => None,
    };
    let (w, h) = rgb_img.dimensions();
    let input = CropInput {
        rgb: &rgb_img,
        depth: depth_map.as_ref(),
        mask: None,
        intrinsics: CropIntrinsics::centred(crops.intrinsics.focal_px, w as usize, h as usize),
        origin: rgb,
    };
    let prepared = CropPreprocessor::new(crops).prepare(input, None)?;
    let (rgb_t, depth_t, _) = CropBatcher::stack(&[&prepared], device);
    let decision = model
        .predict(rgb_t, depth_t, &meta.classes, &meta.other)
        .map_err(|e| TrainError::invalid(checkpoint_dir, e.to_string()))?
        .remove(0);
    Ok(PredictReport {
        material: decision.label,
        confidence: decision.confidence,
        probabilities: meta.classes.iter().cloned().zip(decision.probabilities).collect(),
        logits: decision.logits,
    })
}
