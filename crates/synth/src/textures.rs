//! Surface textures: real photographic tiles from GIMP `.pat` files (Debian `gimp-data`,
//! `gimp-data-extras`, read at run time and never committed) and procedural fallbacks (wood
//! grain, corrugated cardboard, brushed metal, woven cloth, porous sponge, ...) when they are absent.
//!
//! `.pat` (GIMP pattern files): big-endian u32 header_size, version = 1, width, height,
//! bytes per pixel (1 grey, 2 grey+alpha, 3 RGB, 4 RGBA), magic `GPAT`, a NUL-padded UTF-8 name
//! up to header_size, then raw pixels.

use std::path::{Path, PathBuf};

use matmap_data::error::{DataError, Result};

/// sRGB 8-bit → linear.
pub fn srgb_to_linear(c: u8) -> f32 {
    let x = c as f32 / 255.0;
    if x <= 0.04045 { x / 12.92 } else { ((x + 0.055) / 1.055).powf(2.4) }
}

/// Linear → sRGB 8-bit, exact.
pub fn linear_to_srgb_exact(x: f32) -> u8 {
    let x = x.clamp(0.0, 1.0);
    let s = if x <= 0.0031308 { 12.92 * x } else { 1.055 * x.powf(1.0 / 2.4) - 0.055 };
    (s * 255.0 + 0.5) as u8
}

const SRGB_LUT_SIZE: usize = 1 << 16;

/// Linear → sRGB 8-bit through a 65,536-entry table (the renderer calls it three times per
/// pixel; `powf` was a tenth of the frame time).
pub fn linear_to_srgb(x: f32) -> u8 {
    static LUT: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    let lut = LUT.get_or_init(|| {
        (0..=SRGB_LUT_SIZE).map(|i| linear_to_srgb_exact(i as f32 / SRGB_LUT_SIZE as f32)).collect()
    });
    lut[(x.clamp(0.0, 1.0) * SRGB_LUT_SIZE as f32 + 0.5) as usize]
}

/// A decoded tile in linear RGB.
#[derive(Debug, Clone)]
pub struct Tile {
    pub name: String,
    pub width: usize,
    pub height: usize,
    pub rgb: Vec<[f32; 3]>,
    /// Mean linear luminance, so a tile can be re-tinted to an object colour.
    pub mean: f32,
}

/// Parses a GIMP pattern file.
pub fn parse_pat(bytes: &[u8], origin: &Path) -> Result<Tile> {
    let u32_at = |k: usize| -> Result<u32> {
        bytes
            .get(k..k + 4)
            .map(|b| u32::from_be_bytes([b[0], b[1], b[2], b[3]]))
            .ok_or_else(|| DataError::format(origin, "truncated GIMP pattern header"))
    };
    let header = u32_at(0)? as usize;
    let version = u32_at(4)?;
    let (w, h, bpp) = (u32_at(8)? as usize, u32_at(12)? as usize, u32_at(16)? as usize);
    if bytes.get(20..24) != Some(b"GPAT") {
        return Err(DataError::format(origin, "not a GIMP pattern (magic `GPAT` missing)"));
    }
    if version != 1 || !(1..=4).contains(&bpp) || w == 0 || h == 0 || w > 8192 || h > 8192 || header < 24 {
        return Err(DataError::format(
            origin,
            format!("unsupported GIMP pattern: version {version}, {w}×{h}, {bpp} bytes per pixel"),
        ));
    }
    let name_bytes =
        bytes.get(24..header).ok_or_else(|| DataError::format(origin, "truncated pattern name"))?;
    let name = String::from_utf8_lossy(name_bytes).trim_end_matches('\0').to_string();
    let px = bytes
        .get(header..header + w * h * bpp)
        .ok_or_else(|| DataError::format(origin, format!("pixel data shorter than {w}×{h}×{bpp}")))?;
    let rgb: Vec<[f32; 3]> = px
        .chunks_exact(bpp)
        .map(|p| match bpp {
            1 | 2 => [srgb_to_linear(p[0]); 3],
            _ => [srgb_to_linear(p[0]), srgb_to_linear(p[1]), srgb_to_linear(p[2])],
        })
        .collect();
    let mean = rgb.iter().map(|c| luminance(*c)).sum::<f32>() / rgb.len() as f32;
    Ok(Tile { name, width: w, height: h, rgb, mean: mean.max(1e-3) })
}

