//! Resizing a crop of any size to the square network input, for RGB, depth and mask together.
//!
//! RGB is filtered (separable triangle filter: bilinear when enlarging, area-aware when shrinking). Depth is bilinear where the
//! four source neighbours are valid and on one surface (relative spread at most
//! [`MAX_BLEND_SPREAD`]), nearest neighbour elsewhere, so invalid depth (0) and depth edges are
//! never blended into "flying pixels" between an object and its background, while smooth surfaces
//! stay smooth (a staircase would give noisy normals). The mask is nearest neighbour. The
//! intrinsics follow the same transform so normals and HHA stay metrically correct.

use image::RgbImage;

use super::config::ResizeMethod;
use super::depth_map::{CropIntrinsics, DepthMap};
use crate::image_io::Gray8;

/// Largest `(max − min) / min` of four depth neighbours that are still interpolated: 3 % is well
/// above the Kinect's noise at object range (≈ 1 % at 2 m) and well below an object/background step.
pub const MAX_BLEND_SPREAD: f32 = 0.03;

/// Where a `src_w`×`src_h` crop lands inside the `size`×`size` input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Layout {
    pub size: usize,
    pub src_w: usize,
    pub src_h: usize,
    /// Size of the resized image inside the input.
    pub w: usize,
    pub h: usize,
    /// Top-left offset of the resized image (padding on the left/top).
    pub ox: usize,
    pub oy: usize,
}

impl Layout {
    pub fn new(method: ResizeMethod, src_w: usize, src_h: usize, size: usize) -> Layout {
        let (w, h) = match method {
            ResizeMethod::Stretch => (size, size),
            ResizeMethod::Pad => {
                let s = size as f64 / src_w.max(src_h) as f64;
                let w = ((src_w as f64 * s).round() as usize).clamp(1, size);
                let h = ((src_h as f64 * s).round() as usize).clamp(1, size);
                (w, h)
            }
        };
        Layout { size, src_w, src_h, w, h, ox: (size - w) / 2, oy: (size - h) / 2 }
    }

    fn scale(&self) -> (f32, f32) {
        (self.w as f32 / self.src_w as f32, self.h as f32 / self.src_h as f32)
    }

    /// Intrinsics of the resized, padded input: pixel centres map as `(u + ½)·s − ½ + offset`.
    pub fn intrinsics(&self, k: CropIntrinsics) -> CropIntrinsics {
        let (sx, sy) = self.scale();
        CropIntrinsics {
            fx: k.fx * sx,
            fy: k.fy * sy,
            cx: (k.cx + 0.5) * sx - 0.5 + self.ox as f32,
            cy: (k.cy + 0.5) * sy - 0.5 + self.oy as f32,
        }
    }

    /// Source pixel of output pixel (x, y) inside the resized area (nearest neighbour).
    fn source(&self, x: usize, y: usize) -> (usize, usize) {
        // floor((x' + ½) · src / w): the source pixel whose area holds the output pixel's centre.
        let sx = ((2 * (x - self.ox) + 1) * self.src_w) / (2 * self.w);
        let sy = ((2 * (y - self.oy) + 1) * self.src_h) / (2 * self.h);
        (sx.min(self.src_w - 1), sy.min(self.src_h - 1))
    }

    /// Whether output pixel (x, y) shows the image (not padding).
    pub fn contains(&self, x: usize, y: usize) -> bool {
        x >= self.ox && x < self.ox + self.w && y >= self.oy && y < self.oy + self.h
    }

    /// The inside-the-image map of the whole input.
    pub fn inside_map(&self) -> Vec<bool> {
        let n = self.size;
        (0..n * n).map(|i| self.contains(i % n, i / n)).collect()
    }
}

/// RGB in [0, 1], planar `[3][size][size]`, zero in the padding. Separable triangle filter whose
/// support widens with the shrink factor (area-aware when shrinking, bilinear when enlarging),
/// written straight into the planar output without an intermediate 8-bit image.
pub fn resize_rgb(img: &RgbImage, layout: &Layout) -> Vec<f32> {
    let (sw, sh) = (img.width() as usize, img.height() as usize);
    let n = layout.size;
    let wx = filter_weights(sw, layout.w);
    let wy = filter_weights(sh, layout.h);
    let raw = img.as_raw();
    // Horizontal pass: [sh][w][3].
    let mut tmp = vec![0.0f32; sh * layout.w * 3];
    for y in 0..sh {
        let row = &raw[y * sw * 3..(y + 1) * sw * 3];
        for (x, (start, weights)) in wx.iter().enumerate() {
            let mut acc = [0.0f32; 3];
            for (k, w) in weights.iter().enumerate() {
                let p = 3 * (start + k);
                acc[0] += w * row[p] as f32;
                acc[1] += w * row[p + 1] as f32;
                acc[2] += w * row[p + 2] as f32;
            }
            tmp[(y * layout.w + x) * 3..(y * layout.w + x) * 3 + 3].copy_from_slice(&acc);
        }
    }
    // Vertical pass into the padded planar output.
    let mut out = vec![0.0f32; 3 * n * n];
    for (y, (start, weights)) in wy.iter().enumerate() {
        let o = (y + layout.oy) * n + layout.ox;
        for x in 0..layout.w {
            let mut acc = [0.0f32; 3];
            for (k, w) in weights.iter().enumerate() {
                let p = ((start + k) * layout.w + x) * 3;
                acc[0] += w * tmp[p];
                acc[1] += w * tmp[p + 1];
                acc[2] += w * tmp[p + 2];
            }
            for (c, a) in acc.iter().enumerate() {
                out[c * n * n + o + x] = (a / 255.0).clamp(0.0, 1.0);
            }
        }
    }
    out
}

