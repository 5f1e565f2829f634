//! A Burn `Dataset` of preprocessed crops over a [`MaterialDataset`] and one index list of a
//! [`Split`](crate::sample::Split) (its `train`, `validate` or `test`).
//!
//! Error policy: [`CropDataset::new`] checks every sample up front — index in range,
//! label one of the ten classes, each file present with a readable header of the right kind
//! (8-bit RGB, 16-bit depth, 8-bit mask) and RGB/depth/mask of the same size — and returns the
//! first problem as one error naming the file. What can only be seen when decoding the whole file
//! (a truncated body) comes out of `Dataset::get` as an `Err` naming the file; Burn's loader
//! threads forward it to the iterator as `Err` (they do not panic), and burn-train's learner stops
//! the run with it.
//!
//! Augmentation is reproducible: item `i` in epoch `e` uses the RNG of
//! `(augment_seed ⊕ hash(dataset format), e, sample index)` (the format keeps two datasets
//! composed into one loader, e.g. with Burn's `ComposedDataset`, on separate streams). The epoch of an item is the number of times it has been
//! fetched before (every item is fetched exactly once per pass), so it needs no hook into the
//! training loop and does not depend on loader threads; [`CropDataset::set_epoch`] sets it for a
//! resumed run.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use rayon::prelude::*;

use super::augment::item_rng;
use super::config::{CropConfig, DatasetIo};
use super::depth_map::{CropIntrinsics, DepthMap};
use super::preprocess::{CropInput, CropPreprocessor, PreparedCrop};
use super::validate::{FileRole, check_header};
use crate::error::{DataError, Result};
use crate::image_io::{read_depth16, read_mask, read_rgb};
use crate::sample::MaterialDataset;
use crate::taxonomy::Material;

/// One loaded, preprocessed crop with its label.
#[derive(Debug, Clone, PartialEq)]
pub struct CropItem {
    pub crop: PreparedCrop,
    /// Taxonomy index of the material (0..10).
    pub target: usize,
    /// Index of the sample in [`MaterialDataset::samples`].
    pub sample: usize,
}

/// Whether items are augmented.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CropMode {
    /// Augmentation on (when `augment.enabled`), seeded by `loader.augment_seed`.
    Train,
    /// No augmentation: validation, test, inference.
    Eval,
}

/// A sample whose files passed the up-front checks.
#[derive(Debug, Clone)]
struct CropSource {
    sample: usize,
    rgb: PathBuf,
    depth: Option<PathBuf>,
    mask: Option<PathBuf>,
    intrinsics: CropIntrinsics,
    target: usize,
}

/// Preprocessed RGB-D material crops (see the module docs for the error and seeding policy).
/// Clones share the fetch counters, so a clone kept outside a loader sees the same epochs.
#[derive(Clone)]
pub struct CropDataset {
    sources: Arc<Vec<CropSource>>,
    preprocessor: CropPreprocessor,
    io: DatasetIo,
    mode: CropMode,
    /// `augment_seed` mixed with the dataset's format name.
    seed: u64,
    /// Per item, how many times it has been fetched: the epoch of its next augmentation.
    fetches: Arc<Vec<AtomicU64>>,
}

impl std::fmt::Debug for CropDataset {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CropDataset").field("len", &self.sources.len()).field("mode", &self.mode).finish()
    }
}

impl CropDataset {
    /// Checks and indexes `indices` of `dataset` (see the module docs for what is checked).
    pub fn new(
        dataset: &MaterialDataset,
        indices: &[usize],
        config: &CropConfig,
        mode: CropMode,
    ) -> Result<Self> {
        let root = dataset.root.as_path();
        config.validate(Path::new("crop config"))?;
        if indices.is_empty() {
            return Err(DataError::format(
                root,
                format!("empty split: no `{}` samples to load", dataset.format),
            ));
        }
        if let Some(&bad) = indices.iter().find(|&&i| i >= dataset.samples.len()) {
            return Err(DataError::format(
                root,
                format!("split index {bad} out of range: the dataset has {} samples", dataset.samples.len()),
            ));
        }
        let io = config.dataset_io(&dataset.format);
        let has_depth = indices.iter().any(|&i| dataset.samples[i].depth.is_some());
        if has_depth && io.depth_units_per_metre.is_none() {
            return Err(DataError::format(
                root,
                format!(
                    "dataset `{0}` has depth images but the crop config has no datasets.{0}.depth_units_per_metre",
                    dataset.format
                ),
            ));
        }
        let checked: Vec<Result<CropSource>> =
            indices.par_iter().map(|&i| check_sample(dataset, i, &io, config)).collect();
        let mut sources = Vec::with_capacity(checked.len());
        let mut first_error = None;
        let mut errors = 0usize;
        for r in checked {
            match r {
                Ok(s) => sources.push(s),
                Err(e) => {
                    errors += 1;
                    first_error.get_or_insert(e);
                }
            }
        }
        if let Some(e) = first_error {
            return Err(if errors > 1 { with_more(e, errors - 1) } else { e });
        }
        let fetches = Arc::new((0..sources.len()).map(|_| AtomicU64::new(0)).collect());
        Ok(CropDataset {
            sources: Arc::new(sources),
            preprocessor: CropPreprocessor::new(config.clone()),
            io,
            mode,
            seed: config.loader.augment_seed ^ fnv1a(dataset.format.as_bytes()),
            fetches,
        })
    }

