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

/// The first `n` frames of a source (`--max-frames`): a quick run over the start of a sequence.
pub struct FirstFrames<S> {
    inner: S,
    left: usize,
}

impl<S: RgbdSource> FirstFrames<S> {
    pub fn new(inner: S, n: usize) -> Self {
        FirstFrames { inner, left: n }
    }
}

impl<S: RgbdSource> RgbdSource for FirstFrames<S> {
    fn camera(&self) -> Camera {
        self.inner.camera()
    }

    fn len_hint(&self) -> Option<usize> {
        self.inner.len_hint().map(|n| n.min(self.left))
    }

    fn next_frame(&mut self) -> Option<Result<RgbdFrame>> {
        if self.left == 0 {
            return None;
        }
        self.left -= 1;
        self.inner.next_frame()
    }

    fn skip_frames(&mut self, n: usize) -> Result<usize> {
        let skipped = self.inner.skip_frames(n.min(self.left))?;
        self.left -= skipped;
        Ok(skipped)
    }
}

impl RgbdSource for Box<dyn RgbdSource> {
    fn camera(&self) -> Camera {
        (**self).camera()
    }

    fn len_hint(&self) -> Option<usize> {
        (**self).len_hint()
    }

    fn next_frame(&mut self) -> Option<Result<RgbdFrame>> {
        (**self).next_frame()
    }

    fn skip_frames(&mut self, n: usize) -> Result<usize> {
        (**self).skip_frames(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Frames stamped 0, 1, 2, … up to `n`.
    struct Counting {
        next: usize,
        n: usize,
    }

    impl RgbdSource for Counting {
        fn camera(&self) -> Camera {
            Camera { fx: 1.0, fy: 1.0, cx: 0.0, cy: 0.0, width: 1, height: 1, depth_scale: 5000.0 }
        }
        fn len_hint(&self) -> Option<usize> {
            Some(self.n)
        }
        fn next_frame(&mut self) -> Option<Result<RgbdFrame>> {
            (self.next < self.n).then(|| {
                self.next += 1;
                Ok(RgbdFrame {
                    timestamp: (self.next - 1) as f64,
                    depth_timestamp: 0.0,
                    rgb: RgbImage::new(1, 1),
                    depth: vec![0.0],
                })
            })
        }
    }

    fn stamps(s: &mut dyn RgbdSource) -> Vec<f64> {
        std::iter::from_fn(|| s.next_frame()).map(|f| f.unwrap().timestamp).collect()
    }

    #[test]
    fn first_frames_stops_after_n_and_counts_skips() {
        let mut s = FirstFrames::new(Counting { next: 0, n: 10 }, 4);
        assert_eq!(s.len_hint(), Some(4));
        assert_eq!(stamps(&mut s), [0.0, 1.0, 2.0, 3.0]);
        let mut s = FirstFrames::new(Counting { next: 0, n: 10 }, 4);
        assert_eq!(s.skip_frames(3).unwrap(), 3);
        assert_eq!(stamps(&mut s), [3.0]);
        // Shorter than n: the source's own end.
        let boxed: Box<dyn RgbdSource> = Box::new(Counting { next: 0, n: 2 });
        let mut s = FirstFrames::new(boxed, 5);
        assert_eq!((s.len_hint(), stamps(&mut s).len()), (Some(2), 2));
    }
}
