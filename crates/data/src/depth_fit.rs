//! Depth denoising at a pixel by a local plane fit (docs/mapping.md, "Depth denoising"): the
//! mapper's points and SLAM's keypoint depths both read a depth image whose error is mostly
//! independent from pixel to pixel, so the mean of a pixel's surface neighbourhood is several times
//! more accurate than the pixel alone.

use crate::frame::RgbdFrame;

/// The focal length (px) per-step depth tolerances are stated for: TUM's Kinect at 640×480.
pub const REFERENCE_FOCAL: f32 = 525.0;

/// How far (m) the depth of one surface may change from a pixel to its neighbour at depth `z`,
/// for a tolerance `tolerance` stated at [`REFERENCE_FOCAL`]: `tolerance · (1 + z²) · 525 / fx`.
/// It grows with z² as depth noise and disparity quantisation do, and with the angle one pixel
/// spans (a slanted surface moves further in depth per pixel at a lower resolution).
pub fn step_tolerance(tolerance: f32, z: f32, fx: f32) -> f32 {
    tolerance * (1.0 + z * z) * REFERENCE_FOCAL / fx
}

/// The depth of pixel `(u, v)`, measured `z`, re-estimated from its neighbourhood: the pixels
/// within `radius` pixels (Chebyshev distance `k`) whose depth lies within `(1 + k) · step` of `z`
/// are taken to be its surface, a plane `1/z = a + b·du + c·dv` is fitted to their inverse depths
/// by least squares (exact for a plane seen by a pinhole camera, so slanted desk tops and floors
/// are not bent), and its value at the pixel is the depth. At a depth edge the other side is not
/// in the fit. The measured depth stays where fewer than 6 pixels agree, the fit is degenerate, or
/// it lands more than `(1 + radius) · step` from `z`; `radius` 0 returns `z`.
pub fn fit_depth(frame: &RgbdFrame, u: u32, v: u32, z: f32, radius: u32, step: f32) -> f32 {
    let r = radius as i64;
    if r == 0 {
        return z;
    }
    let mut window: Vec<(f64, f64, f64)> = Vec::with_capacity(((2 * r + 1) * (2 * r + 1)) as usize);
    for dv in -r..=r {
        for du in -r..=r {
            let (nu, nv) = (u as i64 + du, v as i64 + dv);
            if nu < 0 || nv < 0 || nu >= frame.width() as i64 || nv >= frame.height() as i64 {
                continue;
            }
            let Some(d) = frame.depth_at(nu as u32, nv as u32) else { continue };
            let k = du.abs().max(dv.abs()) as f32;
            if (d - z).abs() <= (1.0 + k) * step {
                window.push((du as f64, dv as f64, d as f64));
            }
        }
    }
    let Some(plane) = fit_plane(&window) else { return z };
    let fitted = (1.0 / plane[0]) as f32;
    if fitted.is_finite() && (fitted - z).abs() <= (1.0 + r as f32) * step { fitted } else { z }
}

/// The least-squares plane `1/d = a + b·du + c·dv` through `(du, dv, d)`, from at least 6 pixels;
/// `None` when degenerate.
fn fit_plane(window: &[(f64, f64, f64)]) -> Option<[f64; 3]> {
    if window.len() < 6 {
        return None;
    }
    // Normal equations in f64: the inverse depths of one surface differ in their fifth digit.
    let mut m = nalgebra::Matrix3::<f64>::zeros();
    let mut b = nalgebra::Vector3::<f64>::zeros();
    for &(du, dv, d) in window {
        let x = nalgebra::Vector3::new(1.0, du, dv);
        m += x * x.transpose();
        b += x * (1.0 / d);
    }
    m.lu().solve(&b).map(|s| [s[0], s[1], s[2]])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fit_shrinks_depth_noise_on_a_slanted_plane_and_keeps_depth_edges() {
        // 64×48 pixels: a floor-like plane slanting from 1.6 m to 2.8 m (columns ..40) beside a
        // box face at 1.2 m (columns 40..), with independent noise of about 1 cm at 2 m.
        let (w, h) = (64u32, 48u32);
        let truth = |u: u32, v: u32| -> f32 { if u < 40 { 1.0 / (0.625 - 0.0058 * v as f32) } else { 1.2 } };
        let mut state = 12345u64;
        let mut gauss = || {
            let mut s = 0.0f32;
            for _ in 0..12 {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                s += (state >> 40) as f32 / (1u64 << 24) as f32;
            }
            s - 6.0
        };
        let mut depth = vec![0.0f32; (w * h) as usize];
        for v in 0..h {
            for u in 0..w {
                let z = truth(u, v);
                depth[(v * w + u) as usize] = z + 0.0025 * z * z * gauss();
            }
        }
        let frame =
            RgbdFrame { timestamp: 0.0, depth_timestamp: 0.0, rgb: image::RgbImage::new(w, h), depth };
        let (mut raw, mut smooth, mut bias, mut n) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for v in 4..h - 4 {
            for u in 4..36 {
                let z = frame.depth_at(u, v).unwrap();
                let s = fit_depth(&frame, u, v, z, 3, step_tolerance(0.0025, z, REFERENCE_FOCAL));
                raw += ((z - truth(u, v)) as f64).powi(2);
                smooth += ((s - truth(u, v)) as f64).powi(2);
                bias += (s - truth(u, v)) as f64;
                n += 1.0;
            }
        }
        let (raw, smooth, bias) = ((raw / n).sqrt(), (smooth / n).sqrt(), bias / n);
        assert!(smooth < 0.35 * raw, "rms {smooth} m smoothed against {raw} m measured");
        assert!(bias.abs() < 0.002, "the slanted plane is bent by {bias} m");
        // Beside the edge each side keeps its own depth.
        for v in 4..h - 4 {
            for u in [38, 39, 40, 41] {
                let z = frame.depth_at(u, v).unwrap();
                let s = fit_depth(&frame, u, v, z, 3, step_tolerance(0.0025, z, REFERENCE_FOCAL));
                let sigma = 0.0025 * truth(u, v).powi(2);
                assert!((s - truth(u, v)).abs() < 4.0 * sigma, "({u}, {v}): {s} m, truth {} m", truth(u, v));
            }
        }
        assert_eq!(fit_depth(&frame, 10, 10, 2.0, 0, 0.01), 2.0);
    }
}
