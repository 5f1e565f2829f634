//! Batching crops into tensors, and the Burn data loader over a [`CropDataset`].

use std::sync::Arc;

use burn::data::dataloader::batcher::Batcher;
use burn::data::dataloader::{DataLoader, DataLoaderBuilder};
use burn::data::dataset::Dataset;
use burn::tensor::{Bool, Device, Int, Tensor, TensorData};

use super::config::LoaderConfig;
use super::dataset::{CropDataset, CropItem, CropMode};
use super::preprocess::PreparedCrop;

/// A batch of crops: the two inputs of the CAFN (paper §III-B) and the labels.
#[derive(Debug, Clone)]
pub struct CropBatch {
    /// `[N, 3, H, W]`, normalised RGB.
    pub rgb: Tensor<4>,
    /// `[N, C, H, W]`, encoded depth (C = 1 for raw/min-max, 3 for normals/HHA).
    pub depth: Tensor<4>,
    /// `[N]`, taxonomy indices (0..10).
    pub targets: Tensor<1, Int>,
    /// `[N]`, false where the sample had no depth (RGB-only datasets): its depth rows are zeros.
    pub has_depth: Tensor<1, Bool>,
    /// Index in `MaterialDataset::samples` of each row, for per-sample reports.
    pub samples: Vec<usize>,
}

/// Stacks [`CropItem`]s. Every item of one [`CropDataset`] has the same shape by construction
/// (one config), which is what the loader hands this batcher.
#[derive(Debug, Clone, Copy, Default)]
pub struct CropBatcher;

impl CropBatcher {
    /// Stacks prepared crops into `(rgb, depth, has_depth)` tensors (also used for inference).
    pub fn stack(crops: &[&PreparedCrop], device: &Device) -> (Tensor<4>, Tensor<4>, Tensor<1, Bool>) {
        let n = crops.len();
        let (size, channels) = crops.first().map(|c| (c.size, c.depth_channels)).unwrap_or((0, 0));
        let mut rgb = Vec::with_capacity(n * 3 * size * size);
        let mut depth = Vec::with_capacity(n * channels * size * size);
        let mut has_depth = Vec::with_capacity(n);
        for c in crops {
            rgb.extend_from_slice(&c.rgb);
            depth.extend_from_slice(&c.depth);
            has_depth.push(c.has_depth);
        }
        (
            Tensor::from_data(TensorData::new(rgb, [n, 3, size, size]), device),
            Tensor::from_data(TensorData::new(depth, [n, channels, size, size]), device),
            Tensor::from_data(TensorData::new(has_depth, [n]), device),
        )
    }
}

impl Batcher<CropItem, CropBatch> for CropBatcher {
    fn batch(&self, items: Vec<CropItem>, device: &Device) -> CropBatch {
        let crops: Vec<&PreparedCrop> = items.iter().map(|i| &i.crop).collect();
        let (rgb, depth, has_depth) = Self::stack(&crops, device);
        let targets: Vec<i64> = items.iter().map(|i| i.target as i64).collect();
        let n = targets.len();
        CropBatch {
            rgb,
            depth,
            targets: Tensor::from_data(TensorData::new(targets, [n]), device),
            has_depth,
            samples: items.iter().map(|i| i.sample).collect(),
        }
    }
}

/// A multi-threaded loader (`loader.num_workers` threads) over `dataset`. Training datasets are
/// shuffled every pass with the seeded order of `loader.shuffle_seed`; evaluation datasets keep
/// their order. Iteration yields `Err` (naming the file) for an item that fails to load.
pub fn crop_dataloader(
    dataset: CropDataset,
    loader: &LoaderConfig,
    device: &Device,
) -> Arc<dyn DataLoader<CropBatch>> {
    let shuffle = dataset.mode() == CropMode::Train;
    crop_loader_over(dataset, loader, shuffle, device)
}

/// The same loader over any dataset of crops, e.g. a `ComposedDataset` of several
/// [`CropDataset`]s built with one config (RGB-D and RGB-only datasets can be mixed: `has_depth`
/// says which rows have depth).
pub fn crop_loader_over<D>(
    dataset: D,
    loader: &LoaderConfig,
    shuffle: bool,
    device: &Device,
) -> Arc<dyn DataLoader<CropBatch>>
where
    D: Dataset<CropItem> + 'static,
{
    let mut builder = DataLoaderBuilder::new(CropBatcher)
        .batch_size(loader.batch_size)
        .num_workers(loader.num_workers)
        .set_device(device.clone());
    if shuffle {
        builder = builder.shuffle(loader.shuffle_seed);
    }
    builder.build(dataset)
}
