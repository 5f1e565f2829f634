//! 8-bit grey images with a replicated border, the buffers the ORB pyramid works on.
//!
//! ORB-SLAM pads every pyramid level by `EDGE_THRESHOLD` pixels (reflect-101) so that FAST, the
//! intensity-centroid patch and the steered BRIEF pattern can read around keypoints near the
//! image edge without bounds checks in the inner loops; we do the same.

/// A grey image of `width × height` pixels stored with `border` extra pixels on every side.
#[derive(Debug, Clone)]
pub struct GrayImage {
    pub width: usize,
    pub height: usize,
    pub border: usize,
    /// Row stride of `data` (`width + 2 * border`).
    pub stride: usize,
    pub data: Vec<u8>,
}

/// Reflect-101 index (`gfedcb|abcdefgh|gfedcba`), OpenCV's default border.
fn reflect101(i: isize, n: usize) -> usize {
    let n = n as isize;
    if n == 1 {
        return 0;
    }
    let period = 2 * (n - 1);
    let mut i = i.rem_euclid(period);
    if i >= n {
        i = period - i;
    }
    i as usize
}

impl GrayImage {
    /// Wraps `pixels` (row-major, `width × height`) and fills a reflect-101 border.
    pub fn from_pixels(width: usize, height: usize, pixels: &[u8], border: usize) -> GrayImage {
        assert_eq!(pixels.len(), width * height, "pixel buffer does not match its size");
        let stride = width + 2 * border;
        let rows = height + 2 * border;
        let mut data = vec![0u8; stride * rows];
        // Source column of every padded column, computed once.
        let cols: Vec<usize> = (0..stride).map(|x| reflect101(x as isize - border as isize, width)).collect();
        for y in 0..rows {
            let sy = reflect101(y as isize - border as isize, height);
            let src = &pixels[sy * width..(sy + 1) * width];
            let dst = &mut data[y * stride..(y + 1) * stride];
            dst[border..border + width].copy_from_slice(src);
            for x in (0..border).chain(border + width..stride) {
                dst[x] = src[cols[x]];
            }
        }
        GrayImage { width, height, border, stride, data }
    }

    /// Luma of an RGB image, with the ITU-R BT.601 weights OpenCV's `RGB2GRAY` uses.
    pub fn from_rgb(rgb: &image::RgbImage, border: usize) -> GrayImage {
        let (w, h) = (rgb.width() as usize, rgb.height() as usize);
        let px: Vec<u8> = rgb
            .pixels()
            .map(|p| {
                let [r, g, b] = p.0;
                ((299 * r as u32 + 587 * g as u32 + 114 * b as u32 + 500) / 1000) as u8
            })
            .collect();
        GrayImage::from_pixels(w, h, &px, border)
    }

    /// Pixel at image coordinates (x, y); may reach `border` pixels outside the image.
    #[inline]
    pub fn at(&self, x: isize, y: isize) -> u8 {
        let b = self.border as isize;
        self.data[((y + b) as usize) * self.stride + (x + b) as usize]
    }

    /// Index into `data` of image pixel (x, y).
    #[inline]
    pub fn index(&self, x: isize, y: isize) -> usize {
        let b = self.border as isize;
        ((y + b) as usize) * self.stride + (x + b) as usize
    }

