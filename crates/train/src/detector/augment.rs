//! Training-time augmentation of letterboxed detection images (YOLOv5 `augment_hsv` and
//! `fliplr`): a random horizontal flip, which mirrors the boxes too, and a random hue shift and
//! saturation/value scaling. Every draw comes from a generator seeded by (run seed, epoch,
//! image index), so a resumed run augments exactly as an uninterrupted one.

use image::RgbImage;
use matmap_model::yolo::LabelBox;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::config::AugmentConfig;

/// The generator of image `index` in epoch `epoch`.
pub fn item_rng(seed: u64, epoch: usize, index: usize) -> ChaCha8Rng {
    let mut z = seed ^ 0xA076_1D64_78BD_642F;
    for v in [epoch as u64, index as u64] {
        z = (z ^ v).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        z ^= z >> 29;
    }
    ChaCha8Rng::seed_from_u64(z)
}

/// Flips and colour-jitters `image` in place; `labels` (normalised to the image) follow the flip.
pub fn augment(image: &mut RgbImage, labels: &mut [LabelBox], config: &AugmentConfig, rng: &mut ChaCha8Rng) {
    let flip = rng.random::<f64>() < config.flip_lr;
    let mut gain = |g: f64| 1.0 + g * (2.0 * rng.random::<f64>() - 1.0);
    let (dh, ds, dv) = (gain(config.hsv_h) - 1.0, gain(config.hsv_s), gain(config.hsv_v));
    if flip {
        image::imageops::flip_horizontal_in_place(image);
        for l in labels.iter_mut() {
            l.cx = 1.0 - l.cx;
        }
    }
    if dh != 0.0 || ds != 1.0 || dv != 1.0 {
        for p in image.pixels_mut() {
            p.0 = jitter(p.0, dh as f32, ds as f32, dv as f32);
        }
    }
}

/// Shifts the hue by `dh` of the circle and scales saturation and value by `s` and `v`
/// (clamped to [0, 1]).
pub fn jitter(rgb: [u8; 3], dh: f32, s: f32, v: f32) -> [u8; 3] {
    let [h, sat, val] = rgb_to_hsv(rgb);
    hsv_to_rgb([(h + dh).rem_euclid(1.0), (sat * s).clamp(0.0, 1.0), (val * v).clamp(0.0, 1.0)])
}

/// RGB bytes → (hue in [0, 1), saturation, value in [0, 1]).
pub fn rgb_to_hsv(rgb: [u8; 3]) -> [f32; 3] {
    let [r, g, b] = rgb.map(|c| c as f32 / 255.0);
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    let delta = max - min;
    let h = if delta <= 0.0 {
        0.0
    } else if max == r {
        ((g - b) / delta).rem_euclid(6.0) / 6.0
    } else if max == g {
        ((b - r) / delta + 2.0) / 6.0
    } else {
        ((r - g) / delta + 4.0) / 6.0
    };
    let s = if max <= 0.0 { 0.0 } else { delta / max };
    [h, s, max]
}

/// The inverse of [`rgb_to_hsv`].
pub fn hsv_to_rgb(hsv: [f32; 3]) -> [u8; 3] {
    let [h, s, v] = hsv;
    let h6 = h.rem_euclid(1.0) * 6.0;
    let sector = (h6.floor() as i32).rem_euclid(6);
    let f = h6 - h6.floor();
    let (p, q, t) = (v * (1.0 - s), v * (1.0 - s * f), v * (1.0 - s * (1.0 - f)));
    let (r, g, b) = match sector {
        0 => (v, t, p),
        1 => (q, v, p),
        2 => (p, v, t),
        3 => (p, q, v),
        4 => (t, p, v),
        _ => (v, p, q),
    };
    [r, g, b].map(|c| (c * 255.0).round().clamp(0.0, 255.0) as u8)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hsv_round_trips_and_shifts_hue() {
        for rgb in [[255, 0, 0], [12, 200, 77], [0, 0, 0], [255, 255, 255], [90, 90, 200]] {
            assert_eq!(jitter(rgb, 0.0, 1.0, 1.0), rgb);
        }
        // Red shifted by a third of the circle is green; value 0.5 halves it.
        assert_eq!(jitter([255, 0, 0], 1.0 / 3.0, 1.0, 1.0), [0, 255, 0]);
        assert_eq!(jitter([200, 100, 50], 0.0, 1.0, 0.5), [100, 50, 25]);
        // Saturation 0 gives grey at the same value.
        assert_eq!(jitter([200, 100, 50], 0.0, 0.0, 1.0), [200, 200, 200]);
    }

    #[test]
    fn flip_mirrors_image_and_boxes_and_is_seeded() {
        let config = AugmentConfig { flip_lr: 1.0, hsv_h: 0.0, hsv_s: 0.0, hsv_v: 0.0 };
        let mut image = RgbImage::from_fn(4, 2, |x, _| image::Rgb([x as u8 * 10, 0, 0]));
        let mut labels = [LabelBox { class: 2, cx: 0.25, cy: 0.5, w: 0.5, h: 1.0 }];
        augment(&mut image, &mut labels, &config, &mut item_rng(1, 0, 0));
        assert_eq!(image.get_pixel(0, 1).0, [30, 0, 0]);
        assert!((labels[0].cx - 0.75).abs() < 1e-6 && labels[0].w == 0.5);

        let jittery = AugmentConfig { flip_lr: 0.5, hsv_h: 0.015, hsv_s: 0.7, hsv_v: 0.4 };
        let base = RgbImage::from_fn(8, 8, |x, y| image::Rgb([x as u8 * 30, y as u8 * 30, 120]));
        let run = |seed, epoch, index| {
            let mut im = base.clone();
            augment(&mut im, &mut [], &jittery, &mut item_rng(seed, epoch, index));
            im
        };
        assert_eq!(run(3, 1, 5), run(3, 1, 5));
        assert_ne!(run(3, 1, 5), run(3, 2, 5));
        assert_ne!(run(3, 1, 5), run(3, 1, 6));
    }
}