pub fn luminance(c: [f32; 3]) -> f32 {
    0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
}

/// Finds `<stem>.pat` anywhere under `dir` (GIMP groups tiles in sub-folders such as `Wood/`).
pub fn find_pattern(dir: &Path, stem: &str) -> Option<PathBuf> {
    let direct = dir.join(format!("{stem}.pat"));
    if direct.is_file() {
        return Some(direct);
    }
    let mut entries: Vec<PathBuf> =
        std::fs::read_dir(dir).ok()?.filter_map(|e| e.ok().map(|e| e.path())).collect();
    entries.sort();
    entries.into_iter().filter(|p| p.is_dir()).find_map(|sub| find_pattern(&sub, stem))
}

/// The procedural texture families.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Procedural {
    Wood,
    Cardboard,
    Metal,
    Cloth,
    Sponge,
    Paper,
    Plastic,
    Rubber,
    Ceramic,
    Glass,
    Plaster,
    Carpet,
}

impl Procedural {
    pub fn parse(s: &str) -> std::result::Result<Procedural, String> {
        Ok(match s {
            "wood" => Procedural::Wood,
            "cardboard" => Procedural::Cardboard,
            "metal" => Procedural::Metal,
            "cloth" => Procedural::Cloth,
            "sponge" => Procedural::Sponge,
            "paper" => Procedural::Paper,
            "plastic" => Procedural::Plastic,
            "rubber" => Procedural::Rubber,
            "ceramic" => Procedural::Ceramic,
            "glass" => Procedural::Glass,
            "plaster" => Procedural::Plaster,
            "carpet" => Procedural::Carpet,
            other => return Err(format!("unknown procedural texture `{other}`")),
        })
    }
}

/// Integer lattice hash → [0, 1).
fn hash3(x: i64, y: i64, seed: u32) -> f32 {
    let mut h = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
        ^ (seed as u64).wrapping_mul(0x1656_67B1_9E37_79F9);
    h ^= h >> 33;
    h = h.wrapping_mul(0xFF51_AFD7_ED55_8CCD);
    h ^= h >> 33;
    (h >> 40) as f32 / (1u64 << 24) as f32
}

/// Smooth value noise in [0, 1).
pub fn value_noise(x: f64, y: f64, seed: u32) -> f32 {
    let (xi, yi) = (x.floor(), y.floor());
    let (fx, fy) = ((x - xi) as f32, (y - yi) as f32);
    let (xi, yi) = (xi as i64, yi as i64);
    let s = |t: f32| t * t * (3.0 - 2.0 * t);
    let (sx, sy) = (s(fx), s(fy));
    let a = hash3(xi, yi, seed);
    let b = hash3(xi + 1, yi, seed);
    let c = hash3(xi, yi + 1, seed);
    let d = hash3(xi + 1, yi + 1, seed);
    a + (b - a) * sx + (c - a) * sy + (a - b - c + d) * sx * sy
}

/// Fractal Brownian motion of value noise, in about [0, 1).
pub fn fbm(x: f64, y: f64, octaves: u32, seed: u32) -> f32 {
    let (mut sum, mut amp, mut f, mut norm) = (0.0f32, 0.5f32, 1.0f64, 0.0f32);
    for o in 0..octaves {
        sum += amp * value_noise(x * f, y * f, seed.wrapping_add(o * 7919));
        norm += amp;
        amp *= 0.5;
        f *= 2.0;
    }
    sum / norm
}

