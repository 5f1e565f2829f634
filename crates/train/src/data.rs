//! From a dataset folder to Burn loaders: reading (MINC-2500, FMD, Washington layout), the
//! material-stratified validation hold-out, and epoch-seeded shuffling that a resumed run can
//! reproduce exactly.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use burn::data::dataloader::{DataLoader, DataLoaderBuilder};
use burn::data::dataset::{Dataset, DatasetError};
use burn::tensor::Device;
use matmap_data::crops::{CropBatch, CropBatcher, CropConfig, CropDataset, CropItem, CropMode};
use matmap_data::sample::{MaterialDataset, Split};
use matmap_data::{fmd, materials, minc, splits, washington};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use sha2::{Digest, Sha256};

use crate::config::DataConfig;
use crate::error::{Result, TrainError};

/// A dataset and the splits its format defines (MINC's own five; none for the others).
pub struct LoadedData {
    pub dataset: MaterialDataset,
    pub predefined: Vec<Split>,
}

/// Reads the dataset at `root` in `config.format`.
pub fn load_dataset(root: &Path, config: &DataConfig) -> Result<LoadedData> {
    if !root.exists() {
        return Err(TrainError::invalid(root, "dataset folder does not exist"));
    }
    let (map, _) = materials::resolve(config.materials.as_deref(), &config.format, root)?;
    let loaded = match config.format.as_str() {
        "washington" => {
            let opts =
                washington::WashingtonOptions { frame_step: config.frame_step, testinstance_ids: None };
            LoadedData { dataset: washington::load(root, &map, &opts)?.dataset, predefined: Vec::new() }
        }
        "minc" => {
            let m = minc::load(root, &map)?;
            LoadedData { dataset: m.dataset, predefined: m.splits }
        }
        "fmd" => LoadedData {
            dataset: fmd::load(root, &map, &Default::default())?.dataset,
            predefined: Vec::new(),
        },
        other => return Err(TrainError::Config(format!("unknown dataset format `{other}`"))),
    };
    if loaded.dataset.samples.is_empty() {
        return Err(TrainError::invalid(
            root,
            format!("no `{}` samples with a mapped material", config.format),
        ));
    }
    Ok(loaded)
}

/// Moves `fraction` of `split.train` to `split.validate`, stratified by material; whole
/// instances at a time where samples have instances (Washington layout), so that validation
/// measures generalisation to unseen objects as the folds do.
pub fn hold_out_validation(ds: &MaterialDataset, split: &Split, fraction: f64, seed: u64) -> Result<Split> {
    let labels = splits::material_labels(ds);
    let out = match splits::instance_ids(ds) {
        Ok(instances) => splits::carve_validation(split, &instances, &labels, fraction, seed)?,
        Err(_) => {
            let own: Vec<usize> = (0..ds.samples.len()).collect();
            splits::carve_validation(split, &own, &labels, fraction, seed)?
        }
    };
    if out.validate.is_empty() || out.train.is_empty() {
        return Err(TrainError::invalid(
            &ds.root,
            format!(
                "split `{}` leaves {} training and {} validation samples: too few samples or instances",
                out.name,
                out.train.len(),
                out.validate.len()
            ),
        ));
    }
    Ok(out)
}

/// `split` as a run trains on it: its own validation part, else a hold-out of its training part
/// ([`hold_out_validation`] with the config's fraction and seed).
pub fn with_validation(ds: &MaterialDataset, split: Split, config: &DataConfig, seed: u64) -> Result<Split> {
    if split.validate.is_empty() {
        hold_out_validation(ds, &split, config.validation_fraction, seed)
    } else {
        Ok(split)
    }
}