/// For each of `dst` output pixels, the first source pixel and the normalised triangle-filter
/// weights of the source pixels from there on.
fn filter_weights(src: usize, dst: usize) -> Vec<(usize, Vec<f32>)> {
    let ratio = src as f32 / dst as f32;
    let support = ratio.max(1.0);
    (0..dst)
        .map(|i| {
            let centre = (i as f32 + 0.5) * ratio - 0.5;
            let lo = ((centre - support).floor() + 1.0).max(0.0) as usize;
            let hi = ((centre + support).ceil() as usize).min(src - 1);
            let mut weights: Vec<f32> =
                (lo..=hi).map(|j| (1.0 - (j as f32 - centre).abs() / support).max(0.0)).collect();
            let sum: f32 = weights.iter().sum();
            if sum > 0.0 {
                weights.iter_mut().for_each(|w| *w /= sum);
            } else {
                // Only reachable at the very edge: take the nearest pixel.
                weights = vec![1.0];
                return (centre.round().clamp(0.0, (src - 1) as f32) as usize, weights);
            }
            (lo, weights)
        })
        .collect()
}

/// Depth in metres, `[size][size]`, 0 (invalid) in the padding; bilinear on smooth valid
/// surfaces, nearest neighbour elsewhere (see the module docs).
pub fn resize_depth(depth: &DepthMap, layout: &Layout) -> Vec<f32> {
    let n = layout.size;
    let mut out = vec![0.0f32; n * n];
    let (rx, ry) = (layout.src_w as f32 / layout.w as f32, layout.src_h as f32 / layout.h as f32);
    // Continuous source coordinate of each output pixel centre, clamped to the pixel centres:
    // (first neighbour, second neighbour, weight of the second, nearest).
    let taps = |count: usize, ratio: f32, src: usize| -> Vec<(usize, usize, f32, usize)> {
        (0..count)
            .map(|i| {
                let f = ((i as f32 + 0.5) * ratio - 0.5).clamp(0.0, (src - 1) as f32);
                let a = f.floor() as usize;
                let nearest = (((2 * i + 1) * src) / (2 * count)).min(src - 1);
                (a, (a + 1).min(src - 1), f - a as f32, nearest)
            })
            .collect()
    };
    let cols = taps(layout.w, rx, layout.src_w);
    let rows = taps(layout.h, ry, layout.src_h);
    let at = |x: usize, y: usize| depth.data[y * depth.width + x];
    for (y, &(y0, y1, ty, yn)) in rows.iter().enumerate() {
        let o = (y + layout.oy) * n + layout.ox;
        for (x, &(x0, x1, tx, xn)) in cols.iter().enumerate() {
            let q = [at(x0, y0), at(x1, y0), at(x0, y1), at(x1, y1)];
            let lo = q[0].min(q[1]).min(q[2]).min(q[3]);
            let hi = q[0].max(q[1]).max(q[2]).max(q[3]);
            out[o + x] = if lo > 0.0 && hi - lo <= MAX_BLEND_SPREAD * lo {
                let top = q[0] + (q[1] - q[0]) * tx;
                let bottom = q[2] + (q[3] - q[2]) * tx;
                top + (bottom - top) * ty
            } else {
                at(xn, yn)
            };
        }
    }
    out
}

