//! Train-time augmentation of a resized crop, seeded per (seed, epoch, sample).
//!
//! The paper does not describe augmentation; these are the usual photometric and geometric ones
//! plus two depth-specific ones that mimic the sensor: axial Kinect noise (Nguyen, Izadi, Lovell
//! 2012: σ(z) = 0.0012 + 0.0019 (z − 0.4)² m, angle term left out) and dropout patches (the holes
//! a structured-light sensor leaves on glass, dark rubber and grazing metal).
//!
//! All parameters are drawn from the item's RNG in a fixed order before any pixel is touched, and
//! the per-pixel noise uses its own RNG seeded from the first, so the draws for one augmentation
//! do not depend on how many valid pixels the crop has.

use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::config::AugmentConfig;

/// The RNG of one item in one epoch. Mixing with SplitMix64 makes neighbouring seeds, epochs and
/// indices give unrelated streams.
pub fn item_rng(seed: u64, epoch: u64, sample: u64) -> ChaCha8Rng {
    let h = splitmix64(splitmix64(splitmix64(seed) ^ epoch) ^ sample);
    ChaCha8Rng::seed_from_u64(h)
}

fn splitmix64(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

/// Everything one augmentation will do, drawn up front.
#[derive(Debug, Clone, PartialEq)]
pub struct AugmentDraw {
    pub flip: bool,
    pub brightness: f32,
    pub contrast: f32,
    pub saturation: f32,
    /// Depth dropout rectangles `[x0, y0, x1, y1)` in input pixels.
    pub patches: Vec<[usize; 4]>,
    /// Seed of the per-pixel depth noise.
    pub noise_seed: u64,
    /// σ (input pixels) of the RGB blur, when this item is blurred.
    pub blur_sigma: Option<f32>,
}

impl AugmentDraw {
    pub fn draw(cfg: &AugmentConfig, size: usize, rng: &mut ChaCha8Rng) -> AugmentDraw {
        let factor =
            |r: f32, rng: &mut ChaCha8Rng| if r > 0.0 { rng.random_range(1.0 - r..=1.0 + r) } else { 1.0 };
        let flip = rng.random::<f32>() < cfg.flip_prob;
        let brightness = factor(cfg.brightness, rng);
        let contrast = factor(cfg.contrast, rng);
        let saturation = factor(cfg.saturation, rng);
        let mut patches = Vec::new();
        if rng.random::<f32>() < cfg.dropout_prob {
            let count = rng.random_range(1..=cfg.dropout_max_patches);
            for _ in 0..count {
                let side = |rng: &mut ChaCha8Rng| {
                    let f = rng.random_range(cfg.dropout_min_frac..=cfg.dropout_max_frac);
                    ((f * size as f32).round() as usize).clamp(1, size)
                };
                let (w, h) = (side(rng), side(rng));
                let x0 = rng.random_range(0..=size - w);
                let y0 = rng.random_range(0..=size - h);
                patches.push([x0, y0, x0 + w, y0 + h]);
            }
        }
        let noise_seed = rng.next_u64();
        // Drawn only when enabled, so configs without blur keep their random streams.
        let blur_sigma = (cfg.blur_prob > 0.0 && rng.random::<f32>() < cfg.blur_prob)
            .then(|| rng.random_range(0.5..=cfg.blur_sigma_max.max(0.5)));
        AugmentDraw { flip, brightness, contrast, saturation, patches, noise_seed, blur_sigma }
    }
}

/// Blurs each `size × size` plane of a planar buffer with a Gaussian of `sigma` pixels
/// (separable, radius ⌈3σ⌉, edges clamped).
pub fn blur_planes(planes: &mut [f32], size: usize, sigma: f32) {
    let radius = (3.0 * sigma).ceil() as isize;
    let kernel: Vec<f32> =
        (-radius..=radius).map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp()).collect();
    let total: f32 = kernel.iter().sum();
    let kernel: Vec<f32> = kernel.iter().map(|k| k / total).collect();
    let clamp = |i: isize| i.clamp(0, size as isize - 1) as usize;
    let mut tmp = vec![0.0f32; size * size];
    for plane in planes.chunks_exact_mut(size * size) {
        for y in 0..size {
            for x in 0..size {
                tmp[y * size + x] = (-radius..=radius)
                    .zip(&kernel)
                    .map(|(d, k)| k * plane[y * size + clamp(x as isize + d)])
                    .sum();
            }
        }
        for y in 0..size {
            for x in 0..size {
                plane[y * size + x] = (-radius..=radius)
                    .zip(&kernel)
                    .map(|(d, k)| k * tmp[clamp(y as isize + d) * size + x])
                    .sum();
            }
        }
    }
}

