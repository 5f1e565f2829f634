//! A procedural, analytically defined texture: sums of randomly shifted piecewise-constant
//! octaves (hashed cell values). Images of it under any known transform can be rendered exactly,
//! which gives ground truth for keypoint repeatability and matching tests.

/// SplitMix64 finaliser: a good 64-bit hash for cell coordinates.
pub fn hash(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

fn cell(seed: u64, octave: u64, i: i64, j: i64) -> f32 {
    let h =
        hash(seed ^ hash(octave ^ hash((i as u64).wrapping_mul(0x1F1F_1F1F) ^ (j as u64).rotate_left(32))));
    (h >> 40) as f32 / (1u64 << 24) as f32
}

/// Texture intensity in [0, 255] at continuous texture coordinates (u, v), in texture units;
/// `cell` is the finest cell size.
pub fn intensity(seed: u64, u: f64, v: f64, cell_size: f64) -> f32 {
    let mut acc = 0.0f32;
    let mut wsum = 0.0f32;
    for (k, (mult, w)) in [(4.0, 0.7f32), (2.0, 1.0), (1.0, 1.3)].iter().enumerate() {
        let s = cell_size * mult;
        let off_u = cell(seed, 100 + k as u64, 0, 0) as f64 * s;
        let off_v = cell(seed, 200 + k as u64, 0, 0) as f64 * s;
        let i = ((u + off_u) / s).floor() as i64;
        let j = ((v + off_v) / s).floor() as i64;
        acc += w * cell(seed, k as u64, i, j);
        wsum += w;
    }
    (acc / wsum * 255.0).clamp(0.0, 255.0)
}

/// Renders a `w × h` grey image where pixel (x, y) shows the texture at `map(x + ½, y + ½)`,
/// 3×3 supersampled so edges are anti-aliased like a real camera's.
pub fn render(
    w: usize,
    h: usize,
    seed: u64,
    cell_size: f64,
    map: impl Fn(f64, f64) -> (f64, f64),
) -> Vec<u8> {
    let mut px = vec![0u8; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut acc = 0.0;
            for sy in 0..3 {
                for sx in 0..3 {
                    let (u, v) = map(x as f64 + (sx as f64 + 0.5) / 3.0, y as f64 + (sy as f64 + 0.5) / 3.0);
                    acc += intensity(seed, u, v, cell_size);
                }
            }
            px[y * w + x] = (acc / 9.0).round() as u8;
        }
    }
    px
}