/// SHA-256 over the samples' relative paths and labels, in order: names the exact training data
/// in `model.json` without hashing gigabytes of pixels.
pub fn data_hash(ds: &MaterialDataset, indices: &[usize]) -> String {
    let mut h = Sha256::new();
    for &i in indices {
        let s = &ds.samples[i];
        let rel = s.rgb.strip_prefix(&ds.root).unwrap_or(&s.rgb);
        h.update(rel.to_string_lossy().as_bytes());
        h.update([0, s.material.index()]);
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// The order of one pass, tagged with its pass number.
type Permutation = (u64, Arc<Vec<usize>>);

/// A dataset seen through a new permutation every pass. Position `i` is fetched once per pass,
/// so the number of times it has been fetched is its pass number: that picks the permutation
/// (seeded by `(seed, pass)`), independently of loader threads. `set_epoch` starts a resumed
/// run on the permutation the interrupted run would have used.
#[derive(Clone)]
pub struct EpochShuffled<D> {
    inner: D,
    seed: u64,
    fetches: Arc<Vec<AtomicU64>>,
    cache: Arc<std::sync::Mutex<Option<Permutation>>>,
}

impl<D: Dataset<CropItem>> EpochShuffled<D> {
    pub fn new(inner: D, seed: u64) -> Self {
        let n = inner.len();
        EpochShuffled {
            inner,
            seed,
            fetches: Arc::new((0..n).map(|_| AtomicU64::new(0)).collect()),
            cache: Arc::new(std::sync::Mutex::new(None)),
        }
    }

    pub fn set_epoch(&self, epoch: u64) {
        self.fetches.iter().for_each(|f| f.store(epoch, Ordering::SeqCst));
    }

    /// The order of pass `epoch` (0-based).
    pub fn permutation(&self, epoch: u64) -> Arc<Vec<usize>> {
        let mut cache = self.cache.lock().unwrap_or_else(|p| p.into_inner());
        if let Some((e, p)) = cache.as_ref()
            && *e == epoch
        {
            return p.clone();
        }
        let mut order: Vec<usize> = (0..self.inner.len()).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed ^ epoch.wrapping_mul(0x9E37_79B9_7F4A_7C15));
        order.shuffle(&mut rng);
        let order = Arc::new(order);
        *cache = Some((epoch, order.clone()));
        order
    }
}

impl<D: Dataset<CropItem>> Dataset<CropItem> for EpochShuffled<D> {
    fn get(&self, index: usize) -> std::result::Result<CropItem, DatasetError> {
        let Some(counter) = self.fetches.get(index) else {
            return Err(DatasetError::new(std::io::Error::other(format!("index {index} out of range"))));
        };
        let epoch = counter.fetch_add(1, Ordering::SeqCst);
        let order = self.permutation(epoch);
        self.inner.get(order[index])
    }

    fn len(&self) -> usize {
        self.inner.len()
    }
}

/// The first `len` positions of a dataset: an epoch capped at a number of steps reads the first
/// batches of its shuffle.
#[derive(Clone)]
pub struct Capped<D> {
    inner: D,
    len: usize,
}

impl<D: Dataset<CropItem>> Dataset<CropItem> for Capped<D> {
    fn get(&self, index: usize) -> std::result::Result<CropItem, DatasetError> {
        if index >= self.len {
            return Err(DatasetError::new(std::io::Error::other(format!("index {index} out of range"))));
        }
        self.inner.get(index)
    }

    fn len(&self) -> usize {
        self.len
    }
}

/// The first sample a loader could not read, kept for the run to report: burn-train's loaders
/// end an epoch early on a dataset error instead of returning it.
#[derive(Clone, Default)]
pub struct DataErrors(Arc<std::sync::Mutex<Option<String>>>);

impl DataErrors {
    pub fn first(&self) -> Option<String> {
        self.0.lock().unwrap_or_else(|p| p.into_inner()).clone()
    }
    fn record(&self, e: &DatasetError) {
        let mut slot = self.0.lock().unwrap_or_else(|p| p.into_inner());
        if slot.is_none() {
            *slot = Some(e.to_string());
        }
    }
}

/// A dataset whose read errors are also recorded in [`DataErrors`].
#[derive(Clone)]
pub struct Recorded<D> {
    inner: D,
    errors: DataErrors,
}

impl<D: Dataset<CropItem>> Dataset<CropItem> for Recorded<D> {
    fn get(&self, index: usize) -> std::result::Result<CropItem, DatasetError> {
        self.inner.get(index).inspect_err(|e| self.errors.record(e))
    }

    fn len(&self) -> usize {
        self.inner.len()
    }
}

/// The loaders of one training run and the handles a resume needs.
pub struct Loaders {
    /// What the loaders could not read (check after training).
    pub errors: DataErrors,
    pub train: Arc<dyn DataLoader<CropBatch>>,
    pub valid: Arc<dyn DataLoader<CropBatch>>,
    pub train_items: usize,
    pub valid_items: usize,
    train_crops: CropDataset,
    train_order: EpochShuffled<CropDataset>,
}

impl Loaders {
    /// Positions both the augmentation streams and the shuffles at `epoch` completed passes.
    pub fn set_epoch(&self, epoch: u64) {
        self.train_crops.set_epoch(epoch);
        self.train_order.set_epoch(epoch);
    }
}

/// Loaders over `split.train` (augmented, shuffled per epoch; at most `max_steps` batches an
/// epoch when given) and `split.validate` (in order).
pub fn loaders(
    ds: &MaterialDataset,
    split: &Split,
    crops: &CropConfig,
    seed: u64,
    max_steps: Option<usize>,
    device: &Device,
) -> Result<Loaders> {
    let train_crops = CropDataset::new(ds, &split.train, crops, CropMode::Train)?;
    let valid_crops = CropDataset::new(ds, &split.validate, crops, CropMode::Eval)?;
    let train_order = EpochShuffled::new(train_crops.clone(), seed);
    let cap = max_steps.map_or(usize::MAX, |s| s.saturating_mul(crops.loader.batch_size));
    let (train_items, valid_items) = (train_crops.len().min(cap), valid_crops.len());
    let errors = DataErrors::default();
    let builder = || {
        DataLoaderBuilder::new(CropBatcher)
            .batch_size(crops.loader.batch_size)
            .num_workers(crops.loader.num_workers)
            .set_device(device.clone())
    };
    Ok(Loaders {
        train: builder().build(Recorded {
            inner: Capped { inner: train_order.clone(), len: train_items },
            errors: errors.clone(),
        }),
        valid: builder().build(Recorded { inner: valid_crops, errors: errors.clone() }),
        errors,
        train_items,
        valid_items,
        train_crops,
        train_order,
    })
}

/// An evaluation loader over `indices` (no augmentation, dataset order).
pub fn eval_loader(
    ds: &MaterialDataset,
    indices: &[usize],
    crops: &CropConfig,
    device: &Device,
) -> Result<Arc<dyn DataLoader<CropBatch>>> {
    let data = CropDataset::new(ds, indices, crops, CropMode::Eval)?;
    Ok(DataLoaderBuilder::new(CropBatcher)
        .batch_size(crops.loader.batch_size)
        .num_workers(crops.loader.num_workers)
        .set_device(device.clone())
        .build(data))
}

/// The largest class weight of [`inverse_frequency_weights`]: a class with a handful of samples
/// would otherwise dominate every batch it appears in.
pub const MAX_CLASS_WEIGHT: f32 = 10.0;

/// Loss weights over [`Material::CLASSES`](matmap_data::Material::CLASSES) from the class counts
/// of `indices`: `w_c = (mean count / n_c)^power` over the classes present, capped at
/// [`MAX_CLASS_WEIGHT`]; 1 for a class without samples (it contributes no loss term anyway).
/// `power` 1 weighs every class alike in total, 0.5 (the square root) half-way in log scale.
pub fn inverse_frequency_weights(ds: &MaterialDataset, indices: &[usize], power: f32) -> Vec<f32> {
    let mut counts = [0usize; matmap_data::Material::NUM_CLASSES];
    for &i in indices {
        let c = ds.samples[i].material.index() as usize;
        if c < counts.len() {
            counts[c] += 1;
        }
    }
    let present: Vec<usize> = counts.iter().copied().filter(|&n| n > 0).collect();
    let mean = present.iter().sum::<usize>() as f32 / present.len().max(1) as f32;
    counts
        .iter()
        .map(|&n| if n == 0 { 1.0 } else { (mean / n as f32).powf(power).min(MAX_CLASS_WEIGHT) })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use matmap_data::Material;
    use matmap_data::sample::MaterialSample;

    fn dataset(counts: &[(Material, usize)]) -> MaterialDataset {
        let samples = counts
            .iter()
            .flat_map(|&(material, n)| {
                (0..n).map(move |i| MaterialSample {
                    rgb: format!("{i}.png").into(),
                    depth: None,
                    mask: None,
                    loc: None,
                    category: material.name().to_string(),
                    instance: None,
                    video: None,
                    frame: None,
                    material,
                })
            })
            .collect();
        MaterialDataset { samples, ..Default::default() }
    }

    #[test]
    fn class_weights_follow_the_power_of_the_inverse_frequency_and_are_capped() {
        // Mean count of the present classes: (400 + 100 + 4) / 3 = 168.
        let ds = dataset(&[(Material::Plastic, 400), (Material::Wood, 100), (Material::Rubber, 4)]);
        let all: Vec<usize> = (0..ds.samples.len()).collect();
        let w1 = inverse_frequency_weights(&ds, &all, 1.0);
        let w05 = inverse_frequency_weights(&ds, &all, 0.5);
        let (p, w, r) = (
            Material::Plastic.index() as usize,
            Material::Wood.index() as usize,
            Material::Rubber.index() as usize,
        );
        assert!((w1[p] - 0.42).abs() < 1e-6 && (w1[w] - 1.68).abs() < 1e-6, "{w1:?}");
        assert_eq!(w1[r], MAX_CLASS_WEIGHT, "168 / 4 = 42 is capped");
        assert!((w05[p] - 0.42f32.sqrt()).abs() < 1e-6 && (w05[w] - 1.68f32.sqrt()).abs() < 1e-6);
        assert!((w05[r] - 42f32.sqrt()).abs() < 1e-5, "the square root stays under the cap");
        let absent = Material::Glass.index() as usize;
        assert_eq!((w1[absent], w05[absent]), (1.0, 1.0));
        assert!(inverse_frequency_weights(&ds, &all, 0.0).iter().all(|&x| x == 1.0));
    }
}
