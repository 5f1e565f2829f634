//! A contact sheet of a written sequence (a few frames: RGB, depth, material labels), read back
//! through the ordinary readers, for the README and for looking at the world.

use std::path::Path;

use image::imageops::{FilterType, overlay, resize};
use image::{DynamicImage, Rgb, RgbImage};

use matmap_data::error::{DataError, Result};
use matmap_data::image_io::{read_depth16, read_gray8, read_rgb, write_png};
use matmap_data::taxonomy::Material;
use matmap_data::tum_text::read_list;

/// A perceptual-ish ramp for depth: near = yellow, far = blue, 0 (no return) = black.
pub fn depth_colour(z: f64, max: f64) -> [u8; 3] {
    if z <= 0.0 {
        return [0, 0, 0];
    }
    let t = (z / max).clamp(0.0, 1.0);
    let lerp = |a: f64, b: f64, s: f64| (a + (b - a) * s).round() as u8;
    if t < 0.5 {
        let s = t * 2.0;
        [lerp(250.0, 40.0, s), lerp(230.0, 180.0, s), lerp(40.0, 120.0, s)]
    } else {
        let s = (t - 0.5) * 2.0;
        [lerp(40.0, 50.0, s), lerp(180.0, 40.0, s), lerp(120.0, 160.0, s)]
    }
}

/// Builds the sheet: `frames` rows evenly spread over the sequence, columns RGB | depth | labels,
/// each `thumb_w` pixels wide.
pub fn contact_sheet(seq: &Path, frames: usize, thumb_w: u32) -> Result<RgbImage> {
    let rgb_list = read_list(&seq.join("rgb.txt"))?;
    let depth_list = read_list(&seq.join("depth.txt"))?;
    let label_list = read_list(&seq.join("labels.txt"))?;
    if rgb_list.is_empty() || rgb_list.len() != depth_list.len() || rgb_list.len() != label_list.len() {
        return Err(DataError::format(
            seq,
            "rgb.txt, depth.txt and labels.txt must list the same, non-zero number of frames",
        ));
    }
    let scale = matmap_data::frame::Camera::load(&seq.join("camera.json"))?.depth_scale;
    let n = frames.clamp(1, rgb_list.len());
    let mut rows: Vec<[RgbImage; 3]> = Vec::new();
    for k in 0..n {
        let i = if n == 1 { 0 } else { k * (rgb_list.len() - 1) / (n - 1) };
        let file = |l: &matmap_data::tum_text::ListEntry| {
            seq.join(l.fields.first().map(String::as_str).unwrap_or(""))
        };
        let rgb = read_rgb(&file(&rgb_list[i]))?;
        let d = read_depth16(&file(&depth_list[i]))?;
        let l = read_gray8(&file(&label_list[i]))?;
        let depth = RgbImage::from_fn(d.width(), d.height(), |x, y| {
            Rgb(depth_colour(d.get_pixel(x, y)[0] as f64 / scale, 5.0))
        });
        let labels = RgbImage::from_fn(l.width(), l.height(), |x, y| {
            Rgb(Material::from_index(l.get_pixel(x, y)[0]).unwrap_or(Material::Unlabeled).colour())
        });
        let th = (thumb_w as f64 * rgb.height() as f64 / rgb.width() as f64).round() as u32;
        rows.push([rgb, depth, labels].map(|im| resize(&im, thumb_w, th.max(1), FilterType::Triangle)));
    }
    let (tw, th) = (rows[0][0].width(), rows[0][0].height());
    let gap = 4;
    let mut sheet = RgbImage::from_pixel(3 * tw + 4 * gap, n as u32 * (th + gap) + gap, Rgb([255, 255, 255]));
    for (r, row) in rows.iter().enumerate() {
        for (c, im) in row.iter().enumerate() {
            overlay(
                &mut sheet,
                im,
                (gap + c as u32 * (tw + gap)) as i64,
                (gap + r as u32 * (th + gap)) as i64,
            );
        }
    }
    Ok(sheet)
}

pub fn write_contact_sheet(seq: &Path, out: &Path, frames: usize, thumb_w: u32) -> Result<()> {
    write_png(out, &DynamicImage::ImageRgb8(contact_sheet(seq, frames, thumb_w)?))
}