    /// The interior pixels, row-major, without border.
    pub fn interior(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.width * self.height);
        for y in 0..self.height {
            let s = self.index(0, y as isize);
            out.extend_from_slice(&self.data[s..s + self.width]);
        }
        out
    }

    /// Bilinear resize to `width × height` (pixel centres aligned, as OpenCV's `INTER_LINEAR`).
    pub fn resized(&self, width: usize, height: usize) -> GrayImage {
        let sx = self.width as f32 / width as f32;
        let sy = self.height as f32 / height as f32;
        let taps = |n_out: usize, n_in: usize, s: f32| -> Vec<(usize, usize, f32)> {
            (0..n_out)
                .map(|i| {
                    let f = ((i as f32 + 0.5) * s - 0.5).max(0.0);
                    let i0 = (f as usize).min(n_in - 1);
                    (i0, (i0 + 1).min(n_in - 1), f - i0 as f32)
                })
                .collect()
        };
        let xt = taps(width, self.width, sx);
        let yt = taps(height, self.height, sy);
        let mut px = vec![0u8; width * height];
        for (y, &(y0, y1, wy)) in yt.iter().enumerate() {
            let r0 = &self.data[self.index(0, y0 as isize)..][..self.width];
            let r1 = &self.data[self.index(0, y1 as isize)..][..self.width];
            let out = &mut px[y * width..(y + 1) * width];
            for (o, &(x0, x1, wx)) in out.iter_mut().zip(&xt) {
                let top = r0[x0] as f32 * (1.0 - wx) + r0[x1] as f32 * wx;
                let bot = r1[x0] as f32 * (1.0 - wx) + r1[x1] as f32 * wx;
                *o = (top * (1.0 - wy) + bot * wy + 0.5) as u8;
            }
        }
        GrayImage::from_pixels(width, height, &px, self.border)
    }

    /// Separable Gaussian blur (`ksize × ksize`, standard deviation `sigma`), reflect-101 border.
    /// ORB-SLAM smooths each level with a 7×7, σ = 2 kernel before the BRIEF tests, because the
    /// single-pixel tests are otherwise dominated by noise (Rublee et al. §4).
    pub fn gaussian_blur(&self, ksize: usize, sigma: f32) -> GrayImage {
        let r = ksize / 2;
        let k: Vec<f32> = {
            let k: Vec<f32> = (0..=2 * r)
                .map(|i| (-((i as f32 - r as f32).powi(2)) / (2.0 * sigma * sigma)).exp())
                .collect();
            let s: f32 = k.iter().sum();
            k.iter().map(|v| v / s).collect()
        };
        let (w, h) = (self.width, self.height);
        if r > self.border {
            // The border is too thin to read the taps from: pad first.
            return GrayImage::from_pixels(w, h, &self.interior(), r)
                .gaussian_blur(ksize, sigma)
                .with_border(self.border);
        }
        // Horizontal pass over the interior rows plus r rows above and below (read from the border,
        // which already is reflect-101), then the vertical pass. Both run tap by tap over whole
        // rows so the compiler vectorises them; every output still sums its taps in kernel
        // order from 0.0, so the result is bit-identical to a per-pixel loop.
        let rows = h + 2 * r;
        let mut tmp = vec![0f32; w * rows];
        let mut src = vec![0f32; w + 2 * r];
        for yy in 0..rows {
            let y = yy as isize - r as isize;
            let start = self.index(-(r as isize), y);
            for (d, &v) in src.iter_mut().zip(&self.data[start..start + w + 2 * r]) {
                *d = v as f32;
            }
            // The first tap initialises the sum: `0.0 + k₀v` is `k₀v` exactly (v ≥ 0).
            let dst = &mut tmp[yy * w..(yy + 1) * w];
            for (d, &v) in dst.iter_mut().zip(&src[..w]) {
                *d = k[0] * v;
            }
            for (j, &kv) in k.iter().enumerate().skip(1) {
                for (d, &v) in dst.iter_mut().zip(&src[j..j + w]) {
                    *d += kv * v;
                }
            }
        }
        let mut px = vec![0u8; w * h];
        let mut acc = vec![0f32; w];
        for y in 0..h {
            for (a, &v) in acc.iter_mut().zip(&tmp[y * w..(y + 1) * w]) {
                *a = k[0] * v;
            }
            for (j, &kv) in k.iter().enumerate().skip(1) {
                for (a, &v) in acc.iter_mut().zip(&tmp[(y + j) * w..(y + j + 1) * w]) {
                    *a += kv * v;
                }
            }
            for (o, &a) in px[y * w..(y + 1) * w].iter_mut().zip(&acc) {
                *o = (a + 0.5).clamp(0.0, 255.0) as u8;
            }
        }
        GrayImage::from_pixels(w, h, &px, self.border)
    }

    /// The same image with a different border width.
    pub fn with_border(&self, border: usize) -> GrayImage {
        GrayImage::from_pixels(self.width, self.height, &self.interior(), border)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn border_reflects_101() {
        let img = GrayImage::from_pixels(3, 1, &[1, 2, 3], 2);
        let row: Vec<u8> = (-2..5).map(|x| img.at(x, 0)).collect();
        assert_eq!(row, vec![3, 2, 1, 2, 3, 2, 1]);
        assert_eq!(img.at(1, -1), 2);
    }

    #[test]
    fn blur_keeps_constant_and_smooths_impulse() {
        let flat = GrayImage::from_pixels(9, 9, &[100; 81], 3).gaussian_blur(7, 2.0);
        assert!(flat.interior().iter().all(|&v| v == 100));
        let mut px = vec![0u8; 81];
        px[40] = 255;
        let b = GrayImage::from_pixels(9, 9, &px, 3).gaussian_blur(7, 2.0);
        let c = b.at(4, 4);
        assert!(c > 0 && c < 40, "centre {c}");
        assert_eq!(b.at(3, 4), b.at(5, 4));
    }

    #[test]
    fn blur_matches_direct_convolution_at_the_borders() {
        let (w, h) = (11usize, 7usize);
        let px: Vec<u8> = (0..w * h).map(|i| ((i * 97 + 13) % 251) as u8).collect();
        for border in [0usize, 3, 19] {
            let b = GrayImage::from_pixels(w, h, &px, border).gaussian_blur(7, 2.0);
            let k: Vec<f64> = (-3i32..=3).map(|i| (-(i * i) as f64 / 8.0).exp()).collect();
            let ks: f64 = k.iter().sum();
            for y in 0..h {
                for x in 0..w {
                    let mut acc = 0.0;
                    for (j, kj) in k.iter().enumerate() {
                        for (i, ki) in k.iter().enumerate() {
                            let yy = reflect101(y as isize + j as isize - 3, h);
                            let xx = reflect101(x as isize + i as isize - 3, w);
                            acc += kj * ki * px[yy * w + xx] as f64;
                        }
                    }
                    let want = acc / (ks * ks);
                    let got = b.at(x as isize, y as isize) as f64;
                    assert!((got - want).abs() <= 1.0, "({x},{y}) border {border}: {got} vs {want}");
                }
            }
        }
    }

    #[test]
    fn resize_halves_gradient() {
        let px: Vec<u8> = (0..16 * 4).map(|i| ((i % 16) * 10) as u8).collect();
        let img = GrayImage::from_pixels(16, 4, &px, 0).resized(8, 2);
        assert_eq!((img.width, img.height), (8, 2));
        let row: Vec<u8> = (0..8).map(|x| img.at(x, 0)).collect();
        assert!(row.windows(2).all(|w| w[1] > w[0]), "{row:?}");
    }
}
