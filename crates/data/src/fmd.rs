//! Flickr Material Database (Sharan et al.), read as published (docs/datasets.md):
//! `image/<cat>/*.jpg` and `mask/<cat>/<same name>.jpg` (512×384; masks are JPEG, so they are
//! thresholded). File names are globbed, never built: foliage close-ups are `foliage_final_NNN_new.jpg`
//! where the other classes use `_moderate_`.
//!
//! Error or skip: an `image/` class folder with no image, a missing `mask/<cat>/` folder while masks
//! are required, and a mask whose size differs from its image are errors naming the file. Skipped
//! and counted: images of classes the material map drops, stray files (`Thumbs.db`, MATLAB `.m` and
//! `.asv`, anything that is not a JPEG/PNG), sub-folders, and images without a mask while masks
//! are required.

use std::collections::BTreeMap;
use std::path::Path;

use crate::dirscan;
use crate::error::{DataError, Result};
use crate::image_io::{self, Gray8};
use crate::sample::{MaterialDataset, MaterialSample, Split};
use crate::splits;
use crate::taxonomy::MaterialMap;

/// How to read FMD.
#[derive(Debug, Clone)]
pub struct FmdOptions {
    /// Keep only images that have a mask (default); else masks are optional (`mask: None`).
    pub require_masks: bool,
    /// Check each mask's header size against its image's (two header reads per image).
    pub check_mask_sizes: bool,
}

impl Default for FmdOptions {
    fn default() -> Self {
        FmdOptions { require_masks: true, check_mask_sizes: true }
    }
}

/// Mask threshold for FMD's JPEG masks: JPEG ringing leaves values near 0 and 255, so the midpoint
/// separates them.
pub const MASK_THRESHOLD: u8 = 127;

/// A loaded FMD folder.
#[derive(Debug, Clone)]
pub struct Fmd {
    pub dataset: MaterialDataset,
    /// Images found per class folder, mapped or not.
    pub category_counts: BTreeMap<String, usize>,
}

fn skip(ds: &mut MaterialDataset, reason: String, n: usize) {
    *ds.skipped.entry(reason).or_insert(0) += n;
}

/// Loads an FMD root (the folder holding `image/` and `mask/`).
pub fn load(root: &Path, map: &MaterialMap, opts: &FmdOptions) -> Result<Fmd> {
    let mut ds = MaterialDataset { format: "fmd".into(), root: root.to_path_buf(), ..Default::default() };
    let mut category_counts = BTreeMap::new();
    let image_root = root.join("image");
    let mask_root = root.join("mask");
    for cat_entry in dirscan::list(&image_root)? {
        if !cat_entry.is_dir {
            skip(&mut ds, dirscan::stray_reason(&cat_entry), 1);
            continue;
        }
        let cat = cat_entry.name.clone();
        let material = map.material(&cat);
        let mut images = Vec::new();
        for e in dirscan::list(&cat_entry.path)? {
            if e.is_dir {
                skip(&mut ds, format!("sub-folder in image/{cat}/"), 1);
            } else if !dirscan::is_image_ext(&e.extension()) {
                skip(&mut ds, dirscan::stray_reason(&e), 1);
            } else {
                images.push(e);
            }
        }
        let n = images.len();
        if n == 0 {
            return Err(DataError::format(&cat_entry.path, format!("class `{cat}` has no images")));
        }
        category_counts.insert(cat.clone(), n);
        let Some(material) = material else {
            skip(&mut ds, format!("unmapped category: {cat}"), n);
            continue;
        };
        let mask_dir = mask_root.join(&cat);
        if opts.require_masks && !mask_dir.is_dir() {
            return Err(DataError::format(&mask_dir, format!("class `{cat}` has no mask folder")));
        }
        for e in images {
            let mask_path = mask_dir.join(&e.name);
            let mask = if mask_path.is_file() {
                if opts.check_mask_sizes {
                    check_same_size(&e.path, &mask_path)?;
                }
                Some(mask_path)
            } else if opts.require_masks {
                skip(&mut ds, "image without mask".into(), 1);
                continue;
            } else {
                None
            };
            ds.samples.push(MaterialSample {
                rgb: e.path,
                depth: None,
                mask,
                loc: None,
                category: cat.clone(),
                instance: None,
                video: None,
                frame: None,
                material,
            });
        }
    }
    if category_counts.is_empty() {
        return Err(DataError::format(&image_root, "no class folders"));
    }
    if ds.samples.is_empty() {
        return Err(DataError::format(
            root,
            format!("no samples: the material map maps none of the {} classes found", category_counts.len()),
        ));
    }
    Ok(Fmd { dataset: ds, category_counts })
}

fn check_same_size(image: &Path, mask: &Path) -> Result<()> {
    let a = image_io::dimensions(image)?;
    let b = image_io::dimensions(mask)?;
    if a != b {
        return Err(DataError::format(
            mask,
            format!("mask is {}x{} but its image {} is {}x{}", b.0, b.1, image.display(), a.0, a.1),
        ));
    }
    Ok(())
}

/// A sample's mask, thresholded at [`MASK_THRESHOLD`]: 255 = material region, 0 = elsewhere.
pub fn read_mask(sample: &MaterialSample) -> Result<Gray8> {
    let path = sample
        .mask
        .as_deref()
        .ok_or_else(|| DataError::format(&sample.rgb, "this FMD sample was loaded without a mask"))?;
    image_io::read_mask(path, MASK_THRESHOLD)
}

/// The FMD protocol of Liu et al. (CVPR 2010): per class, half the images train and half test,
/// drawn with `seed`.
pub fn half_split(ds: &MaterialDataset, seed: u64) -> Result<Split> {
    let mut s = splits::stratified_holdout(&splits::category_labels(ds), 0.5, seed)?;
    s.name = "half".into();
    Ok(s)
}

/// `k`-fold cross-validation stratified by class (FMD's other protocol is 10-fold 90/10).
pub fn kfold(ds: &MaterialDataset, k: usize, seed: u64) -> Result<Vec<Split>> {
    splits::stratified_kfold(&splits::category_labels(ds), k, seed)
}
