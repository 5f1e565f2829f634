//! `confusion.png`: the row-normalised confusion matrix (truth rows, prediction columns) as a
//! labelled heat map with the percentage in every cell, like the paper's Fig. 5.

use std::path::Path;

use image::{DynamicImage, RgbImage};
use matmap_data::raster::heatmap::render_heatmap;

use crate::error::{Result, TrainError};
use crate::metrics::Confusion;

/// The confusion matrix `c` as a heat map (truth rows, prediction columns).
pub fn render_confusion(c: &Confusion, title: &str) -> RgbImage {
    render_heatmap(&c.classes, &c.classes, &c.counts, title)
}

pub fn write_confusion_png(path: &Path, c: &Confusion, title: &str) -> Result<()> {
    matmap_data::image_io::write_png(path, &DynamicImage::ImageRgb8(render_confusion(c, title)))
        .map_err(TrainError::from)
}
