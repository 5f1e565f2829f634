//! Depth encodings for the depth branch of the CAFN (paper §III-B feeds it "the depth image";
//! which encoding is our choice, see [`DepthEncoding`]). Every encoding is planar
//! `[channels][size][size]`, in [0, 1], with 0 in every channel of an invalid pixel.

use std::f32::consts::PI;

use super::config::DepthEncoding;
use super::depth_map::CropIntrinsics;
use super::normals::surface_normals;

/// Encodes a square `size`×`size` metric depth map (0 = invalid).
pub fn encode_depth(encoding: &DepthEncoding, depth: &[f32], size: usize, k: &CropIntrinsics) -> Vec<f32> {
    let n = size * size;
    let mut out = vec![0.0f32; encoding.channels() * n];
    match *encoding {
        DepthEncoding::RawMetric { max_range_m } => {
            for (o, &z) in out.iter_mut().zip(depth) {
                if z > 0.0 {
                    *o = (z / max_range_m).clamp(0.0, 1.0);
                }
            }
        }
        DepthEncoding::MinMax => {
            let (lo, hi) = depth
                .iter()
                .filter(|z| **z > 0.0)
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &z| (lo.min(z), hi.max(z)));
            let range = hi - lo;
            for (o, &z) in out.iter_mut().zip(depth) {
                if z > 0.0 {
                    *o = if range > 0.0 { (z - lo) / range } else { 0.5 };
                }
            }
        }
        DepthEncoding::Normals => {
            for (i, nrm) in surface_normals(depth, size, size, k).into_iter().enumerate() {
                if let Some(v) = nrm {
                    for c in 0..3 {
                        out[c * n + i] = (v[c] + 1.0) / 2.0;
                    }
                }
            }
        }
        DepthEncoding::Hha { min_depth_m, height_range_m } => {
            let normals = surface_normals(depth, size, size, k);
            // Camera y points down the image; with an upright, level camera that is gravity, so
            // "height" is −y and "up" is (0, −1, 0).
            let y_of = |i: usize| (((i / size) as f32) - k.cy) * depth[i] / k.fy;
            let lowest = (0..n).filter(|&i| depth[i] > 0.0).map(y_of).fold(f32::NEG_INFINITY, f32::max);
            for i in 0..n {
                let z = depth[i];
                if z <= 0.0 {
                    continue;
                }
                out[i] = (min_depth_m / z).clamp(0.0, 1.0);
                out[n + i] = ((lowest - y_of(i)) / height_range_m).clamp(0.0, 1.0);
                // Pixels without a normal keep angle 0, as invalid pixels do.
                if let Some(v) = normals[i] {
                    out[2 * n + i] = (-v[1]).clamp(-1.0, 1.0).acos() / PI;
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::crops::normals::dot;

    const S: usize = 32;

    fn unit(v: [f32; 3]) -> [f32; 3] {
        let l = dot(v, v).sqrt();
        [v[0] / l, v[1] / l, v[2] / l]
    }

    /// Exact perspective depth of the plane `n · P = n_z · 1.2` (through (0, 0, 1.2)), seen by `k`.
    fn plane(n: [f32; 3], k: &CropIntrinsics) -> Vec<f32> {
        let c = n[2] * 1.2;
        (0..S * S)
            .map(|i| {
                let r = [((i % S) as f32 - k.cx) / k.fx, ((i / S) as f32 - k.cy) / k.fy, 1.0];
                let z = c / dot(n, r);
                if z > 0.0 { z } else { 0.0 }
            })
            .collect()
    }

    fn k() -> CropIntrinsics {
        CropIntrinsics::centred(40.0, S, S)
    }

    #[test]
    fn raw_metric_and_min_max_ranges() {
        let n = unit([0.3, -0.5, -1.0]);
        let mut d = plane(n, &k());
        d[5] = 0.0;
        let raw = encode_depth(&DepthEncoding::RawMetric { max_range_m: 4.0 }, &d, S, &k());
        assert_eq!(raw.len(), S * S);
        assert_eq!(raw[5], 0.0);
        for (r, z) in raw.iter().zip(&d) {
            assert!((r - z / 4.0).abs() < 1e-6);
        }
        let mm = encode_depth(&DepthEncoding::MinMax, &d, S, &k());
        let valid: Vec<f32> = mm.iter().zip(&d).filter(|(_, z)| **z > 0.0).map(|(m, _)| *m).collect();
        let lo = valid.iter().cloned().fold(f32::INFINITY, f32::min);
        let hi = valid.iter().cloned().fold(f32::NEG_INFINITY, f32::max);
        assert!(lo.abs() < 1e-6 && (hi - 1.0).abs() < 1e-6, "{lo} {hi}");
        assert_eq!(mm[5], 0.0);
        let flat = encode_depth(&DepthEncoding::MinMax, &vec![2.0; S * S], S, &k());
        assert!(flat.iter().all(|v| *v == 0.5));
    }

    #[test]
    fn tilted_plane_has_constant_normals() {
        let n = unit([0.3, -0.5, -1.0]);
        let d = plane(n, &k());
        assert!(d.iter().all(|z| *z > 0.0));
        let enc = encode_depth(&DepthEncoding::Normals, &d, S, &k());
        assert_eq!(enc.len(), 3 * S * S);
        for i in 0..S * S {
            for c in 0..3 {
                let want = (n[c] + 1.0) / 2.0;
                assert!(
                    (enc[c * S * S + i] - want).abs() < 1e-3,
                    "pixel {i} channel {c}: {} vs {want}",
                    enc[c * S * S + i]
                );
            }
        }
        // Holes: an invalid pixel is 0 in all channels, its neighbours still get the plane normal.
        let mut holed = d.clone();
        holed[10 * S + 10] = 0.0;
        let enc = encode_depth(&DepthEncoding::Normals, &holed, S, &k());
        assert!((0..3).all(|c| enc[c * S * S + 10 * S + 10] == 0.0));
        assert!((enc[10 * S + 11] - (n[0] + 1.0) / 2.0).abs() < 1e-3);
    }

    #[test]
    fn hha_on_a_tilted_plane() {
        let n = unit([0.2, -0.6, -1.0]);
        let d = plane(n, &k());
        let enc = encode_depth(&DepthEncoding::Hha { min_depth_m: 0.4, height_range_m: 10.0 }, &d, S, &k());
        assert_eq!(enc.len(), 3 * S * S);
        assert!(enc.iter().all(|v| (0.0..=1.0).contains(v)));
        // Height above the lowest point rises strictly going up every column, and is 0 somewhere.
        for x in 0..S {
            for y in 1..S {
                let above = enc[S * S + (y - 1) * S + x];
                let below = enc[S * S + y * S + x];
                assert!(above > below, "column {x} row {y}: {above} <= {below}");
            }
        }
        assert!(enc[S * S..2 * S * S].contains(&0.0));
        // Disparity channel = min_depth / z; angle with "up" is constant on a plane.
        for i in 0..S * S {
            assert!((enc[i] - 0.4 / d[i]).abs() < 1e-5);
            let angle = (-n[1]).acos() / PI;
            assert!((enc[2 * S * S + i] - angle).abs() < 1e-3);
        }
    }
}
