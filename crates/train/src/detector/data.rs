//! Detection data for training: the YOLO-layout splits decoded and letterboxed to the network
//! input once (YOLOv5 also caches resized images), then per iteration copied, augmented and
//! stacked into a [`DetectionBatch`]. Keeping the letterboxed images costs `3·S²` bytes each
//! (77 kB at 160 px, 1.2 MB at 640 px).

use std::path::Path;

use burn::tensor::{Device, Tensor, TensorData};
use image::RgbImage;
use matmap_model::yolo::batch::image_to_chw;
use matmap_model::yolo::{DetectionBatch, LabelBox, Letterbox, TargetBox, YoloDataset};
use rayon::prelude::*;
use sha2::{Digest, Sha256};

use super::augment::{augment, item_rng};
use super::config::AugmentConfig;
use crate::detection_metrics::GroundTruth;
use crate::error::{Result, TrainError};

/// One split, letterboxed to `size × size`.
#[derive(Debug, Clone)]
pub struct LetterboxedSplit {
    /// Input side.
    pub size: u32,
    /// Images with their labels normalised to the input square.
    pub items: Vec<(RgbImage, Vec<LabelBox>)>,
    /// SHA-256 over the image file names and label rows, for `model.json`.
    pub hash: String,
}

impl LetterboxedSplit {
    /// Reads split `split` of the YOLO dataset at `root` (at most `limit` images, in name
    /// order) and letterboxes every image to `size`.
    pub fn load(root: &Path, split: &str, size: u32, limit: Option<usize>) -> Result<(Self, Vec<String>)> {
        let ds = YoloDataset::open_split(root, split).map_err(|e| TrainError::Config(e.to_string()))?;
        let n = limit.map_or(ds.len(), |l| l.min(ds.len()));
        let items: Vec<(RgbImage, Vec<LabelBox>)> = (0..n)
            .into_par_iter()
            .map(|i| {
                let item = ds.item(i).map_err(|e| TrainError::Config(e.to_string()))?;
                let (w, h) = item.image.dimensions();
                let lb = Letterbox::new(w, h, size);
                let labels = item.labels.iter().map(|l| lb.label_to_input(l)).collect();
                Ok((lb.apply(&item.image), labels))
            })
            .collect::<Result<_>>()?;
        let mut hasher = Sha256::new();
        for i in 0..n {
            if let Some((path, labels)) = ds.labels(i) {
                hasher.update(path.file_name().unwrap_or_default().as_encoded_bytes());
                for l in labels {
                    hasher.update(format!("{} {} {} {} {}\n", l.class, l.cx, l.cy, l.w, l.h).as_bytes());
                }
            }
        }
        let hash = format!("{:x}", hasher.finalize());
        Ok((LetterboxedSplit { size, items, hash }, ds.classes().to_vec()))
    }

    pub fn len(&self) -> usize {
        self.items.len()
    }

    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// Ground-truth boxes of item `index` in input pixels.
    pub fn truths(&self, index: usize) -> Vec<GroundTruth> {
        let s = self.size as f32;
        self.items[index]
            .1
            .iter()
            .map(|l| GroundTruth {
                bbox: [
                    (l.cx - l.w / 2.0) * s,
                    (l.cy - l.h / 2.0) * s,
                    (l.cx + l.w / 2.0) * s,
                    (l.cy + l.h / 2.0) * s,
                ],
                class: l.class,
            })
            .collect()
    }

    /// A batch of items `indices`; with `augment_with = Some((config, seed, epoch))` each image
    /// is augmented with its own seeded generator.
    pub fn batch(
        &self,
        indices: &[usize],
        augment_with: Option<(&AugmentConfig, u64, usize)>,
        device: &Device,
    ) -> DetectionBatch {
        let s = self.size as usize;
        let prepared: Vec<(Vec<f32>, Vec<LabelBox>)> = indices
            .par_iter()
            .map(|&i| {
                let (image, labels) = &self.items[i];
                match augment_with {
                    Some((config, seed, epoch)) => {
                        let (mut image, mut labels) = (image.clone(), labels.clone());
                        augment(&mut image, &mut labels, config, &mut item_rng(seed, epoch, i));
                        (image_to_chw(&image), labels)
                    }
                    None => (image_to_chw(image), labels.clone()),
                }
            })
            .collect();
        let mut pixels = Vec::with_capacity(indices.len() * 3 * s * s);
        let mut targets = Vec::new();
        for (image, (chw, labels)) in prepared.into_iter().enumerate() {
            pixels.extend(chw);
            targets.extend(labels.iter().map(|l| TargetBox {
                image,
                class: l.class,
                cx: l.cx,
                cy: l.cy,
                w: l.w,
                h: l.h,
            }));
        }
        let images = Tensor::from_data(TensorData::new(pixels, [indices.len(), 3, s, s]), device);
        DetectionBatch { images, targets }
    }
}
