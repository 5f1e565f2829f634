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
    let c = data[centre];
    let (hi, lo) = (c.saturating_add(min_threshold), c.saturating_sub(min_threshold));
    let p = |k: usize| data[(centre as isize + offsets[k]) as usize];
    let b = |k: usize| p(k) > hi;
    let d = |k: usize| p(k) < lo;
    if !(b(0) & b(4) | b(4) & b(8) | b(8) & b(12) | b(12) & b(0))
        && !(d(0) & d(4) | d(4) & d(8) | d(8) & d(12) | d(12) & d(0))
    {
        return 0;
    }
    score_survivor(data, centre, offsets, min_threshold)
}

/// The exact score of a pixel that passed the compass test (which only rejects non-corners).
#[inline]
fn score_survivor(data: &[u8], centre: usize, offsets: &[isize; 16], min_threshold: u8) -> u8 {
    let c = data[centre];
    let (hi, lo) = (c.saturating_add(min_threshold), c.saturating_sub(min_threshold));
    let mut ring = [0u8; 16];
    for (r, &o) in ring.iter_mut().zip(offsets) {
        *r = data[(centre as isize + o) as usize];
    }
    // `v > c + t` and `v < c − t` on bytes: a saturated bound admits no pixel, as in i16.
    let (mut mb, mut md) = (0u32, 0u32);
    for (k, &v) in ring.iter().enumerate() {
        mb |= u32::from(v > hi) << k;
        md |= u32::from(v < lo) << k;
    }
    let (bright, dark) = (has_arc(mb), has_arc(md));
    if !bright && !dark {
        return 0;
    }
    // Differences around the circle, duplicated so every 9-arc is a contiguous window.
    let mut e = [0i16; 32];
    for k in 0..16 {
        let v = ring[k] as i16 - c as i16;
        e[k] = v;
        e[k + 16] = v;
    }
    // The score of a side is max over arcs of the arc's min |difference|, minus 1. Sliding
    // minima (maxima) over windows 2, 4, 8, then 9, instead of 16 × 9 comparisons; the side
    // without an arc at `min_threshold` cannot beat the other, so it is skipped.
    let t = min_threshold as i16;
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

/// Pixels scored together by [`score_lanes`].
const LANES: usize = 16;

/// Below this many compass survivors in a run of [`LANES`] pixels, scoring them one by one is
/// cheaper than scoring the whole run at once.
const DENSE_RUN: usize = 4;

/// FAST scores of the rectangle `[x0, x1) × [y0, y1)` of `img`, row-major.
///
/// Row by row, a branch-free pass over whole rows (which the compiler vectorises) applies the
/// compass test first: a 9-arc of the 16-pixel circle always covers two *neighbouring* compass
/// points (0 and 4, 4 and 8, 8 and 12 or 12 and 0), so a pixel where no such pair is beyond the
/// threshold on one side cannot be a corner. Runs of pixels with many survivors are scored all
/// at once ([`score_lanes`]), isolated survivors one by one; the result is [`score`] at every
/// pixel either way.
pub fn score_map(img: &GrayImage, x0: usize, y0: usize, x1: usize, y1: usize, min_threshold: u8) -> Vec<u8> {
    let w = x1.saturating_sub(x0);
    let h = y1.saturating_sub(y0);
    let offsets = circle_offsets(img.stride);
    let mut out = vec![0u8; w * h];
    if w == 0 {
        return out;
    }
    let stride = img.stride;
    let data = &img.data[..];
    let mut pass = vec![0u8; w];
    for y in 0..h {
        let row = img.index(x0 as isize, (y0 + y) as isize);
        compass_pass(data, row, stride, min_threshold, &mut pass);
        let out_row = &mut out[y * w..(y + 1) * w];
        for (chunk, (flags, scores)) in pass.chunks(LANES).zip(out_row.chunks_mut(LANES)).enumerate() {
            let survivors = flags.iter().filter(|&&f| f != 0).count();
            if survivors == 0 {
                continue;
            }
            let start = row + chunk * LANES;
            if survivors >= DENSE_RUN && flags.len() == LANES {
                score_lanes(data, start, &offsets, min_threshold, scores);
            } else {
                for (i, (&f, s)) in flags.iter().zip(scores.iter_mut()).enumerate() {
                    if f != 0 {
                        *s = score_survivor(data, start + i, &offsets, min_threshold);
                    }
                }
            }
        }
    }
    out
}

/// FAST scores of the [`LANES`] pixels from `start`, computed lane-parallel (the loops run over
/// fixed-size lane arrays, which the compiler turns into SIMD min/max).
///
/// With `e_k` the circle differences, the bright side's strength is `B = max over arcs of min e`
/// and the dark side's `D = −(min over arcs of max e)`; the score is `max(B, D) − 1` when that is
/// at least the threshold, else 0. This equals [`score_survivor`]: a side without an arc at the
/// threshold has every arc holding a difference within it, so its strength − 1 stays below the
/// threshold and cannot win, and when neither side has an arc both stay below and give 0.
fn score_lanes(data: &[u8], start: usize, offsets: &[isize; 16], min_threshold: u8, out: &mut [u8]) {
    // Plain loops over fixed-size arrays (no closures or function pointers), so that they are
    // fully inlined and vectorised.
    type L = [i16; LANES];
    let centre = &data[start..start + LANES];
    let mut e = [[0i16; LANES]; 16];
    for (ek, &o) in e.iter_mut().zip(offsets) {
        let at = start.wrapping_add_signed(o);
        let ring = &data[at..at + LANES];
        for i in 0..LANES {
            ek[i] = (ring[i] as i16).wrapping_sub(centre[i] as i16);
        }
    }
    // Sliding minimum and maximum over 9 consecutive circle pixels from every start k, by
    // windows of 2, 4, 8, then 9.
    let (mut n2, mut x2) = ([[0i16; LANES]; 16], [[0i16; LANES]; 16]);
    for k in 0..16 {
        let (a, b) = (&e[k], &e[(k + 1) % 16]);
        for i in 0..LANES {
            n2[k][i] = a[i].min(b[i]);
            x2[k][i] = a[i].max(b[i]);
        }
    }
    let (mut n4, mut x4) = ([[0i16; LANES]; 16], [[0i16; LANES]; 16]);
    for k in 0..16 {
        let j = (k + 2) % 16;
        for i in 0..LANES {
            n4[k][i] = n2[k][i].min(n2[j][i]);
            x4[k][i] = x2[k][i].max(x2[j][i]);
        }
    }
    let mut bright: L = [i16::MIN; LANES];
    let mut dark: L = [i16::MAX; LANES];
    for k in 0..16 {
        let (j, m) = ((k + 4) % 16, (k + 8) % 16);
        for i in 0..LANES {
            let n9 = n4[k][i].min(n4[j][i]).min(e[m][i]);
            let x9 = x4[k][i].max(x4[j][i]).max(e[m][i]);
            bright[i] = bright[i].max(n9);
            dark[i] = dark[i].min(x9);
        }
    }
    let t = min_threshold as i16;
    for (i, o) in out.iter_mut().enumerate() {
        let s = bright[i].max(dark[i].wrapping_neg()).wrapping_sub(1);
        *o = if s >= t { s.min(255) as u8 } else { 0 };
    }
}

/// `scores` (a `w × h` map) with every pixel that is not a strict maximum of its 3×3
/// neighbourhood set to 0; the one-pixel frame of the map, which lacks neighbours, is 0 too.
pub fn local_maxima(scores: &[u8], w: usize, h: usize) -> Vec<u8> {
    let mut out = vec![0u8; w * h];
    if w < 3 || h < 3 {
        return out;
    }
    for y in 1..h - 1 {
        let (a, b, c) =
            (&scores[(y - 1) * w..y * w], &scores[y * w..(y + 1) * w], &scores[(y + 1) * w..(y + 2) * w]);
        let o = &mut out[y * w + 1..(y + 1) * w - 1];
        // Shifted row slices instead of indices, so the loop has no bounds checks and vectorises.
        let n = w - 2;
        let (a0, a1, a2) = (&a[..n], &a[1..n + 1], &a[2..]);
        let (b0, b1, b2) = (&b[..n], &b[1..n + 1], &b[2..]);
        let (c0, c1, c2) = (&c[..n], &c[1..n + 1], &c[2..]);
        for i in 0..n {
            let m = a0[i].max(a1[i]).max(a2[i]).max(b0[i]).max(b2[i]).max(c0[i]).max(c1[i]).max(c2[i]);
            o[i] = if b1[i] > m { b1[i] } else { 0 };
        }
    }
    out
}

/// `pass[i] = 1` where pixel `row + i` passes the compass test at `t`, else 0.
fn compass_pass(data: &[u8], row: usize, stride: usize, t: u8, pass: &mut [u8]) {
    let w = pass.len();
    let c = &data[row..row + w];
    let n = &data[row - 3 * stride..row - 3 * stride + w];
    let s = &data[row + 3 * stride..row + 3 * stride + w];
    let e = &data[row + 3..row + 3 + w];
    let west = &data[row - 3..row - 3 + w];
    for i in 0..w {
        let hi = c[i].saturating_add(t);
        let lo = c[i].saturating_sub(t);
        let (b0, b4, b8, b12) = (n[i] > hi, e[i] > hi, s[i] > hi, west[i] > hi);
        let (d0, d4, d8, d12) = (n[i] < lo, e[i] < lo, s[i] < lo, west[i] < lo);
        let bright = (b0 & b4) | (b4 & b8) | (b8 & b12) | (b12 & b0);
        let dark = (d0 & d4) | (d4 & d8) | (d8 & d12) | (d12 & d0);
        pass[i] = u8::from(bright | dark);
    }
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

    /// The row-wise map (compass filter, lane-parallel and one-by-one scoring) gives [`score`]
    /// at every pixel, on sparse and on dense corner images, at several thresholds.
    #[test]
    fn score_map_equals_per_pixel_score() {
        for (levels, step) in [(2u64, 200u64), (4, 60), (256, 1)] {
            let (w, h) = (70usize, 40usize);
            let mut state = 777u64 + levels;
            let px: Vec<u8> = (0..w * h)
                .map(|i| {
                    state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                    // Sparse corners on the left (mostly flat), dense noise on the right.
                    if i % w < 30 && (state >> 60) != 0 {
                        90
                    } else {
                        ((state >> 33) % levels * step % 256) as u8
                    }
                })
                .collect();
            let img = GrayImage::from_pixels(w, h, &px, 3);
            for t in [1u8, 7, 20, 60] {
                let map = score_map(&img, 0, 0, w, h, t);
                for y in 0..h {
                    for x in 0..w {
                        assert_eq!(map[y * w + x], score(&img, x as isize, y as isize, t), "({x},{y}) t={t}");
                    }
                }
            }
        }
    }

    #[test]
    fn local_maxima_keeps_strict_peaks_only() {
        #[rustfmt::skip]
        let s = [
            0, 0, 0, 0, 0,
            0, 5, 0, 7, 0,
            0, 0, 0, 7, 0,
            0, 3, 0, 0, 9,
        ];
        let m = local_maxima(&s, 5, 4);
        // 5 is a strict peak; the two 7s tie, so neither is kept; the frame is always 0.
        assert_eq!(m, vec![0, 0, 0, 0, 0, 0, 5, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]);
    }

    #[test]
    fn flat_image_has_no_corners() {
        let img = GrayImage::from_pixels(16, 16, &[77; 256], 3);
        assert!(score_map(&img, 0, 0, 16, 16, 7).iter().all(|&s| s == 0));
    }
}
