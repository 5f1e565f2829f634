//! Reading one Washington frame group: RGB crop, 16-bit depth crop (mm), foreground mask and the
//! crop's position, with the three images checked to be the same size (mismatched
//! RGB/depth sizes are an error naming the file).

use std::path::Path;

use image::{DynamicImage, ImageBuffer, Luma, RgbImage};
use rayon::prelude::*;

use crate::error::{DataError, Result};
use crate::image_io::{self, Depth16, Gray8};
use crate::sample::{MaterialDataset, MaterialSample};

/// Millimetres per metre of Washington depth crops.
pub const MM_PER_M: f32 = 1000.0;

/// One decoded frame group.
#[derive(Debug, Clone)]
pub struct Crop {
    pub rgb: RgbImage,
    /// Millimetres, 0 = no depth.
    pub depth: Depth16,
    /// 255 = object, 0 = background.
    pub mask: Gray8,
    /// Top-left corner in the 640×480 frame, 1-based (`loc.txt`).
    pub loc: [u32; 2],
}

impl Crop {
    /// Depth in metres, row-major, 0.0 where missing (the convention of [`crate::RgbdFrame`]).
    pub fn depth_metres(&self) -> Vec<f32> {
        self.depth.pixels().map(|p| p[0] as f32 / MM_PER_M).collect()
    }
}

fn files(sample: &MaterialSample) -> Result<(&Path, &Path, [u32; 2])> {
    let missing =
        |what: &str| DataError::format(&sample.rgb, format!("sample has no {what}: not a Washington sample"));
    let depth = sample.depth.as_deref().ok_or_else(|| missing("depthcrop.png"))?;
    let mask = sample.mask.as_deref().ok_or_else(|| missing("maskcrop.png"))?;
    let loc = sample.loc.ok_or_else(|| missing("loc.txt position"))?;
    Ok((depth, mask, loc))
}

fn same_size(what: &Path, got: (u32, u32), rgb: &Path, want: (u32, u32)) -> Result<()> {
    if got == want {
        return Ok(());
    }
    Err(DataError::format(
        what,
        format!("is {}x{} but its RGB crop {} is {}x{}", got.0, got.1, rgb.display(), want.0, want.1),
    ))
}

/// A mask PNG: any bit depth, non-zero = object (the release's masks are binary).
pub fn read_nonzero_mask(path: &Path) -> Result<Gray8> {
    let bytes = std::fs::read(path).map_err(|e| DataError::io(path, e))?;
    Ok(match image_io::decode(&bytes, path)? {
        DynamicImage::ImageLuma16(m) => ImageBuffer::from_fn(m.width(), m.height(), |x, y| {
            Luma([if m.get_pixel(x, y)[0] > 0 { 255 } else { 0 }])
        }),
        other => {
            let g = other.to_luma8();
            ImageBuffer::from_fn(g.width(), g.height(), |x, y| {
                Luma([if g.get_pixel(x, y)[0] > 0 { 255 } else { 0 }])
            })
        }
    })
}

/// Decodes a sample's three images. Errors name the file: truncated or undecodable PNG, depth that
/// is not 16-bit single-channel, depth or mask of another size than the RGB crop.
pub fn load_crop(sample: &MaterialSample) -> Result<Crop> {
    let (depth_path, mask_path, loc) = files(sample)?;
    let rgb = image_io::read_rgb(&sample.rgb)?;
    let depth = image_io::read_depth16(depth_path)?;
    same_size(depth_path, depth.dimensions(), &sample.rgb, rgb.dimensions())?;
    let mask = read_nonzero_mask(mask_path)?;
    same_size(mask_path, mask.dimensions(), &sample.rgb, rgb.dimensions())?;
    Ok(Crop { rgb, depth, mask, loc })
}

/// Checks a sample's three images from their headers only (no pixel decoding): all readable, the
/// same size. Cheap enough to run over every sample before a long training run.
pub fn check_headers(sample: &MaterialSample) -> Result<(u32, u32)> {
    let (depth_path, mask_path, _) = files(sample)?;
    let want = image_io::dimensions(&sample.rgb)?;
    same_size(depth_path, image_io::dimensions(depth_path)?, &sample.rgb, want)?;
    same_size(mask_path, image_io::dimensions(mask_path)?, &sample.rgb, want)?;
    Ok(want)
}

/// [`check_headers`] over every sample, in parallel: the first problem found, naming its file.
pub fn check_all(ds: &MaterialDataset) -> Result<()> {
    ds.samples.par_iter().try_for_each(|s| check_headers(s).map(|_| ()))
}
