//! MINC-2500 layout writer (docs/datasets.md): `categories.txt` (one per line, line index
//! = label), `images/<cat>/<cat>_NNNNNN.jpg` square patches, and five random splits
//! `labels/{train,validate,test}{1..5}.txt` (85:5:10 per category), one relative path per line.
//! Categories are the taxonomy's material names.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use image::RgbImage;
use image::imageops::{FilterType, resize};
use rand::seq::SliceRandom;

use crate::config::MincConfig;
use crate::views::ObjectView;
use crate::world::stream;
use matmap_data::error::{DataError, Result};
use matmap_data::fsutil::write_atomic;

/// A square patch of side `size` centred on the object's mask centroid, as wide as the object's
/// crop (MINC patches show the material with some context), kept inside the rendered window.
pub fn patch(view: &ObjectView, size: u32) -> RgbImage {
    let [wx0, wy0, wx1, wy1] = view.rendered.window;
    let [cx0, cy0, cx1, cy1] = view.crop;
    let side = (cx1 - cx0).max(cy1 - cy0).min(wx1 - wx0).min(wy1 - wy0).max(1);
    let half = side as f64 / 2.0;
    let x0 = ((view.centroid[0] - half).round() as i64).clamp(wx0 as i64, (wx1 - side) as i64) as u32;
    let y0 = ((view.centroid[1] - half).round() as i64).clamp(wy0 as i64, (wy1 - side) as i64) as u32;
    let sub = RgbImage::from_fn(side, side, |x, y| *view.measured.rgb.get_pixel(x0 - wx0 + x, y0 - wy0 + y));
    resize(&sub, size, size, FilterType::Triangle)
}

/// Writes one patch as `images/<cat>/<cat>_NNNNNN.jpg`; returns its relative path.
pub fn write_patch(root: &Path, cat: &str, number: usize, img: &RgbImage, quality: u8) -> Result<String> {
    let rel = format!("images/{cat}/{cat}_{number:06}.jpg");
    let path = root.join(&rel);
    let mut buf = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut buf, quality)
        .encode_image(img)
        .map_err(|e| DataError::image(&path, e.to_string()))?;
    matmap_data::fsutil::write_atomic_nosync(&path, &buf)?;
    Ok(rel)
}

/// `categories.txt` and the split lists. `patches` maps category → relative paths.
pub fn write_lists(
    root: &Path,
    cfg: &MincConfig,
    patches: &BTreeMap<String, Vec<String>>,
    seed: u64,
) -> Result<()> {
    let cats: String = patches.keys().map(|c| format!("{c}\n")).collect();
    write_atomic(&root.join("categories.txt"), cats.as_bytes())?;
    let total: f64 = cfg.ratios.iter().sum();
    for split in 1..=cfg.splits {
        let mut rng = stream(seed, 5000 + split as u64);
        let mut lists = [String::new(), String::new(), String::new()];
        for paths in patches.values() {
            let mut p = paths.clone();
            p.shuffle(&mut rng);
            let n = p.len();
            let mut n_val = (cfg.ratios[1] / total * n as f64).floor() as usize;
            let mut n_test = (cfg.ratios[2] / total * n as f64).floor() as usize;
            // Small categories still get a test and, from three patches, a validation image.
            if n >= 2 && n_test == 0 && cfg.ratios[2] > 0.0 {
                n_test = 1;
            }
            if n >= 3 && n_val == 0 && cfg.ratios[1] > 0.0 {
                n_val = 1;
            }
            let n_train = n - n_val - n_test;
            for (k, rel) in p.iter().enumerate() {
                let which = if k < n_train {
                    0
                } else if k < n_train + n_val {
                    1
                } else {
                    2
                };
                let _ = writeln!(lists[which], "{rel}");
            }
        }
        for (name, text) in ["train", "validate", "test"].iter().zip(&lists) {
            write_atomic(&root.join(format!("labels/{name}{split}.txt")), text.as_bytes())?;
        }
    }
    Ok(())
}
