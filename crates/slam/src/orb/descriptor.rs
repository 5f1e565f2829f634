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

/// Nearest integer, half-way cases away from zero: `f32::round` for the small coordinates of the
/// pattern, without its libm call. `x − trunc(x)` is exact for |x| < 2²³.
#[inline]
fn round_half_away(x: f32) -> i32 {
    let i = x as i32;
    let f = x - i as f32;
    // Branch-free and without overflow checks, so the pattern loop vectorises.
    i.wrapping_add(i32::from(f >= 0.5)).wrapping_sub(i32::from(f <= -0.5))
}

/// The test points of the pattern as floats, `[x1, y1, x2, y2]` per test, for the rotation.
struct PatternF32 {
    x: [f32; 512],
    y: [f32; 512],
}

const PATTERN_F32: PatternF32 = {
    let mut p = PatternF32 { x: [0.0; 512], y: [0.0; 512] };
    let mut i = 0;
    while i < 256 {
        let t = BIT_PATTERN_31[i];
        p.x[2 * i] = t[0] as f32;
        p.y[2 * i] = t[1] as f32;
        p.x[2 * i + 1] = t[2] as f32;
        p.y[2 * i + 1] = t[3] as f32;
        i += 1;
    }
    p
};

/// The steered BRIEF descriptor at (x, y) of the blurred level image, orientation `angle_deg`.
/// Rotated test points are rounded to the nearest pixel; they lie within 19 pixels of (x, y),
/// which the level's border covers.
pub fn compute(blurred: &GrayImage, x: isize, y: isize, angle_deg: f32) -> Descriptor {
    let (s, c) = angle_deg.to_radians().sin_cos();
    let centre = blurred.index(x, y);
    let stride = blurred.stride as i32;
    // All 512 rotated offsets first (a loop the compiler vectorises), then the 256 tests.
    let (px, py) = (&PATTERN_F32.x, &PATTERN_F32.y);
    let mut offsets = [0i32; 512];
    for k in 0..512 {
        let u = round_half_away(px[k] * c - py[k] * s);
        let v = round_half_away(px[k] * s + py[k] * c);
        offsets[k] = v.wrapping_mul(stride).wrapping_add(u);
    }
    let at = |k: usize| blurred.data[centre.wrapping_add_signed(offsets[k] as isize)];
    let mut d = [0u64; 4];
    for (w, word) in d.iter_mut().enumerate() {
        for b in 0..64 {
            let i = w * 64 + b;
            *word |= u64::from(at(2 * i) < at(2 * i + 1)) << b;
        }
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounding_matches_f32_round() {
        let mut x = -20.0f32;
        while x <= 20.0 {
            for v in [x, x.next_up(), x.next_down(), x + 0.5, (x + 0.5).next_down(), (x + 0.5).next_up()] {
                assert_eq!(round_half_away(v), v.round() as i32, "{v}");
            }
            x += 0.25;
        }
    }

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
