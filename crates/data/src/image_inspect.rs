//! The `data inspect` arms of the image datasets (MINC-2500, FMD, Washington RGB-D).
//!
//! `categories` counts every image (or complete frame group) found per category, mapped or not;
//! `materials` counts the samples kept per taxonomy material; what the material map drops is in
//! `skipped` / `skipped_reasons`. Image sizes and Washington depth statistics come from a bounded,
//! evenly spaced sample of the kept samples, so inspecting the full datasets stays quick.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::error::Result;
use crate::fmd::{self, FmdOptions};
use crate::image_io;
use crate::inspect::{DatasetFormat, DepthStats, InspectReport};
use crate::materials;
use crate::minc;
use crate::sample::{MaterialDataset, Split};
use crate::washington::{self, WashingtonOptions, crop};

/// What `inspect` reads beyond the folder itself.
#[derive(Debug, Clone)]
pub struct InspectOptions {
    /// `--materials FILE`; else `configs/materials/<format>.toml` is looked for, then the embedded one.
    pub materials: Option<PathBuf>,
    /// How many images' headers to read for `image_sizes`.
    pub max_headers: usize,
    /// How many Washington depth crops to decode for the depth statistics.
    pub max_depth_frames: usize,
    /// Seed of the FMD 50/50 split reported under `splits`.
    pub seed: u64,
}

impl Default for InspectOptions {
    fn default() -> Self {
        InspectOptions { materials: None, max_headers: 64, max_depth_frames: 32, seed: 0 }
    }
}

/// Up to `max` evenly spaced indices of `0..n`.
pub fn spread(n: usize, max: usize) -> Vec<usize> {
    let m = n.min(max);
    (0..m).map(|j| j * n / m).collect()
}

fn base(
    format: DatasetFormat,
    path: &Path,
    ds: &MaterialDataset,
    cats: &BTreeMap<String, usize>,
) -> InspectReport {
    let mut r = InspectReport::new(format, path);
    r.categories = Some(cats.clone());
    r.materials = Some(ds.material_counts().into_iter().map(|(m, n)| (m.name().to_string(), n)).collect());
    r.skipped = Some(ds.skipped_total());
    r.skipped_reasons = Some(ds.skipped.clone());
    r
}

fn split_counts(
    splits: &[Split],
    with_validate: bool,
    name: impl Fn(&str, &Split) -> String,
) -> BTreeMap<String, usize> {
    let mut m = BTreeMap::new();
    for s in splits {
        m.insert(name("train", s), s.train.len());
        if with_validate {
            m.insert(name("validate", s), s.validate.len());
        }
        m.insert(name("test", s), s.test.len());
    }
    m
}

fn image_sizes(ds: &MaterialDataset, max: usize) -> Result<BTreeMap<String, usize>> {
    let dims: Vec<(u32, u32)> = spread(ds.samples.len(), max)
        .par_iter()
        .map(|&i| image_io::dimensions(&ds.samples[i].rgb))
        .collect::<Result<_>>()?;
    let mut m = BTreeMap::new();
    for (w, h) in dims {
        *m.entry(format!("{w}x{h}")).or_insert(0) += 1;
    }
    Ok(m)
}

pub fn inspect_minc(path: &Path, opts: &InspectOptions) -> Result<InspectReport> {
    let (map, source) = materials::resolve(opts.materials.as_deref(), "minc", path)?;
    let m = minc::load(path, &map)?;
    let mut r = base(DatasetFormat::Minc, path, &m.dataset, &m.category_counts);
    r.materials_source = Some(source.to_string());
    r.splits = Some(split_counts(&m.splits, true, |part, s| format!("{part}{}", s.name)));
    r.image_sizes = Some(image_sizes(&m.dataset, opts.max_headers)?);
    Ok(r)
}

pub fn inspect_fmd(path: &Path, opts: &InspectOptions) -> Result<InspectReport> {
    let (map, source) = materials::resolve(opts.materials.as_deref(), "fmd", path)?;
    let f = fmd::load(path, &map, &FmdOptions::default())?;
    let mut r = base(DatasetFormat::Fmd, path, &f.dataset, &f.category_counts);
    r.materials_source = Some(source.to_string());
    let half = fmd::half_split(&f.dataset, opts.seed)?;
    r.splits =
        Some(split_counts(&[half], false, |part, s| format!("{} (seed {})/{part}", s.name, opts.seed)));
    r.image_sizes = Some(image_sizes(&f.dataset, opts.max_headers)?);
    Ok(r)
}

pub fn inspect_washington(path: &Path, opts: &InspectOptions) -> Result<InspectReport> {
    let (map, source) = materials::resolve(opts.materials.as_deref(), "washington", path)?;
    let w = washington::load(path, &map, &WashingtonOptions::default())?;
    let ds = &w.dataset;
    let mut r = base(DatasetFormat::Washington, path, ds, &w.category_counts);
    r.materials_source = Some(source.to_string());
    r.splits = Some(split_counts(&w.trials, false, |part, s| format!("{}/{part}", s.name)));
    let dims: Vec<(u32, u32)> = spread(ds.samples.len(), opts.max_headers)
        .par_iter()
        .map(|&i| crop::check_headers(&ds.samples[i]))
        .collect::<Result<_>>()?;
    let mut sizes = BTreeMap::new();
    for (w, h) in dims {
        *sizes.entry(format!("{w}x{h}")).or_insert(0) += 1;
    }
    r.image_sizes = Some(sizes);
    let crops: Vec<crop::Crop> = spread(ds.samples.len(), opts.max_depth_frames)
        .par_iter()
        .map(|&i| crop::load_crop(&ds.samples[i]))
        .collect::<Result<_>>()?;
    r.depth_stats = Some(depth_stats(&crops));
    Ok(r)
}

/// Range of valid depth (metres) and the fraction of missing pixels over the decoded crops.
pub fn depth_stats(crops: &[crop::Crop]) -> DepthStats {
    let (mut lo, mut hi, mut invalid, mut total) = (u16::MAX, 0u16, 0usize, 0usize);
    for c in crops {
        for p in c.depth.pixels() {
            total += 1;
            match p[0] {
                0 => invalid += 1,
                d => {
                    lo = lo.min(d);
                    hi = hi.max(d);
                }
            }
        }
    }
    let valid = total > invalid;
    DepthStats {
        min_m: if valid { lo as f64 / crop::MM_PER_M as f64 } else { 0.0 },
        max_m: if valid { hi as f64 / crop::MM_PER_M as f64 } else { 0.0 },
        invalid_fraction: if total > 0 { invalid as f64 / total as f64 } else { 0.0 },
        frames_read: crops.len(),
    }
}