/// Foreground map `[size][size]`, nearest neighbour, background in the padding. The mask has
/// already been thresholded (non-zero = foreground).
pub fn resize_mask(mask: &Gray8, layout: &Layout) -> Vec<bool> {
    let n = layout.size;
    let mut out = vec![false; n * n];
    for y in layout.oy..layout.oy + layout.h {
        for x in layout.ox..layout.ox + layout.w {
            let (sx, sy) = layout.source(x, y);
            out[y * n + x] = mask.get_pixel(sx as u32, sy as u32)[0] != 0;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pad_keeps_aspect_and_centres() {
        let l = Layout::new(ResizeMethod::Pad, 200, 100, 64);
        assert_eq!((l.w, l.h, l.ox, l.oy), (64, 32, 0, 16));
        assert!(!l.contains(10, 15) && l.contains(10, 16) && l.contains(63, 47) && !l.contains(63, 48));
        let s = Layout::new(ResizeMethod::Stretch, 200, 100, 64);
        assert_eq!((s.w, s.h, s.ox, s.oy), (64, 64, 0, 0));
    }

    #[test]
    fn intrinsics_follow_the_resize() {
        // A 100×50 crop with its principal point at the centre stays centred after padding.
        let k = CropIntrinsics::centred(500.0, 100, 50);
        let l = Layout::new(ResizeMethod::Pad, 100, 50, 64);
        let r = l.intrinsics(k);
        assert!((r.fx - 320.0).abs() < 1e-4 && (r.fy - 320.0).abs() < 1e-4);
        assert!((r.cx - 31.5).abs() < 1e-4 && (r.cy - 31.5).abs() < 1e-4, "{r:?}");
    }

    #[test]
    fn rgb_resize_is_exact_on_constants_and_ramps_and_averages_when_shrinking() {
        // Identity size: pixels unchanged.
        let img = RgbImage::from_fn(9, 7, |x, y| image::Rgb([(x * 20) as u8, (y * 30) as u8, 77]));
        let l = Layout::new(ResizeMethod::Stretch, 9, 7, 9);
        let l = Layout { h: 7, ..l };
        let out = resize_rgb(&img, &l);
        assert!(
            (out[3 * 9 + 4] - 80.0 / 255.0).abs() < 1e-6 && (out[81 + 3 * 9 + 4] - 90.0 / 255.0).abs() < 1e-6
        );
        // Enlarging a horizontal ramp gives a ramp (bilinear) inside the image.
        let ramp = RgbImage::from_fn(8, 8, |x, _| image::Rgb([(x * 30) as u8, 0, 0]));
        let out = resize_rgb(&ramp, &Layout::new(ResizeMethod::Stretch, 8, 8, 16));
        for x in 1..15 {
            let want = 30.0 * ((x as f32 + 0.5) / 2.0 - 0.5) / 255.0;
            assert!((out[5 * 16 + x] - want).abs() < 1e-5, "x = {x}");
        }
        // Shrinking a 1-pixel checkerboard by 4 averages it to mid-grey (no aliasing).
        let checker = RgbImage::from_fn(64, 64, |x, y| {
            let v = if (x + y) % 2 == 0 { 255 } else { 0 };
            image::Rgb([v, v, v])
        });
        let out = resize_rgb(&checker, &Layout::new(ResizeMethod::Stretch, 64, 64, 16));
        assert!(out.iter().all(|v| (v - 0.5).abs() < 0.05), "{:?}", &out[..16]);
    }

    #[test]
    fn smooth_depth_is_interpolated_and_edges_are_not() {
        // A gentle ramp (1 mm per pixel at 1 m) is resampled linearly ...
        let d = DepthMap::from_fn(8, 8, |x, _| 1.0 + 0.001 * x as f32);
        let l = Layout::new(ResizeMethod::Stretch, 8, 8, 16);
        let r = resize_depth(&d, &l);
        for x in 1..15 {
            let want = 1.0 + 0.001 * ((x as f32 + 0.5) / 2.0 - 0.5);
            assert!((r[5 * 16 + x] - want).abs() < 1e-6, "x = {x}: {}", r[5 * 16 + x]);
        }
        // ... while a hole and a 1 m step stay crisp: no value between the two surfaces.
        let e = DepthMap::from_fn(8, 8, |x, y| {
            if x == 2 && y == 2 {
                0.0
            } else if x < 4 {
                1.0
            } else {
                2.0
            }
        });
        let r = resize_depth(&e, &l);
        assert!(r.iter().all(|z| *z == 0.0 || *z == 1.0 || *z == 2.0));
        assert!(r.contains(&0.0));
    }

    #[test]
    fn nearest_depth_keeps_values_and_pads_invalid() {
        let d = DepthMap::from_fn(4, 2, |x, y| 1.0 + x as f32 + 10.0 * y as f32);
        let l = Layout::new(ResizeMethod::Pad, 4, 2, 8);
        let r = resize_depth(&d, &l);
        // 4×2 → 8×4 at offset (0, 2): every source value appears as a 2×2 block.
        assert_eq!(r[0], 0.0);
        assert_eq!(r[2 * 8], 1.0);
        assert_eq!(r[2 * 8 + 1], 1.0);
        assert_eq!(r[3 * 8 + 7], 4.0);
        assert_eq!(r[5 * 8 + 7], 14.0);
        assert_eq!(r[6 * 8], 0.0);
    }
}
