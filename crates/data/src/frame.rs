//! Camera intrinsics and the RGB-D frames every sequence reader (TUM folder, ROS bag, synthetic
//! world) produces, so SLAM and the mapper read all of them through one trait.

use std::path::Path;

use image::RgbImage;
use serde::{Deserialize, Serialize};

use crate::error::{DataError, Result};

/// Pinhole intrinsics of the RGB camera (depth is registered to it), plus the depth scale of
/// 16-bit depth PNGs (units per metre: TUM 5000).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Camera {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub width: u32,
    pub height: u32,
    #[serde(default = "default_depth_scale")]
    pub depth_scale: f64,
}

fn default_depth_scale() -> f64 {
    5000.0
}

impl Camera {
    /// Reads a `camera.json` (`{"fx","fy","cx","cy","width","height","depth_scale"}`).
    pub fn load(path: &Path) -> Result<Camera> {
        let text = std::fs::read_to_string(path).map_err(|e| DataError::io(path, e))?;
        let cam: Camera = serde_json::from_str(&text).map_err(|e| DataError::parse(path, e.to_string()))?;
        cam.validate(path)?;
        Ok(cam)
    }

    pub fn validate(&self, origin: &Path) -> Result<()> {
        let ok = [self.fx, self.fy, self.cx, self.cy, self.depth_scale].iter().all(|v| v.is_finite())
            && self.fx > 0.0
            && self.fy > 0.0
            && self.depth_scale > 0.0
            && self.width > 0
            && self.height > 0;
        if ok { Ok(()) } else { Err(DataError::parse(origin, format!("invalid camera intrinsics {self:?}"))) }
    }

    /// Back-projects pixel (u, v) at depth z (metres) into the camera frame (x right, y down, z forward).
    pub fn back_project(&self, u: f64, v: f64, z: f64) -> [f64; 3] {
        [(u - self.cx) * z / self.fx, (v - self.cy) * z / self.fy, z]
    }

    /// Projects a camera-frame point to pixel coordinates; `None` behind the camera.
    pub fn project(&self, p: [f64; 3]) -> Option<[f64; 2]> {
        (p[2] > 0.0).then(|| [self.fx * p[0] / p[2] + self.cx, self.fy * p[1] / p[2] + self.cy])
    }
}

/// One registered RGB-D frame. Depth is in metres, row-major, `0.0` where the sensor gave
/// nothing (TUM 0, bag NaN, Washington 0 all become 0.0).
#[derive(Debug, Clone)]
pub struct RgbdFrame {
    /// RGB timestamp (seconds).
    pub timestamp: f64,
    /// Depth timestamp (seconds), associated to the RGB one.
    pub depth_timestamp: f64,
    pub rgb: RgbImage,
    pub depth: Vec<f32>,
}

impl RgbdFrame {
    pub fn width(&self) -> u32 {
        self.rgb.width()
    }
    pub fn height(&self) -> u32 {
        self.rgb.height()
    }
    /// Depth at pixel (u, v) in metres, `None` where invalid.
    pub fn depth_at(&self, u: u32, v: u32) -> Option<f32> {
        let d = *self.depth.get((v * self.rgb.width() + u) as usize)?;
        (d > 0.0 && d.is_finite()).then_some(d)
    }
}

/// A sequence of RGB-D frames read in time order.
pub trait RgbdSource {
    fn camera(&self) -> Camera;
    /// Number of frames, when known up front.
    fn len_hint(&self) -> Option<usize>;
    /// The next frame, `None` at the end. Errors name the file or message that failed.
    fn next_frame(&mut self) -> Option<Result<RgbdFrame>>;
    /// Skips `n` frames (used by `--resume`); sources that can seek override this to avoid
    /// decoding them. Returns how many were skipped.
    fn skip_frames(&mut self, n: usize) -> Result<usize> {
        let mut skipped = 0;
        while skipped < n {
            match self.next_frame() {
                Some(f) => {
                    f?;
                    skipped += 1;
                }
                None => break,
            }
        }
        Ok(skipped)
    }
}
