//! The common currency of the image-dataset readers: one labelled material crop per sample.
//!
//! MINC-2500, FMD, Washington RGB-D and the synthetic world's crop datasets all load into a
//! [`MaterialDataset`]; splits and folds are index lists into its `samples`, so the Burn
//! datasets and batchers in `crops` never need to know which reader produced them.

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::Serialize;

use crate::taxonomy::Material;

/// One labelled image (RGB, optionally with aligned depth and a foreground mask).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MaterialSample {
    /// 8-bit RGB image (JPEG or PNG).
    pub rgb: PathBuf,
    /// 16-bit depth PNG aligned with `rgb` (Washington: millimetres, 0 = missing).
    pub depth: Option<PathBuf>,
    /// Foreground mask (non-zero or above threshold = object).
    pub mask: Option<PathBuf>,
    /// Top-left corner of the crop in the full frame, as written in Washington's `loc.txt`
    /// (1-based column, row).
    pub loc: Option<[u32; 2]>,
    /// The dataset's own category name.
    pub category: String,
    /// Object instance (Washington `<cat>_<i>`), used for instance-disjoint folds.
    pub instance: Option<String>,
    /// Video / sequence id within the instance, when the dataset has one.
    pub video: Option<u32>,
    /// Frame number within the video, when the dataset has one.
    pub frame: Option<u32>,
    /// The taxonomy label.
    pub material: Material,
}

/// A whole dataset after category → material mapping.
#[derive(Debug, Clone, Default, Serialize)]
pub struct MaterialDataset {
    /// Reader name (`minc`, `fmd`, `washington`).
    pub format: String,
    pub root: PathBuf,
    pub samples: Vec<MaterialSample>,
    /// Reason → count of items the reader skipped (unmapped category, incomplete frame group, ...).
    pub skipped: BTreeMap<String, usize>,
}

impl MaterialDataset {
    pub fn skipped_total(&self) -> usize {
        self.skipped.values().sum()
    }

    /// Samples per taxonomy material.
    pub fn material_counts(&self) -> BTreeMap<Material, usize> {
        let mut m = BTreeMap::new();
        for s in &self.samples {
            *m.entry(s.material).or_insert(0) += 1;
        }
        m
    }
}

/// One train/validate/test partition, as indices into [`MaterialDataset::samples`].
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct Split {
    pub name: String,
    pub train: Vec<usize>,
    pub validate: Vec<usize>,
    pub test: Vec<usize>,
}
