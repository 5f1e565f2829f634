//! Steered BRIEF (Rublee et al. 2011, §4.1–4.3): 256 binary intensity tests `I(p1) < I(p2)` on
//! the smoothed image, with the learned test pairs rotated by the keypoint orientation θ so that
//! the descriptor is rotation invariant.

use super::image::GrayImage;
use super::pattern::BIT_PATTERN_31;

/// A 256-bit ORB descriptor; bit `i` (word `i / 64`, bit `i % 64`) is test `i` of the pattern.
pub type Descriptor = [u64; 4];

/// Hamming distance between two descriptors (popcount of the XOR).
#[inline]
pub fn hamming(a: &Descriptor, b: &Descriptor) -> u32 {
    (a[0] ^ b[0]).count_ones()
        + (a[1] ^ b[1]).count_ones()
        + (a[2] ^ b[2]).count_ones()
        + (a[3] ^ b[3]).count_ones()
}

/// The steered BRIEF descriptor at (x, y) of the blurred level image, orientation `angle_deg`.
/// Rotated test points are rounded to the nearest pixel; they lie within 19 pixels of (x, y),
/// which the level's border covers.
pub fn compute(blurred: &GrayImage, x: isize, y: isize, angle_deg: f32) -> Descriptor {
    let (s, c) = angle_deg.to_radians().sin_cos();
    let centre = blurred.index(x, y) as isize;
    let stride = blurred.stride as isize;
    let at = |px: i8, py: i8| {
        let (px, py) = (px as f32, py as f32);
        let u = (px * c - py * s).round() as isize;
        let v = (px * s + py * c).round() as isize;
        blurred.data[(centre + v * stride + u) as usize]
    };
    let mut d = [0u64; 4];
    for (i, t) in BIT_PATTERN_31.iter().enumerate() {
        if at(t[0], t[1]) < at(t[2], t[3]) {
            d[i / 64] |= 1u64 << (i % 64);
        }
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hamming_counts_bits() {
        let a = [0u64, u64::MAX, 0b1011, 0];
        let b = [1u64, u64::MAX, 0, 1 << 63];
        assert_eq!(hamming(&a, &b), 1 + 3 + 1);
        assert_eq!(hamming(&a, &a), 0);
    }

    #[test]
    fn steering_follows_image_rotation() {
        // An image rotated by 90° about the keypoint gives the same descriptor when steered by
        // 90° more (the rotated test points fall on whole pixels, so this is exact).
        let n = 61usize;
        let px: Vec<u8> =
            (0..n * n).map(|i| (((i % n) * 7 + (i / n) * 13 + (i * i) % 31) % 256) as u8).collect();
        let img = GrayImage::from_pixels(n, n, &px, 0);
        let mut rot = vec![0u8; n * n];
        for y in 0..n {
            for x in 0..n {
                // (x, y) → (n-1-y, x): a 90° rotation in image coordinates (x right, y down).
                rot[x * n + (n - 1 - y)] = px[y * n + x];
            }
        }
        let img_r = GrayImage::from_pixels(n, n, &rot, 0);
        let c = (n / 2) as isize;
        let d0 = compute(&img, c, c, 0.0);
        let d1 = compute(&img_r, c, c, 90.0);
        assert_eq!(hamming(&d0, &d1), 0);
        let other = compute(&img_r, c, c, 0.0);
        assert!(hamming(&d0, &other) > 40);
    }
}
