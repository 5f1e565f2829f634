//! One crop in memory → network input: resize, (augment), encode depth, normalise RGB, mask.
//!
//! Used by the training datasets and equally by inference (`matmap predict`, the mapper's MCN
//! stage on detector boxes), so a checkpoint sees the same preprocessing it was trained with.

use std::path::Path;

use image::RgbImage;
use rand_chacha::ChaCha8Rng;

use super::augment::{AugmentDraw, blur_planes, colour_jitter, depth_dropout, depth_noise, flip_planes};
use super::config::CropConfig;
use super::depth_map::{CropIntrinsics, DepthMap};
use super::encoding::encode_depth;
use super::resize::{Layout, resize_depth, resize_mask, resize_rgb};
use crate::error::{DataError, Result};
use crate::image_io::Gray8;

/// One crop as decoded from its files (or cut from a live frame).
#[derive(Debug, Clone, Copy)]
pub struct CropInput<'a> {
    pub rgb: &'a RgbImage,
    /// Metric depth registered to `rgb`, when the dataset has depth.
    pub depth: Option<&'a DepthMap>,
    /// Thresholded mask (non-zero = object), same size as `rgb`.
    pub mask: Option<&'a Gray8>,
    /// Intrinsics of the crop in its own pixels.
    pub intrinsics: CropIntrinsics,
    /// The file (or source) the crop came from, for error messages.
    pub origin: &'a Path,
}

/// Network input of one crop: planar `f32`, ready to be stacked into a batch.
#[derive(Debug, Clone, PartialEq)]
pub struct PreparedCrop {
    pub size: usize,
    /// `[3][size][size]`, normalised with the configured mean/std.
    pub rgb: Vec<f32>,
    /// `[depth_channels][size][size]`, encoded; all zeros when `has_depth` is false.
    pub depth: Vec<f32>,
    pub depth_channels: usize,
    /// False for RGB-only datasets (MINC, FMD): the depth branch input is zeros.
    pub has_depth: bool,
}

/// Applies a [`CropConfig`] to crops.
#[derive(Debug, Clone)]
pub struct CropPreprocessor {
    pub config: CropConfig,
}

impl CropPreprocessor {
    pub fn new(config: CropConfig) -> Self {
        CropPreprocessor { config }
    }

    /// Prepares one crop; `rng` is `Some` for training items (augmentation on) and `None` for
    /// evaluation and inference.
    pub fn prepare(&self, input: CropInput<'_>, mut rng: Option<&mut ChaCha8Rng>) -> Result<PreparedCrop> {
        let cfg = &self.config;
        let (w, h) = (input.rgb.width() as usize, input.rgb.height() as usize);
        if w == 0 || h == 0 {
            return Err(DataError::format(input.origin, "empty image (0 pixels)"));
        }
        check_sizes(&input, w, h)?;
        let jittered;
        let input = match rng.as_deref_mut() {
            Some(rng) if cfg.augment.enabled && cfg.augment.crop_jitter > 0.0 => {
                let window = jitter_window(w, h, cfg.augment.crop_jitter, rng);
                jittered = OwnedCrop::cut(&input, window);
                jittered.as_input(&input)
            }
            _ => input,
        };
        let (w, h) = (input.rgb.width() as usize, input.rgb.height() as usize);
        let size = cfg.crop_size;
        let layout = Layout::new(cfg.resize, w, h, size);
        let mut k = layout.intrinsics(input.intrinsics);
        let mut rgb = resize_rgb(input.rgb, &layout);
        let mut depth = input.depth.map(|d| resize_depth(d, &layout));
        let mut inside = layout.inside_map();
        // An empty mask (no object pixel, which happens on bad segmentations) would blank the
        // whole input; it says nothing about the object, so the crop is then used unmasked.
        let mut foreground = match input.mask {
            Some(m) if cfg.apply_mask && m.as_raw().iter().any(|v| *v != 0) => resize_mask(m, &layout),
            _ => inside.clone(),
        };

        if let Some(rng) = rng
            && cfg.augment.enabled
        {
            let draw = AugmentDraw::draw(&cfg.augment, size, rng);
            if draw.flip {
                flip_planes(&mut rgb, size);
                flip_planes(&mut inside, size);
                flip_planes(&mut foreground, size);
                if let Some(d) = depth.as_mut() {
                    flip_planes(d, size);
                }
                k.cx = size as f32 - 1.0 - k.cx;
            }
            if let Some(sigma) = draw.blur_sigma {
                blur_planes(&mut rgb, size, sigma);
            }
            colour_jitter(&mut rgb, &inside, &draw);
            if let Some(d) = depth.as_mut() {
                depth_noise(d, cfg.augment.depth_noise_scale, draw.noise_seed);
                depth_dropout(d, size, &draw.patches);
            }
        }

        let n = size * size;
        let channels = cfg.depth.channels();
        let has_depth = depth.is_some();
        let depth = match depth {
            Some(mut d) => {
                // Background depth is removed before encoding, so min–max ranges, HHA's lowest
                // point and normals are those of the object alone.
                for (z, fg) in d.iter_mut().zip(&foreground) {
                    if !fg {
                        *z = 0.0;
                    }
                }
                encode_depth(&cfg.depth, &d, size, &k)
            }
            None => vec![0.0; channels * n],
        };
        for c in 0..3 {
            let (mean, std) = (cfg.rgb.mean[c], cfg.rgb.std[c]);
            for (v, fg) in rgb[c * n..(c + 1) * n].iter_mut().zip(&foreground) {
                *v = if *fg { (*v - mean) / std } else { 0.0 };
            }
        }
        Ok(PreparedCrop { size, rgb, depth, depth_channels: channels, has_depth })
    }
}