/// Mirrors a planar `[channels][size][size]` buffer left–right in place.
pub fn flip_planes<T>(planes: &mut [T], size: usize) {
    for row in planes.chunks_exact_mut(size) {
        row.reverse();
    }
}

/// Brightness, contrast and saturation (in that order) on planar RGB in [0, 1]; the contrast
/// pivot is the mean grey of the pixels in `inside` (not the padding).
pub fn colour_jitter(rgb: &mut [f32], inside: &[bool], draw: &AugmentDraw) {
    let n = inside.len();
    let (r, rest) = rgb.split_at_mut(n);
    let (g, b) = rest.split_at_mut(n);
    let grey = |r: f32, g: f32, b: f32| 0.299 * r + 0.587 * g + 0.114 * b;
    for i in 0..n {
        r[i] *= draw.brightness;
        g[i] *= draw.brightness;
        b[i] *= draw.brightness;
    }
    let (sum, count) = (0..n)
        .filter(|&i| inside[i])
        .fold((0.0f64, 0usize), |(s, c), i| (s + grey(r[i], g[i], b[i]).min(1.0) as f64, c + 1));
    let mean = if count > 0 { (sum / count as f64) as f32 } else { 0.0 };
    for i in 0..n {
        let mut px =
            [r[i], g[i], b[i]].map(|v| (mean + (v.clamp(0.0, 1.0) - mean) * draw.contrast).clamp(0.0, 1.0));
        let y = grey(px[0], px[1], px[2]);
        px = px.map(|v| (y + (v - y) * draw.saturation).clamp(0.0, 1.0));
        [r[i], g[i], b[i]] = px;
    }
}

/// Axial depth noise σ(z) = scale · (0.0012 + 0.0019 (z − 0.4)²) on valid pixels; a pixel pushed to
/// z ≤ 0 becomes invalid.
pub fn depth_noise(depth: &mut [f32], scale: f32, seed: u64) {
    if scale <= 0.0 {
        return;
    }
    let mut normal = NormalSampler::new(seed);
    for z in depth.iter_mut().filter(|z| **z > 0.0) {
        let sigma = scale * (0.0012 + 0.0019 * (*z - 0.4) * (*z - 0.4));
        let v = *z + sigma * normal.sample();
        *z = if v > 0.0 { v } else { 0.0 };
    }
}

/// N(0, 1) draws by Marsaglia's polar method: two values per accepted pair, no trigonometry.
struct NormalSampler {
    rng: ChaCha8Rng,
    spare: Option<f32>,
}

impl NormalSampler {
    fn new(seed: u64) -> Self {
        NormalSampler { rng: ChaCha8Rng::seed_from_u64(seed), spare: None }
    }

    fn sample(&mut self) -> f32 {
        if let Some(v) = self.spare.take() {
            return v;
        }
        loop {
            let u = self.rng.random::<f32>() * 2.0 - 1.0;
            let v = self.rng.random::<f32>() * 2.0 - 1.0;
            let s = u * u + v * v;
            if s > 0.0 && s < 1.0 {
                let f = (-2.0 * s.ln() / s).sqrt();
                self.spare = Some(v * f);
                return u * f;
            }
        }
    }
}

