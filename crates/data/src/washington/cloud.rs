//! Back-projection of a Washington depth crop to 3D, exactly as the dataset's `depthToCloud.m`
//! (Bo & Lai): with 1-based pixel (u, v) inside the crop and the crop's 1-based top-left corner
//! `topleft` from `loc.txt`,
//!
//! X = (u + topleft_x − 1 − 320)·z / 570.3, Y = (v + topleft_y − 1 − 240)·z / 570.3, Z = z,
//!
//! with z = depth / 1000 (metres) and NaN where the depth is 0. The constants are the dataset's
//! published Kinect calibration, not tunables; [`DepthToCloud::default`] holds them.

use crate::image_io::Depth16;

/// Intrinsics used by `depthToCloud.m`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthToCloud {
    /// `constant` in depthToCloud.m (pixels).
    pub focal: f64,
    /// `center` in depthToCloud.m (pixels, 1-based frame coordinates).
    pub center: [f64; 2],
    /// `MM_PER_M`.
    pub mm_per_m: f64,
}

impl Default for DepthToCloud {
    fn default() -> Self {
        DepthToCloud { focal: 570.3, center: [320.0, 240.0], mm_per_m: 1000.0 }
    }
}

impl DepthToCloud {
    /// The point of crop pixel (col, row) (0-based) at `depth_mm`; NaN coordinates where depth is 0.
    pub fn point(&self, col: u32, row: u32, depth_mm: u16, topleft: [u32; 2]) -> [f32; 3] {
        if depth_mm == 0 {
            return [f32::NAN; 3];
        }
        let d = depth_mm as f64;
        // u = col + 1 (1-based), so u + topleft_x − 1 = col + topleft_x.
        let xgrid = col as f64 + topleft[0] as f64 - self.center[0];
        let ygrid = row as f64 + topleft[1] as f64 - self.center[1];
        [
            (xgrid * d / self.focal / self.mm_per_m) as f32,
            (ygrid * d / self.focal / self.mm_per_m) as f32,
            (d / self.mm_per_m) as f32,
        ]
    }

    /// The whole crop as an organised cloud, row-major (`height × width` points).
    pub fn cloud(&self, depth: &Depth16, topleft: [u32; 2]) -> Vec<[f32; 3]> {
        depth.enumerate_pixels().map(|(c, r, p)| self.point(c, r, p[0], topleft)).collect()
    }
}
