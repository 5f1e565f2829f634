//! Cutting a detector box out of a live RGB-D frame (paper Algorithm 1: OBJ boxes → crops → MCN),
//! so the mapper and `matmap predict` feed the classifier the same kind of crop it was trained on.

use std::path::Path;

use image::{RgbImage, imageops};

use super::depth_map::{CropIntrinsics, DepthMap};
use super::preprocess::CropInput;
use crate::frame::{Camera, RgbdFrame};

/// One box of a frame: RGB, metric depth and the crop's intrinsics.
#[derive(Debug, Clone)]
pub struct FrameCrop {
    /// Top-left pixel of the crop in the frame.
    pub x0: u32,
    pub y0: u32,
    pub rgb: RgbImage,
    pub depth: DepthMap,
    pub intrinsics: CropIntrinsics,
}

impl FrameCrop {
    /// Cuts `bbox = [x_min, y_min, x_max, y_max]` (pixel coordinates, as in `detections.jsonl`),
    /// clamped to the frame; every pixel the box touches is included. `None` when the box has no
    /// pixel inside the frame or is not finite.
    pub fn cut(frame: &RgbdFrame, camera: &Camera, bbox: [f32; 4]) -> Option<FrameCrop> {
        if bbox.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let (w, h) = (frame.width(), frame.height());
        let x0 = bbox[0].floor().clamp(0.0, w as f32) as u32;
        let y0 = bbox[1].floor().clamp(0.0, h as f32) as u32;
        let x1 = bbox[2].ceil().clamp(0.0, w as f32) as u32;
        let y1 = bbox[3].ceil().clamp(0.0, h as f32) as u32;
        if x1 <= x0 || y1 <= y0 || frame.depth.len() != (w * h) as usize {
            return None;
        }
        let rgb = imageops::crop_imm(&frame.rgb, x0, y0, x1 - x0, y1 - y0).to_image();
        let depth = DepthMap::from_fn((x1 - x0) as usize, (y1 - y0) as usize, |x, y| {
            frame.depth[(y0 as usize + y) * w as usize + x0 as usize + x]
        });
        let intrinsics = CropIntrinsics {
            fx: camera.fx as f32,
            fy: camera.fy as f32,
            cx: camera.cx as f32 - x0 as f32,
            cy: camera.cy as f32 - y0 as f32,
        };
        Some(FrameCrop { x0, y0, rgb, depth, intrinsics })
    }

    /// The crop as preprocessing input (no mask: detector boxes have none).
    pub fn input<'a>(&'a self, origin: &'a Path) -> CropInput<'a> {
        CropInput {
            rgb: &self.rgb,
            depth: Some(&self.depth),
            mask: None,
            intrinsics: self.intrinsics,
            origin,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgb;

    #[test]
    fn crop_keeps_pixels_and_geometry() {
        let camera =
            Camera { fx: 500.0, fy: 510.0, cx: 15.5, cy: 11.0, width: 32, height: 24, depth_scale: 5000.0 };
        let frame = RgbdFrame {
            timestamp: 0.0,
            depth_timestamp: 0.0,
            rgb: RgbImage::from_fn(32, 24, |x, y| Rgb([x as u8, y as u8, 7])),
            depth: (0..32 * 24).map(|i| 1.0 + i as f32 * 0.001).collect(),
        };
        let c = FrameCrop::cut(&frame, &camera, [10.2, 4.0, 20.5, 30.0]).unwrap();
        assert_eq!((c.x0, c.y0, c.rgb.width(), c.rgb.height()), (10, 4, 11, 20));
        assert_eq!(c.rgb.get_pixel(0, 0), &Rgb([10, 4, 7]));
        assert_eq!(c.depth.data[0], frame.depth[4 * 32 + 10]);
        // A crop pixel back-projects to the same 3D point as its frame pixel.
        let (u, v) = (3u32, 5u32);
        let z = c.depth.data[(v * 11 + u) as usize];
        let p = c.intrinsics.back_project(u as f32, v as f32, z);
        let q = camera.back_project((u + 10) as f64, (v + 4) as f64, z as f64);
        for i in 0..3 {
            assert!((p[i] as f64 - q[i]).abs() < 1e-6);
        }
        assert!(FrameCrop::cut(&frame, &camera, [40.0, 0.0, 50.0, 5.0]).is_none());
        assert!(FrameCrop::cut(&frame, &camera, [f32::NAN, 0.0, 5.0, 5.0]).is_none());
    }
}