/// Sets the dropout rectangles to invalid depth.
pub fn depth_dropout(depth: &mut [f32], size: usize, patches: &[[usize; 4]]) {
    for &[x0, y0, x1, y1] in patches {
        for y in y0..y1 {
            depth[y * size + x0..y * size + x1].fill(0.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_are_reproducible_and_vary_with_seed_epoch_and_sample() {
        let cfg = AugmentConfig { dropout_prob: 1.0, ..AugmentConfig::default() };
        let a = AugmentDraw::draw(&cfg, 64, &mut item_rng(1, 0, 5));
        assert_eq!(a, AugmentDraw::draw(&cfg, 64, &mut item_rng(1, 0, 5)));
        assert_ne!(a, AugmentDraw::draw(&cfg, 64, &mut item_rng(2, 0, 5)));
        assert_ne!(a, AugmentDraw::draw(&cfg, 64, &mut item_rng(1, 1, 5)));
        assert_ne!(a, AugmentDraw::draw(&cfg, 64, &mut item_rng(1, 0, 6)));
        assert!(!a.patches.is_empty() && a.patches.len() <= 3);
        for p in &a.patches {
            assert!(p[0] < p[2] && p[2] <= 64 && p[1] < p[3] && p[3] <= 64);
        }
    }

    #[test]
    fn depth_noise_follows_the_axial_model() {
        // At z = 2.4 m, σ = 0.0012 + 0.0019·4 = 8.8 mm: check the sample std over many pixels.
        let mut d = vec![2.4f32; 20_000];
        depth_noise(&mut d, 1.0, 3);
        let mean = d.iter().map(|v| *v as f64).sum::<f64>() / d.len() as f64;
        let var = d.iter().map(|v| (*v as f64 - mean).powi(2)).sum::<f64>() / d.len() as f64;
        assert!((mean - 2.4).abs() < 3e-4, "{mean}");
        assert!((var.sqrt() - 0.0088).abs() < 3e-4, "{}", var.sqrt());
        let mut holes = vec![0.0f32; 10];
        depth_noise(&mut holes, 1.0, 3);
        assert!(holes.iter().all(|v| *v == 0.0));
    }

    #[test]
    fn jitter_identity_and_range() {
        let inside = vec![true; 4];
        let mut rgb = vec![0.1, 0.5, 0.9, 1.0, 0.2, 0.4, 0.6, 0.0, 0.3, 0.3, 0.3, 0.5];
        let orig = rgb.clone();
        let id = AugmentDraw {
            flip: false,
            brightness: 1.0,
            contrast: 1.0,
            saturation: 1.0,
            patches: vec![],
            noise_seed: 0,
            blur_sigma: None,
        };
        colour_jitter(&mut rgb, &inside, &id);
        for (a, b) in rgb.iter().zip(&orig) {
            assert!((a - b).abs() < 1e-6);
        }
        let strong = AugmentDraw { brightness: 1.8, contrast: 0.5, saturation: 0.0, ..id };
        colour_jitter(&mut rgb, &inside, &strong);
        assert!(rgb.iter().all(|v| (0.0..=1.0).contains(v)));
        // Saturation 0 leaves grey pixels: r = g = b.
        for i in 0..4 {
            assert!((rgb[i] - rgb[4 + i]).abs() < 1e-6 && (rgb[i] - rgb[8 + i]).abs() < 1e-6);
        }
    }

    #[test]
    fn blur_keeps_the_mean_and_spreads_an_impulse() {
        let size = 9;
        let mut plane = vec![0.0f32; size * size];
        plane[4 * size + 4] = 81.0;
        blur_planes(&mut plane, size, 1.0);
        let sum: f32 = plane.iter().sum();
        assert!((sum - 81.0).abs() < 1e-3, "{sum}");
        assert!(
            plane[4 * size + 4] < 81.0
                && plane[4 * size + 5] > 0.0
                && plane[4 * size + 5] < plane[4 * size + 4]
        );
        // Symmetric.
        assert!((plane[4 * size + 3] - plane[4 * size + 5]).abs() < 1e-5);
    }
}
