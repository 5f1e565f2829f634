//! `matmap eval map --plot DIR`: the map scores as figures. `iou.png`: one bar per material of
//! the ground truth, its IoU, with a tick at the ceiling of the same geometry and a dashed line at
//! the mean IoU. `confusion.png`: the voxel confusion ([`VoxelConfusion`]), row-normalised.

use std::path::{Path, PathBuf};

use image::DynamicImage;
use matmap_data::raster::bars::{Bar, render_bars};
use matmap_data::raster::heatmap::render_heatmap;

use crate::error::EvalError;
use crate::map::{MapScores, VoxelConfusion};

pub const IOU_PNG: &str = "iou.png";
pub const CONFUSION_PNG: &str = "confusion.png";

/// Writes both figures into `dir` (created if needed); `title` heads them (the map folder's
/// name). Returns the files written.
pub fn write_plots(dir: &Path, scores: &MapScores, title: &str) -> Result<Vec<PathBuf>, EvalError> {
    std::fs::create_dir_all(dir).map_err(|e| EvalError::Io { path: dir.to_path_buf(), source: e })?;
    let bars: Vec<Bar> = scores
        .per_material
        .iter()
        .filter(|m| m.gt_voxels > 0)
        .map(|m| Bar {
            label: format!("{} ({} voxels)", m.material.name(), m.gt_voxels),
            value: m.iou,
            tick: Some(m.ceiling_iou),
            colour: m.material.colour(),
        })
        .collect();
    let iou = render_bars(
        &format!("{title}: voxel IoU per material (tick: ceiling)"),
        &bars,
        Some((scores.mean_iou, "mean IoU")),
    );
    let confusion = render_confusion(&scores.confusion, &format!("{title}: voxels, truth by map label"));
    let mut written = Vec::new();
    for (name, img) in [(IOU_PNG, iou), (CONFUSION_PNG, confusion)] {
        let path = dir.join(name);
        matmap_data::image_io::write_png(&path, &DynamicImage::ImageRgb8(img))?;
        written.push(path);
    }
    Ok(written)
}

fn render_confusion(c: &VoxelConfusion, title: &str) -> image::RgbImage {
    render_heatmap(&c.truth, &c.predicted, &c.counts, title)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::{LabelledPoint, evaluate_map};
    use matmap_data::Material;
    use nalgebra::Isometry3;

    #[test]
    fn writes_both_figures_as_png() {
        let at = |x: f32, m: Material| LabelledPoint { p: [x, 0.01, 0.01], material: m.index() };
        let gt = [at(0.01, Material::Wood), at(0.06, Material::Glass)];
        let est = [at(0.01, Material::Wood), at(0.06, Material::Wood)];
        let scores = evaluate_map(&est, &[], &gt, &[], &Isometry3::identity(), 0.05);
        let dir = tempfile::tempdir().unwrap();
        let files = write_plots(&dir.path().join("plots"), &scores, "test").unwrap();
        assert_eq!(files.len(), 2);
        for f in files {
            let img = image::open(&f).unwrap().to_rgb8();
            assert!(img.width() > 100 && img.height() > 50, "{}", f.display());
            // Something besides the white background was drawn.
            assert!(img.pixels().any(|p| p.0 != [255, 255, 255]));
        }
    }
}
