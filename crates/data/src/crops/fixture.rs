//! Small generated crop datasets on disk, for the tests and the loader benchmark
//! (`scripts/bench-crops.sh`). Files follow Washington RGB-D's layout and conventions:
//! `<cat>_<i>_1_<frame>_{crop,depthcrop,maskcrop}.png`, 16-bit millimetre depth, binary mask,
//! `loc` = 1-based top-left of the crop in a 640×480 frame.

use std::path::Path;

use image::{DynamicImage, Luma, Rgb, RgbImage};

use crate::error::Result;
use crate::image_io::{Depth16, Gray8, write_png};
use crate::sample::{MaterialDataset, MaterialSample};
use crate::taxonomy::Material;

/// Writes `count` crops into `dir` and returns their dataset (format `washington`). Sample `i` has
/// material `CLASSES[i % 10]`, a size between `min_side` and `2·min_side` pixels, a textured RGB
/// image, a tilted-plane depth about 0.6–1.6 m with a few holes, and an elliptical mask.
pub fn write_washington_like(dir: &Path, count: usize, min_side: u32) -> Result<MaterialDataset> {
    let mut samples = Vec::with_capacity(count);
    for i in 0..count {
        let material = Material::CLASSES[i % Material::NUM_CLASSES];
        let cat = material.name();
        let w = min_side + (i as u32 * 37) % (min_side + 1);
        let h = min_side + (i as u32 * 53) % (min_side + 1);
        let base = dir.join(format!("{cat}_{i}_1_{i}"));
        let rgb_path = base.with_file_name(format!("{cat}_{i}_1_{i}_crop.png"));
        let depth_path = base.with_file_name(format!("{cat}_{i}_1_{i}_depthcrop.png"));
        let mask_path = base.with_file_name(format!("{cat}_{i}_1_{i}_maskcrop.png"));
        let tint = material.colour();
        let rgb = RgbImage::from_fn(w, h, |x, y| {
            let t = ((x / 4 + y / 4 + i as u32) % 2) as u8 * 40;
            Rgb([tint[0].saturating_add(t), tint[1].saturating_sub(t), tint[2] ^ (x as u8)])
        });
        let tilt = 0.5 + (i % 7) as f32 * 0.1;
        let depth = Depth16::from_fn(w, h, |x, y| {
            if (x * 7 + y * 13 + i as u32).is_multiple_of(97) {
                return Luma([0]);
            }
            let z = 0.6 + 0.5 * tilt * (x as f32 / w as f32) + 0.5 * (y as f32 / h as f32);
            Luma([(z * 1000.0) as u16])
        });
        let (cx, cy) = (w as f32 / 2.0, h as f32 / 2.0);
        let mask = Gray8::from_fn(w, h, |x, y| {
            let (dx, dy) = ((x as f32 - cx) / cx, (y as f32 - cy) / cy);
            Luma([u8::from(dx * dx + dy * dy <= 1.0)])
        });
        write_png(&rgb_path, &DynamicImage::ImageRgb8(rgb))?;
        write_png(&depth_path, &DynamicImage::ImageLuma16(depth))?;
        write_png(&mask_path, &DynamicImage::ImageLuma8(mask))?;
        samples.push(MaterialSample {
            rgb: rgb_path,
            depth: Some(depth_path),
            mask: Some(mask_path),
            loc: Some([1 + (i as u32 * 29) % 300, 1 + (i as u32 * 31) % 200]),
            category: cat.to_string(),
            instance: Some(format!("{cat}_{i}")),
            video: Some(1),
            frame: Some(i as u32),
            material,
        });
    }
    Ok(MaterialDataset {
        format: "washington".into(),
        root: dir.to_path_buf(),
        samples,
        ..Default::default()
    })
}
