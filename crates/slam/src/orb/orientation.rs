//! Keypoint orientation by the intensity centroid (Rosin 1999; Rublee et al. 2011, §3.2,
//! Eqs. 1–3): with moments `m_pq = Σ x^p y^q I(x, y)` over a circular patch of radius 15, the
//! orientation is `θ = atan2(m01, m10)`. A circular (not square) patch makes θ rotation-covariant.

use super::image::GrayImage;

/// Radius of the orientation patch (half of ORB's 31-pixel patch).
pub const HALF_PATCH: usize = 15;

/// Half-widths of the circular patch, `u_max[v]` for rows `v = 0..=HALF_PATCH`.
pub fn u_max() -> [isize; HALF_PATCH + 1] {
    let r2 = (HALF_PATCH * HALF_PATCH) as f64;
    let mut out = [0isize; HALF_PATCH + 1];
    for (v, u) in out.iter_mut().enumerate() {
        *u = (r2 - (v * v) as f64).sqrt().round() as isize;
    }
    out
}

/// Orientation θ in degrees, `[0, 360)`, of the patch centred at (x, y) (level coordinates).
/// The image needs `HALF_PATCH` pixels of image or border around (x, y).
pub fn ic_angle(img: &GrayImage, x: isize, y: isize, u_max: &[isize; HALF_PATCH + 1]) -> f32 {
    // Rows v and −v together, as row slices: the sums are integers, so the order is free.
    let centre = img.index(x, y);
    let stride = img.stride;
    let mut m10: i64 = {
        let r = u_max[0];
        let row = &img.data[centre - r as usize..=centre + r as usize];
        (-r..=r).zip(row).map(|(u, &p)| u as i64 * p as i64).sum()
    };
    let mut m01 = 0i64;
    for (v, &um) in u_max.iter().enumerate().skip(1) {
        let um_u = um as usize;
        let up = &img.data[centre + v * stride - um_u..=centre + v * stride + um_u];
        let dn = &img.data[centre - v * stride - um_u..=centre - v * stride + um_u];
        let (mut sum_u, mut diff) = (0i32, 0i32);
        for ((u, &a), &b) in (-um..=um).zip(up).zip(dn) {
            sum_u += u as i32 * (a as i32 + b as i32);
            diff += a as i32 - b as i32;
        }
        m10 += sum_u as i64;
        m01 += v as i64 * diff as i64;
    }
    let a = (m01 as f32).atan2(m10 as f32).to_degrees();
    if a < 0.0 { a + 360.0 } else { a }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centroid_points_to_the_bright_side() {
        // Brightness increasing along +x gives θ ≈ 0°, along +y (image down) θ ≈ 90°.
        let px: Vec<u8> = (0..41 * 41).map(|i| ((i % 41) * 5) as u8).collect();
        let img = GrayImage::from_pixels(41, 41, &px, 0);
        let a = ic_angle(&img, 20, 20, &u_max());
        assert!(!(1.0..=359.0).contains(&a), "{a}");
        let py: Vec<u8> = (0..41 * 41).map(|i| ((i / 41) * 5) as u8).collect();
        let img = GrayImage::from_pixels(41, 41, &py, 0);
        assert!((ic_angle(&img, 20, 20, &u_max()) - 90.0).abs() < 1.0);
    }
}