/// Procedural albedo modulation at surface coordinates (u, v) in tile units: returns a factor
/// around 1 that multiplies the object's base colour, and a second colour weight for two-tone
/// patterns (wood rings, weave).
pub fn procedural(kind: Procedural, u: f64, v: f64, seed: u32) -> f32 {
    use std::f64::consts::TAU;
    match kind {
        Procedural::Wood => {
            // Rings: sin(k·r + turbulence), stretched along the grain (u).
            let turb = fbm(u * 2.0, v * 8.0, 3, seed) as f64;
            let r = (v * 9.0 + 0.15 * (u * 3.0).sin() + 2.5 * turb) * TAU;
            let ring = (0.5 + 0.5 * r.sin()).powf(3.0) as f32;
            let grain = fbm(u * 40.0, v * 3.0, 2, seed + 1);
            0.75 + 0.45 * ring - 0.2 * grain
        }
        Procedural::Cardboard => {
            let flute = (0.5 + 0.5 * (v * 40.0 * TAU).sin()) as f32;
            0.85 + 0.08 * flute + 0.2 * (fbm(u * 6.0, v * 6.0, 4, seed) - 0.5)
        }
        Procedural::Metal => {
            // Brushed: fine streaks along u, slow waviness.
            let streak = fbm(u * 2.0, v * 300.0, 2, seed);
            0.85 + 0.3 * (streak - 0.5) + 0.1 * (fbm(u * 3.0, v * 3.0, 2, seed + 3) - 0.5)
        }
        Procedural::Cloth => {
            let n = 48.0;
            let (cu, cv) = ((u * n).floor() as i64, (v * n).floor() as i64);
            let over = (cu + cv).rem_euclid(2) == 0;
            let thread = ((u * n * TAU).sin() * (v * n * TAU).sin()).abs() as f32;
            let base = if over { 1.05 } else { 0.8 };
            base * (0.85 + 0.25 * thread) + 0.15 * (fbm(u * 4.0, v * 4.0, 3, seed) - 0.5)
        }
        Procedural::Sponge => {
            let pores = fbm(u * 30.0, v * 30.0, 3, seed);
            if pores < 0.38 { 0.45 } else { 0.95 + 0.2 * (pores - 0.5) }
        }
        Procedural::Paper => {
            let fibres = fbm(u * 60.0, v * 15.0, 2, seed);
            // Printed lines, as on ruled or printed paper.
            let line = if (v * 30.0).fract() < 0.04 { 0.7 } else { 1.0 };
            line * (0.95 + 0.08 * (fibres - 0.5))
        }
        Procedural::Plastic => 0.97 + 0.06 * (fbm(u * 10.0, v * 10.0, 2, seed) - 0.5),
        Procedural::Rubber => {
            let speck = hash3((u * 200.0) as i64, (v * 200.0) as i64, seed);
            0.9 + 0.25 * (speck - 0.5) + 0.2 * (fbm(u * 8.0, v * 8.0, 2, seed) - 0.5)
        }
        Procedural::Ceramic => 0.98 + 0.04 * (fbm(u * 5.0, v * 5.0, 3, seed) - 0.5),
        Procedural::Glass => 1.0,
        Procedural::Plaster => 0.96 + 0.08 * (fbm(u * 20.0, v * 20.0, 4, seed) - 0.5),
        Procedural::Carpet => 0.85 + 0.3 * (fbm(u * 80.0, v * 80.0, 2, seed) - 0.5),
    }
}

/// Surface relief height (m) for the depth sensor: corrugation, weave, pores.
pub fn relief(kind: Procedural, u: f64, v: f64, amplitude: f64, period: f64, seed: u32) -> f64 {
    use std::f64::consts::TAU;
    if amplitude == 0.0 {
        return 0.0;
    }
    let (pu, pv) = (u / period, v / period);
    amplitude
        * match kind {
            Procedural::Cardboard => (pv * TAU).sin(),
            Procedural::Cloth => {
                (pu * TAU).sin() * (pv * TAU).sin() + 0.5 * (fbm(u * 8.0, v * 8.0, 2, seed) as f64 - 0.5)
            }
            // Open pores: the sensor sees into them (a full amplitude deeper), the rest is bumpy.
            Procedural::Sponge => {
                let pore = fbm(pu, pv, 3, seed) as f64;
                if pore < 0.42 { 1.0 } else { 0.6 * (pore - 0.6) / 0.2 }
            }
            _ => 2.0 * (value_noise(pu, pv, seed) as f64 - 0.5),
        }
}

/// An object's albedo source: a real tile (re-tinted) or a procedural pattern on a base colour.
#[derive(Debug, Clone)]
pub enum Albedo {
    Tile { tile: std::sync::Arc<Tile>, tint: [f32; 3], tile_m: f64, offset: [f64; 2] },
    Procedural { kind: Procedural, colour: [f32; 3], tile_m: f64, offset: [f64; 2], seed: u32 },
}