/// The depth and mask sizes against the RGB crop's.
fn check_sizes(input: &CropInput<'_>, w: usize, h: usize) -> Result<()> {
    if let Some(d) = input.depth
        && (d.width, d.height) != (w, h)
    {
        return Err(DataError::format(
            input.origin,
            format!("depth is {}x{} but the RGB crop is {w}x{h}", d.width, d.height),
        ));
    }
    if let Some(m) = input.mask
        && (m.width() as usize, m.height() as usize) != (w, h)
    {
        return Err(DataError::format(
            input.origin,
            format!("mask is {}x{} but the RGB crop is {w}x{h}", m.width(), m.height()),
        ));
    }
    Ok(())
}

/// A window `[x0, y0, width, height]` of a `w`×`h` crop for crop jitter `j`: each side a
/// fraction in [1 − j, 1] of the crop's (at least one pixel), at a uniform position.
pub fn jitter_window(w: usize, h: usize, j: f32, rng: &mut ChaCha8Rng) -> [usize; 4] {
    use rand::RngExt;
    let j = j.clamp(0.0, 0.9);
    let mut side = |n: usize| ((n as f32 * rng.random_range(1.0 - j..=1.0)).round() as usize).clamp(1, n);
    let (ww, wh) = (side(w), side(h));
    let x0 = rng.random_range(0..=w - ww);
    let y0 = rng.random_range(0..=h - wh);
    [x0, y0, ww, wh]
}

/// A crop window cut out of a [`CropInput`]'s images.
struct OwnedCrop {
    rgb: RgbImage,
    depth: Option<DepthMap>,
    mask: Option<Gray8>,
    window: [usize; 4],
}

impl OwnedCrop {
    fn cut(input: &CropInput<'_>, window: [usize; 4]) -> OwnedCrop {
        let [x0, y0, ww, wh] = window;
        let rgb = image::imageops::crop_imm(input.rgb, x0 as u32, y0 as u32, ww as u32, wh as u32).to_image();
        let depth = input.depth.map(|d| {
            let mut data = Vec::with_capacity(ww * wh);
            for y in y0..y0 + wh {
                data.extend_from_slice(&d.data[y * d.width + x0..y * d.width + x0 + ww]);
            }
            DepthMap { width: ww, height: wh, data }
        });
        let mask = input
            .mask
            .map(|m| image::imageops::crop_imm(m, x0 as u32, y0 as u32, ww as u32, wh as u32).to_image());
        OwnedCrop { rgb, depth, mask, window }
    }