    pub fn len(&self) -> usize {
        self.sources.len()
    }

    pub fn is_empty(&self) -> bool {
        self.sources.is_empty()
    }

    pub fn mode(&self) -> CropMode {
        self.mode
    }

    pub fn config(&self) -> &CropConfig {
        &self.preprocessor.config
    }

    /// Labels of the items in order (for class weights and reports, without loading images).
    pub fn targets(&self) -> Vec<usize> {
        self.sources.iter().map(|s| s.target).collect()
    }

    /// Makes the next fetch of every item use augmentation epoch `epoch` (resuming a run).
    pub fn set_epoch(&self, epoch: u64) {
        for f in self.fetches.iter() {
            f.store(epoch, Ordering::Relaxed);
        }
    }

    /// Loads item `index` as it is augmented in `epoch` (ignored in [`CropMode::Eval`]), without
    /// touching the fetch counters.
    pub fn load(&self, index: usize, epoch: u64) -> Result<CropItem> {
        let src = self.sources.get(index).ok_or_else(|| {
            DataError::format("crop dataset", format!("item {index} out of range (len {})", self.len()))
        })?;
        let rgb = read_rgb(&src.rgb)?;
        let depth = match &src.depth {
            // `new` refused datasets with depth but no scale.
            Some(p) => {
                Some(DepthMap::from_depth16(&read_depth16(p)?, self.io.depth_units_per_metre.unwrap_or(1.0)))
            }
            None => None,
        };
        let mask = match &src.mask {
            Some(p) => Some(read_mask(p, self.io.mask_threshold)?),
            None => None,
        };
        let input = CropInput {
            rgb: &rgb,
            depth: depth.as_ref(),
            mask: mask.as_ref(),
            intrinsics: src.intrinsics,
            origin: &src.rgb,
        };
        let mut rng = match self.mode {
            CropMode::Train => Some(item_rng(self.seed, epoch, src.sample as u64)),
            CropMode::Eval => None,
        };
        let crop = self.preprocessor.prepare(input, rng.as_mut())?;
        Ok(CropItem { crop, target: src.target, sample: src.sample })
    }

    /// Loads item `index` in the epoch given by its fetch count, and counts the fetch.
    pub fn fetch(&self, index: usize) -> Result<CropItem> {
        let epoch = match self.fetches.get(index) {
            Some(f) => f.fetch_add(1, Ordering::Relaxed),
            None => 0,
        };
        self.load(index, epoch)
    }
}

/// FNV-1a: a hash that is stable across Rust versions, unlike `DefaultHasher`.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3))
}

fn with_more(e: DataError, more: usize) -> DataError {
    let note = format!(" (and {more} more samples with problems)");
    match e {
        DataError::Io { path, source } => DataError::format(path, format!("{source}{note}")),
        DataError::Parse { path, message } => DataError::Parse { path, message: message + &note },
        DataError::Image { path, message } => DataError::Image { path, message: message + &note },
        DataError::Format { path, message } => DataError::Format { path, message: message + &note },
        other => other,
    }
}

fn check_sample(
    dataset: &MaterialDataset,
    index: usize,
    io: &DatasetIo,
    config: &CropConfig,
) -> Result<CropSource> {
    let s = &dataset.samples[index];
    if !Material::CLASSES.contains(&s.material) {
        return Err(DataError::format(
            &s.rgb,
            format!("label `{}` is not one of the {} trainable materials", s.material, Material::NUM_CLASSES),
        ));
    }
    let (w, h) = check_header(&s.rgb, FileRole::Rgb)?;
    for (path, role) in [(&s.depth, FileRole::Depth), (&s.mask, FileRole::Mask)] {
        if let Some(p) = path {
            let (pw, ph) = check_header(p, role)?;
            if (pw, ph) != (w, h) {
                return Err(DataError::format(
                    p,
                    format!("{pw}x{ph} but its RGB crop {} is {w}x{h}", s.rgb.display()),
                ));
            }
        }
    }
    let focal = io.focal_px.unwrap_or(config.intrinsics.focal_px);
    let intrinsics = match (io.principal_point, s.loc) {
        (Some(pp), Some(loc)) => CropIntrinsics::from_frame(focal, pp, loc),
        _ => CropIntrinsics::centred(focal, w as usize, h as usize),
    };
    Ok(CropSource {
        sample: index,
        rgb: s.rgb.clone(),
        depth: s.depth.clone(),
        mask: s.mask.clone(),
        intrinsics,
        target: s.material.index() as usize,
    })
}

#[cfg(feature = "burn")]
impl burn::data::dataset::Dataset<CropItem> for CropDataset {
    fn get(&self, index: usize) -> std::result::Result<CropItem, burn::data::dataset::DatasetError> {
        self.fetch(index).map_err(burn::data::dataset::DatasetError::new)
    }

    fn len(&self) -> usize {
        self.sources.len()
    }
}