impl Albedo {
    /// Linear albedo at surface coordinates (metres).
    pub fn sample(&self, uv: [f64; 2]) -> [f32; 3] {
        match self {
            Albedo::Tile { tile, tint, tile_m, offset } => {
                let x = ((uv[0] + offset[0]) / tile_m).rem_euclid(1.0) * tile.width as f64;
                let y = ((uv[1] + offset[1]) / tile_m).rem_euclid(1.0) * tile.height as f64;
                let (x0, y0) = (x.floor() as usize % tile.width, y.floor() as usize % tile.height);
                let (x1, y1) = ((x0 + 1) % tile.width, (y0 + 1) % tile.height);
                let (fx, fy) = ((x - x.floor()) as f32, (y - y.floor()) as f32);
                let at = |xx: usize, yy: usize| tile.rgb[yy * tile.width + xx];
                let (a, b, c, d) = (at(x0, y0), at(x1, y0), at(x0, y1), at(x1, y1));
                let mut out = [0f32; 3];
                for k in 0..3 {
                    let top = a[k] + (b[k] - a[k]) * fx;
                    let bot = c[k] + (d[k] - c[k]) * fx;
                    out[k] = (top + (bot - top) * fy) * tint[k];
                }
                out
            }
            Albedo::Procedural { kind, colour, tile_m, offset, seed } => {
                let f = procedural(*kind, (uv[0] + offset[0]) / tile_m, (uv[1] + offset[1]) / tile_m, *seed);
                [colour[0] * f, colour[1] * f, colour[2] * f]
            }
        }
    }

    /// A short description for `synth.json`.
    pub fn describe(&self) -> String {
        match self {
            Albedo::Tile { tile, .. } => format!("gimp:{}", tile.name),
            Albedo::Procedural { kind, .. } => format!("procedural:{kind:?}").to_lowercase(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pat(w: u32, h: u32, bpp: u32, name: &str) -> Vec<u8> {
        let header = 24 + name.len() as u32 + 1;
        let mut b = Vec::new();
        for v in [header, 1, w, h, bpp] {
            b.extend_from_slice(&v.to_be_bytes());
        }
        b.extend_from_slice(b"GPAT");
        b.extend_from_slice(name.as_bytes());
        b.push(0);
        b.extend((0..w * h * bpp).map(|i| (i * 37 % 256) as u8));
        b
    }

    #[test]
    fn pat_parses_and_rejects_corrupt_files() {
        let t = parse_pat(&pat(3, 2, 3, "Wood #1"), Path::new("wood1.pat")).unwrap();
        assert_eq!((t.width, t.height, t.name.as_str()), (3, 2, "Wood #1"));
        assert_eq!(t.rgb[1], [srgb_to_linear(111), srgb_to_linear(148), srgb_to_linear(185)]);
        let g = parse_pat(&pat(2, 2, 1, "g"), Path::new("g.pat")).unwrap();
        assert_eq!(g.rgb[0][0], g.rgb[0][2]);
        let mut bad = pat(3, 2, 3, "x");
        bad.truncate(bad.len() - 1);
        let e = parse_pat(&bad, Path::new("x.pat")).unwrap_err().to_string();
        assert!(e.contains("x.pat") && e.contains("shorter"), "{e}");
        let mut magic = pat(3, 2, 3, "x");
        magic[20] = b'X';
        assert!(parse_pat(&magic, Path::new("m.pat")).unwrap_err().to_string().contains("GPAT"));
    }

    #[test]
    fn procedural_patterns_vary_and_are_deterministic() {
        for kind in ["wood", "cardboard", "metal", "cloth", "sponge", "paper", "rubber", "plaster"] {
            let k = Procedural::parse(kind).unwrap();
            let vals: Vec<f32> =
                (0..200).map(|i| procedural(k, i as f64 * 0.013, i as f64 * 0.007, 5)).collect();
            let (lo, hi) = vals.iter().fold((f32::MAX, f32::MIN), |a, &v| (a.0.min(v), a.1.max(v)));
            assert!(hi - lo > 0.02, "{kind}: no variation");
            assert!(lo > 0.0 && hi < 2.0, "{kind}: {lo}..{hi}");
            assert_eq!(vals[17], procedural(k, 17.0 * 0.013, 17.0 * 0.007, 5));
        }
        assert!(Procedural::parse("velvet").is_err());
        for c in 0..=255u8 {
            assert_eq!(linear_to_srgb(srgb_to_linear(c)), c);
            assert_eq!(linear_to_srgb_exact(srgb_to_linear(c)), c);
        }
    }
}