    fn as_input<'a>(&'a self, full: &CropInput<'a>) -> CropInput<'a> {
        let mut intrinsics = full.intrinsics;
        intrinsics.cx -= self.window[0] as f32;
        intrinsics.cy -= self.window[1] as f32;
        CropInput {
            rgb: &self.rgb,
            depth: self.depth.as_ref(),
            mask: self.mask.as_ref(),
            intrinsics,
            origin: full.origin,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::crops::augment::item_rng;
    use crate::crops::config::{AugmentConfig, DepthEncoding, ResizeMethod};
    use image::{Luma, Rgb};

    fn input_images(w: u32, h: u32) -> (RgbImage, DepthMap, Gray8) {
        let rgb = RgbImage::from_fn(w, h, |x, y| {
            Rgb([(x * 7 % 256) as u8, (y * 11 % 256) as u8, ((x + y) % 256) as u8])
        });
        let depth =
            DepthMap::from_fn(w as usize, h as usize, |x, y| 0.8 + 0.01 * x as f32 + 0.002 * y as f32);
        let mask = Gray8::from_fn(w, h, |x, _| Luma([if x >= 2 { 255 } else { 0 }]));
        (rgb, depth, mask)
    }

    fn config(encoding: DepthEncoding) -> CropConfig {
        CropConfig {
            crop_size: 16,
            resize: ResizeMethod::Stretch,
            apply_mask: false,
            depth: encoding,
            ..CropConfig::default()
        }
    }

    fn prepare(
        cfg: &CropConfig,
        rgb: &RgbImage,
        depth: Option<&DepthMap>,
        mask: Option<&Gray8>,
        rng: Option<&mut ChaCha8Rng>,
    ) -> PreparedCrop {
        let k = CropIntrinsics::centred(cfg.intrinsics.focal_px, rgb.width() as usize, rgb.height() as usize);
        let input = CropInput { rgb, depth, mask, intrinsics: k, origin: Path::new("mem.png") };
        CropPreprocessor::new(cfg.clone()).prepare(input, rng).unwrap()
    }

    #[test]
    fn normalisation_matches_mean_and_std() {
        let cfg = config(DepthEncoding::MinMax);
        let rgb = RgbImage::from_fn(16, 16, |x, y| Rgb([x as u8 * 16, y as u8 * 16, 200]));
        let out = prepare(&cfg, &rgb, None, None, None);
        assert_eq!(out.rgb.len(), 3 * 256);
        for y in 0..16 {
            for x in 0..16 {
                let px = rgb.get_pixel(x, y);
                for c in 0..3 {
                    let want = (px[c] as f32 / 255.0 - cfg.rgb.mean[c]) / cfg.rgb.std[c];
                    let got = out.rgb[c * 256 + (y * 16 + x) as usize];
                    assert!((got - want).abs() < 1e-5, "{got} vs {want}");
                }
            }
        }
        // No depth: zeros and the flag.
        assert!(!out.has_depth && out.depth.len() == 256 && out.depth.iter().all(|v| *v == 0.0));
    }

    #[test]
    fn shapes_per_encoding_and_no_depth_flag() {
        let (rgb, depth, _) = input_images(20, 12);
        for (enc, ch) in [
            (DepthEncoding::RawMetric { max_range_m: 4.0 }, 1),
            (DepthEncoding::MinMax, 1),
            (DepthEncoding::Normals, 3),
            (DepthEncoding::Hha { min_depth_m: 0.4, height_range_m: 1.0 }, 3),
        ] {
            let cfg = config(enc);
            let out = prepare(&cfg, &rgb, Some(&depth), None, None);
            assert_eq!((out.depth_channels, out.depth.len(), out.rgb.len()), (ch, ch * 256, 3 * 256));
            assert!(out.has_depth);
            assert!(out.depth.iter().all(|v| (0.0..=1.0).contains(v)));
            assert!(out.depth.iter().any(|v| *v > 0.0));
            let none = prepare(&cfg, &rgb, None, None, None);
            assert!(!none.has_depth && none.depth.len() == ch * 256 && none.depth.iter().all(|v| *v == 0.0));
        }
    }

    #[test]
    fn mask_and_padding_zero_every_channel() {
        let (rgb, depth, mask) = input_images(16, 8);
        let cfg = CropConfig { resize: ResizeMethod::Pad, apply_mask: true, ..config(DepthEncoding::MinMax) };
        let out = prepare(&cfg, &rgb, Some(&depth), Some(&mask), None);
        // 16×8 → 16×8 at rows 4..12; mask background is columns 0..2.
        for y in 0..16 {
            for x in 0..16 {
                let i = y * 16 + x;
                let fg = (4..12).contains(&y) && x >= 2;
                for c in 0..3 {
                    if !fg {
                        assert_eq!(out.rgb[c * 256 + i], 0.0, "rgb at {x},{y}");
                    }
                }
                if !fg {
                    assert_eq!(out.depth[i], 0.0, "depth at {x},{y}");
                }
            }
        }
        // Min–max is over the object only: its nearest pixel (x = 2, top row) is exactly 0 ...
        assert_eq!(out.depth[4 * 16 + 2], 0.0);
        // ... and the farthest is 1.
        assert!((out.depth[11 * 16 + 15] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn an_empty_mask_leaves_the_crop_unmasked() {
        let (rgb, depth, _) = input_images(16, 16);
        let cfg = CropConfig { apply_mask: true, ..config(DepthEncoding::MinMax) };
        let empty = Gray8::new(16, 16);
        let masked = prepare(&cfg, &rgb, Some(&depth), Some(&empty), None);
        assert_eq!(masked, prepare(&cfg, &rgb, Some(&depth), None, None));
        assert!(masked.depth.iter().filter(|v| **v > 0.0).count() > 200);
    }

    #[test]
    fn flip_moves_rgb_and_depth_together() {
        let (rgb, depth, _) = input_images(16, 16);
        let mut cfg = config(DepthEncoding::RawMetric { max_range_m: 4.0 });
        cfg.augment = AugmentConfig {
            flip_prob: 1.0,
            brightness: 0.0,
            contrast: 0.0,
            saturation: 0.0,
            depth_noise_scale: 0.0,
            dropout_prob: 0.0,
            ..AugmentConfig::default()
        };
        let plain = prepare(&cfg, &rgb, Some(&depth), None, None);
        let flipped = prepare(&cfg, &rgb, Some(&depth), None, Some(&mut item_rng(0, 0, 0)));
        for y in 0..16 {
            for x in 0..16 {
                let (i, j) = (y * 16 + x, y * 16 + 15 - x);
                for c in 0..3 {
                    assert!((flipped.rgb[c * 256 + i] - plain.rgb[c * 256 + j]).abs() < 1e-5);
                }
                assert_eq!(flipped.depth[i], plain.depth[j]);
            }
        }
        assert_ne!(flipped.rgb, plain.rgb);
    }

    #[test]
    fn flip_mirrors_normals() {
        // Normals of a flipped crop are the mirror images (n_x negated) of the unflipped ones,
        // because the principal point is flipped with the pixels.
        let (rgb, depth, _) = input_images(16, 16);
        let mut cfg = config(DepthEncoding::Normals);
        cfg.augment = AugmentConfig {
            flip_prob: 1.0,
            brightness: 0.0,
            contrast: 0.0,
            saturation: 0.0,
            depth_noise_scale: 0.0,
            dropout_prob: 0.0,
            ..AugmentConfig::default()
        };
        // An off-centre principal point and a short focal length, so a principal point that did
        // not flip with the pixels would change the normals.
        let k = CropIntrinsics { fx: 20.0, fy: 20.0, cx: 3.0, cy: 5.0 };
        let input =
            CropInput { rgb: &rgb, depth: Some(&depth), mask: None, intrinsics: k, origin: Path::new("m") };
        let pre = CropPreprocessor::new(cfg);
        let plain = pre.prepare(input, None).unwrap();
        let flipped = pre.prepare(input, Some(&mut item_rng(0, 0, 0))).unwrap();
        for y in 0..16 {
            for x in 0..16 {
                let (i, j) = (y * 16 + x, y * 16 + 15 - x);
                assert!((flipped.depth[i] - (1.0 - plain.depth[j])).abs() < 1e-3, "nx at {x},{y}");
                assert!((flipped.depth[256 + i] - plain.depth[256 + j]).abs() < 1e-3);
                assert!((flipped.depth[512 + i] - plain.depth[512 + j]).abs() < 1e-3);
            }
        }
    }

    #[test]
    fn crop_jitter_cuts_a_seeded_window_inside_the_crop() {
        for k in 0..200 {
            let [x0, y0, w, h] = jitter_window(24, 18, 0.4, &mut item_rng(1, 0, k));
            assert!(x0 + w <= 24 && y0 + h <= 18, "{k}: {x0} {y0} {w} {h}");
            assert!(w >= 14 && h >= 10, "{k}: at least 60 % of each side: {w} {h}");
        }
        let (rgb, depth, mask) = input_images(24, 18);
        let mut cfg = config(DepthEncoding::RawMetric { max_range_m: 4.0 });
        let plain = prepare(&cfg, &rgb, Some(&depth), Some(&mask), Some(&mut item_rng(9, 0, 3)));
        cfg.augment.crop_jitter = 0.4;
        let a = prepare(&cfg, &rgb, Some(&depth), Some(&mask), Some(&mut item_rng(9, 0, 3)));
        let b = prepare(&cfg, &rgb, Some(&depth), Some(&mask), Some(&mut item_rng(9, 0, 3)));
        assert_eq!(a, b);
        assert_ne!(a.rgb, plain.rgb);
        // Evaluation items are never jittered.
        assert_eq!(
            prepare(&cfg, &rgb, Some(&depth), Some(&mask), None),
            prepare(
                &config(DepthEncoding::RawMetric { max_range_m: 4.0 }),
                &rgb,
                Some(&depth),
                Some(&mask),
                None
            )
        );
    }

    #[test]
    fn augmentation_is_deterministic_per_seed() {
        let (rgb, depth, _) = input_images(24, 18);
        let mut cfg = config(DepthEncoding::RawMetric { max_range_m: 4.0 });
        cfg.augment.dropout_prob = 1.0;
        let a = prepare(&cfg, &rgb, Some(&depth), None, Some(&mut item_rng(9, 0, 3)));
        let b = prepare(&cfg, &rgb, Some(&depth), None, Some(&mut item_rng(9, 0, 3)));
        let c = prepare(&cfg, &rgb, Some(&depth), None, Some(&mut item_rng(10, 0, 3)));
        assert_eq!(a, b);
        assert_ne!(a.rgb, c.rgb);
        assert_ne!(a.depth, c.depth);
        // Dropout made holes that the unaugmented crop does not have.
        assert!(a.depth.contains(&0.0));
        assert!(prepare(&cfg, &rgb, Some(&depth), None, None).depth.iter().all(|v| *v > 0.0));
    }

    #[test]
    fn plane_normals_survive_resizing_with_the_intrinsics() {
        // A 40×30 crop of a tilted plane, padded up to 64²: the intrinsics are rescaled with the
        // pixels, so the normals of the resized crop are still the plane's.
        let (w, h) = (40usize, 30usize);
        let k = CropIntrinsics { fx: 60.0, fy: 60.0, cx: 25.0, cy: 12.0 };
        let n = {
            let v = [0.3f32, -0.5, -1.0];
            let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            [v[0] / l, v[1] / l, v[2] / l]
        };
        let depth = DepthMap::from_fn(w, h, |x, y| {
            let r = [(x as f32 - k.cx) / k.fx, (y as f32 - k.cy) / k.fy, 1.0];
            n[2] * 1.5 / (n[0] * r[0] + n[1] * r[1] + n[2] * r[2])
        });
        let rgb = RgbImage::new(w as u32, h as u32);
        let cfg = CropConfig { crop_size: 64, resize: ResizeMethod::Pad, ..config(DepthEncoding::Normals) };
        let input =
            CropInput { rgb: &rgb, depth: Some(&depth), mask: None, intrinsics: k, origin: Path::new("m") };
        let out = CropPreprocessor::new(cfg).prepare(input, None).unwrap();
        // 40×30 → 64×48 at rows 8..56; check away from the image border.
        for y in 10..54 {
            for x in 2..62 {
                for (c, nc) in n.iter().enumerate() {
                    let got = out.depth[c * 4096 + y * 64 + x];
                    assert!((got - (nc + 1.0) / 2.0).abs() < 2e-3, "({x},{y}) channel {c}: {got}");
                }
            }
        }
        assert!((0..3).all(|c| out.depth[c * 4096] == 0.0), "padding has no normal");
    }

    #[test]
    fn mismatched_sizes_name_the_origin() {
        let (rgb, _, _) = input_images(16, 16);
        let depth = DepthMap::from_fn(8, 8, |_, _| 1.0);
        let cfg = config(DepthEncoding::MinMax);
        let input = CropInput {
            rgb: &rgb,
            depth: Some(&depth),
            mask: None,
            intrinsics: CropIntrinsics::centred(500.0, 16, 16),
            origin: Path::new("crop_7.png"),
        };
        let err = CropPreprocessor::new(cfg).prepare(input, None).unwrap_err().to_string();
        assert!(err.contains("crop_7.png") && err.contains("8x8"), "{err}");
    }
}
