//! Metric depth crops and the pinhole intrinsics that go with them.

use crate::image_io::Depth16;

/// Depth in metres, row-major, `0.0` where the sensor gave nothing.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthMap {
    pub width: usize,
    pub height: usize,
    pub data: Vec<f32>,
}

impl DepthMap {
    /// Converts a 16-bit depth image with `units_per_metre` units per metre (Washington 1000,
    /// TUM 5000); 0 stays invalid.
    pub fn from_depth16(img: &Depth16, units_per_metre: f32) -> DepthMap {
        let scale = 1.0 / units_per_metre;
        DepthMap {
            width: img.width() as usize,
            height: img.height() as usize,
            data: img.as_raw().iter().map(|&d| d as f32 * scale).collect(),
        }
    }

    /// Builds a map from a function of (column, row); non-finite or non-positive values are invalid.
    pub fn from_fn(width: usize, height: usize, f: impl Fn(usize, usize) -> f32) -> DepthMap {
        let mut data = Vec::with_capacity(width * height);
        for y in 0..height {
            for x in 0..width {
                let z = f(x, y);
                data.push(if z.is_finite() && z > 0.0 { z } else { 0.0 });
            }
        }
        DepthMap { width, height, data }
    }
}

/// Pinhole intrinsics of a crop in its own pixel coordinates (x right, y down, z forward).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CropIntrinsics {
    pub fx: f32,
    pub fy: f32,
    pub cx: f32,
    pub cy: f32,
}

impl CropIntrinsics {
    /// Square pixels with the principal point at the centre of a `width`×`height` crop: the
    /// fallback when the dataset does not say where the crop sat in the frame.
    pub fn centred(focal_px: f32, width: usize, height: usize) -> CropIntrinsics {
        CropIntrinsics {
            fx: focal_px,
            fy: focal_px,
            cx: (width as f32 - 1.0) / 2.0,
            cy: (height as f32 - 1.0) / 2.0,
        }
    }

    /// Intrinsics of a crop whose top-left corner is at 1-based (column, row) `loc` of a frame with
    /// principal point `principal` (Washington RGB-D `loc.txt` convention).
    pub fn from_frame(focal_px: f32, principal: [f32; 2], loc: [u32; 2]) -> CropIntrinsics {
        CropIntrinsics {
            fx: focal_px,
            fy: focal_px,
            cx: principal[0] - (loc[0] as f32 - 1.0),
            cy: principal[1] - (loc[1] as f32 - 1.0),
        }
    }

    /// Camera-frame point of pixel (u, v) at depth z.
    pub fn back_project(&self, u: f32, v: f32, z: f32) -> [f32; 3] {
        [(u - self.cx) * z / self.fx, (v - self.cy) * z / self.fy, z]
    }
}
