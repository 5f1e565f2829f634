//! RGB-D material crops for the CAFN classifier (paper §III-B, §IV-A): preprocessing, train-time
//! augmentation, a Burn `Dataset` over a [`MaterialDataset`](crate::sample::MaterialDataset) split
//! and a `Batcher` producing `[N, 3, H, W]` RGB and `[N, C, H, W]` depth tensors.
//!
//! Pipeline for one crop ([`CropPreprocessor::prepare`]): resize RGB, depth and mask to the square
//! input (pad or stretch, intrinsics follow) → augment (train only: flip, colour jitter, depth
//! noise, depth dropout) → remove the background (mask) → encode depth (raw metric, min–max,
//! normals, HHA-like) → normalise RGB. Everything is configured by [`CropConfig`]
//! (`configs/crops.toml`). The pieces that need Burn (the `Dataset` impl, the batcher and the
//! loader) are behind the crate's `burn` feature.

pub mod augment;
#[cfg(feature = "burn")]
pub mod batcher;
pub mod config;
pub mod dataset;
pub mod depth_map;
pub mod encoding;
pub mod fixture;
pub mod frame_crop;
pub mod normals;
pub mod preprocess;
pub mod resize;
pub mod validate;

#[cfg(all(test, feature = "burn"))]
mod tests;

#[cfg(feature = "burn")]
pub use batcher::{CropBatch, CropBatcher, crop_dataloader, crop_loader_over};
pub use config::{
    AugmentConfig, CropConfig, DatasetIo, DepthEncoding, LoaderConfig, ResizeMethod, RgbNormalization,
};
pub use dataset::{CropDataset, CropItem, CropMode};
pub use depth_map::{CropIntrinsics, DepthMap};
pub use frame_crop::FrameCrop;
pub use preprocess::{CropInput, CropPreprocessor, PreparedCrop};
