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
        for y in 0..rows {
            let sy = reflect101(y as isize - border as isize, height);
            for x in 0..stride {
                let sx = reflect101(x as isize - border as isize, width);
                data[y * stride + x] = pixels[sy * width + sx];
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
        let mut px = vec![0u8; width * height];
        for y in 0..height {
            let fy = ((y as f32 + 0.5) * sy - 0.5).max(0.0);
            let y0 = (fy as usize).min(self.height - 1);
            let y1 = (y0 + 1).min(self.height - 1);
            let wy = fy - y0 as f32;
            for x in 0..width {
                let fx = ((x as f32 + 0.5) * sx - 0.5).max(0.0);
                let x0 = (fx as usize).min(self.width - 1);
                let x1 = (x0 + 1).min(self.width - 1);
                let wx = fx - x0 as f32;
                let p = |xx: usize, yy: usize| self.at(xx as isize, yy as isize) as f32;
                let top = p(x0, y0) * (1.0 - wx) + p(x1, y0) * wx;
                let bot = p(x0, y1) * (1.0 - wx) + p(x1, y1) * wx;
                px[y * width + x] = (top * (1.0 - wy) + bot * wy + 0.5) as u8;
            }
        }
        GrayImage::from_pixels(width, height, &px, self.border)
    }

    /// Separable Gaussian blur (`ksize × ksize`, standard deviation `sigma`), reflect-101 border.
    /// ORB-SLAM smooths each level with a 7×7, σ = 2 kernel before the BRIEF tests, because the
    /// single-pixel tests are otherwise dominated by noise (Rublee et al. §4).
    pub fn gaussian_blur(&self, ksize: usize, sigma: f32) -> GrayImage {
        let r = (ksize / 2) as isize;
        let mut k: Vec<f32> = (-r..=r).map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp()).collect();
        let s: f32 = k.iter().sum();
        k.iter_mut().for_each(|v| *v /= s);
        let (w, h) = (self.width, self.height);
        let mut tmp = vec![0f32; w * h];
        for y in 0..h {
            for x in 0..w {
                let mut acc = 0.0;
                for (j, kv) in k.iter().enumerate() {
                    let xx = reflect101(x as isize + j as isize - r, w);
                    acc += kv * self.at(xx as isize, y as isize) as f32;
                }
                tmp[y * w + x] = acc;
            }
        }
        let mut px = vec![0u8; w * h];
        for y in 0..h {
            for x in 0..w {
                let mut acc = 0.0;
                for (j, kv) in k.iter().enumerate() {
                    let yy = reflect101(y as isize + j as isize - r, h);
                    acc += kv * tmp[yy * w + x];
                }
                px[y * w + x] = (acc + 0.5).clamp(0.0, 255.0) as u8;
            }
        }
        GrayImage::from_pixels(w, h, &px, self.border)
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
    fn resize_halves_gradient() {
        let px: Vec<u8> = (0..16 * 4).map(|i| ((i % 16) * 10) as u8).collect();
        let img = GrayImage::from_pixels(16, 4, &px, 0).resized(8, 2);
        assert_eq!((img.width, img.height), (8, 2));
        let row: Vec<u8> = (0..8).map(|x| img.at(x, 0)).collect();
        assert!(row.windows(2).all(|w| w[1] > w[0]), "{row:?}");
    }
}
