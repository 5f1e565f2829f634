//! FAST-9 corners (Rosten & Drummond 2006) as ORB uses them (Rublee et al. §3.1): a pixel is a
//! corner at threshold `t` when 9 contiguous pixels of the radius-3 Bresenham circle are all
//! brighter than `centre + t` or all darker than `centre − t`.
//!
//! We compute, once per pyramid level, the FAST *score* of every pixel: the largest `t` for which
//! it is still a corner (OpenCV's definition). A pixel is then a corner at threshold `t` exactly
//! when `score >= t`, so ORB-SLAM's two-threshold scheme (try the initial threshold in a cell,
//! fall back to the minimum one where the cell found nothing) needs a single pass.

use super::image::GrayImage;

/// Offsets (dx, dy) of the 16-pixel circle of radius 3, clockwise from the top.
pub const CIRCLE: [(isize, isize); 16] = [
    (0, -3),
    (1, -3),
    (2, -2),
    (3, -1),
    (3, 0),
    (3, 1),
    (2, 2),
    (1, 3),
    (0, 3),
    (-1, 3),
    (-2, 2),
    (-3, 1),
    (-3, 0),
    (-3, -1),
    (-2, -2),
    (-1, -3),
];

/// Length of the contiguous arc (FAST-9).
const ARC: usize = 9;

/// Offsets of the circle pixels in an image buffer of row stride `stride`.
pub fn circle_offsets(stride: usize) -> [isize; 16] {
    CIRCLE.map(|(dx, dy)| dy * stride as isize + dx)
}

/// True when the 16-bit circular mask has 9 contiguous set bits.
#[inline]
fn has_arc(mask: u32) -> bool {
    let m = mask | (mask << 16);
    let mut run = m;
    for k in 1..ARC {
        run &= m >> k;
    }
    run & 0xFFFF != 0
}

/// FAST score of pixel (x, y): the largest threshold at which it is a corner, or 0 when it is not
/// a corner even at `min_threshold`. Needs 3 pixels of image or border around (x, y).
pub fn score(img: &GrayImage, x: isize, y: isize, min_threshold: u8) -> u8 {
    score_at(&img.data, img.index(x, y), &circle_offsets(img.stride), min_threshold)
}

#[inline]
fn score_at(data: &[u8], centre: usize, offsets: &[isize; 16], min_threshold: u8) -> u8 {
    let c = data[centre] as i16;
    let t = min_threshold as i16;
    let p = |k: usize| data[(centre as isize + offsets[k]) as usize] as i16;
    // Quick rejection: any 9 contiguous circle pixels contain at least two of the four compass
    // points, so a corner needs two of them beyond the threshold on the same side.
    let compass = [p(0), p(4), p(8), p(12)];
    let bright = compass.iter().filter(|&&v| v > c + t).count();
    let dark = compass.iter().filter(|&&v| v < c - t).count();
    if bright < 2 && dark < 2 {
        return 0;
    }
    // Differences around the circle, duplicated so every 9-arc is a contiguous window.
    let mut e = [0i16; 32];
    let (mut mb, mut md) = (0u32, 0u32);
    for k in 0..16 {
        let v = p(k) - c;
        e[k] = v;
        e[k + 16] = v;
        mb |= u32::from(v > t) << k;
        md |= u32::from(v < -t) << k;
    }
    let (bright, dark) = (has_arc(mb), has_arc(md));
    if !bright && !dark {
        return 0;
    }
    // The score of a side is max over arcs of the arc's min |difference|, minus 1. Sliding
    // minima (maxima) over windows 2, 4, 8, then 9, instead of 16 × 9 comparisons; the side
    // without an arc at `min_threshold` cannot beat the other, so it is skipped.
    let mut best = 0i16;
    if bright {
        best = best.max(arc_extreme(&e, i16::min, i16::max) - 1);
    }
    if dark {
        let neg: [i16; 32] = e.map(|v| -v);
        best = best.max(arc_extreme(&neg, i16::min, i16::max) - 1);
    }
    if best >= t { best.min(255) as u8 } else { 0 }
}

/// `max over the 16 arcs of (min over the 9 values of the arc)`, for `e` duplicated circularly.
#[inline]
fn arc_extreme(e: &[i16; 32], min: fn(i16, i16) -> i16, max: fn(i16, i16) -> i16) -> i16 {
    let mut m2 = [0i16; 24];
    for i in 0..24 {
        m2[i] = min(e[i], e[i + 1]);
    }
    let mut m4 = [0i16; 20];
    for i in 0..20 {
        m4[i] = min(m2[i], m2[i + 2]);
    }
    let mut best = i16::MIN;
    for i in 0..16 {
        best = max(best, min(min(m4[i], m4[i + 4]), e[i + 8]));
    }
    best
}

/// FAST scores of the rectangle `[x0, x1) × [y0, y1)` of `img`, row-major.
pub fn score_map(img: &GrayImage, x0: usize, y0: usize, x1: usize, y1: usize, min_threshold: u8) -> Vec<u8> {
    let w = x1.saturating_sub(x0);
    let h = y1.saturating_sub(y0);
    let offsets = circle_offsets(img.stride);
    let mut out = vec![0u8; w * h];
    for y in 0..h {
        let row = img.index(x0 as isize, (y0 + y) as isize);
        for x in 0..w {
            out[y * w + x] = score_at(&img.data, row + x, &offsets, min_threshold);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn disc_image(bright_arc: usize) -> GrayImage {
        // A flat image whose circle around (10, 10) is bright on `bright_arc` contiguous pixels.
        let mut px = vec![50u8; 21 * 21];
        for (dx, dy) in CIRCLE.iter().take(bright_arc) {
            px[((10 + dy) * 21 + 10 + dx) as usize] = 150;
        }
        GrayImage::from_pixels(21, 21, &px, 3)
    }

    #[test]
    fn nine_arc_is_corner_eight_is_not() {
        assert_eq!(score(&disc_image(9), 10, 10, 7), 99);
        assert_eq!(score(&disc_image(8), 10, 10, 7), 0);
        assert_eq!(score(&disc_image(12), 10, 10, 7), 99);
    }

    /// The score is, by definition, the largest threshold at which the pixel is a corner.
    #[test]
    fn score_is_the_largest_corner_threshold() {
        let (w, h) = (24usize, 24usize);
        let mut state = 12345u64;
        let px: Vec<u8> = (0..w * h)
            .map(|_| {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                ((state >> 33) % 4 * 60) as u8
            })
            .collect();
        let img = GrayImage::from_pixels(w, h, &px, 3);
        let corner_at = |x: isize, y: isize, t: i16| {
            let c = img.at(x, y) as i16;
            let d: Vec<i16> = CIRCLE.iter().map(|(dx, dy)| img.at(x + dx, y + dy) as i16 - c).collect();
            (0..16).any(|s| (0..ARC).all(|j| d[(s + j) % 16] > t) || (0..ARC).all(|j| d[(s + j) % 16] < -t))
        };
        let mut corners = 0;
        for y in 0..h as isize {
            for x in 0..w as isize {
                let want = (7..=255).rev().find(|&t| corner_at(x, y, t)).unwrap_or(0) as u8;
                assert_eq!(score(&img, x, y, 7), want, "pixel ({x},{y})");
                corners += usize::from(want > 0);
            }
        }
        assert!(corners > 10, "the test image should have corners ({corners})");
    }

    #[test]
    fn flat_image_has_no_corners() {
        let img = GrayImage::from_pixels(16, 16, &[77; 256], 3);
        assert!(score_map(&img, 0, 0, 16, 16, 7).iter().all(|&s| s == 0));
    }
}
