//! Writes a TUM RGB-D folder (docs/formats.md, synthetic sequences): `rgb/<ts>.png`, `depth/<ts>.png`
//! (16-bit at the camera's depth scale), `rgb.txt`, `depth.txt`, `camera.json` and, if given,
//! `groundtruth.txt`. Every file is written atomically.

use std::path::{Path, PathBuf};

use image::{DynamicImage, RgbImage};

use crate::error::{DataError, Result};
use crate::frame::{Camera, RgbdFrame};
use crate::fsutil::write_atomic;
use crate::image_io::{Depth16, write_png};
use crate::trajectory::{StampedPose, write_trajectory};
use crate::tum_text::write_list;

/// Collects frames into a TUM folder; [`TumWriter::finish`] writes the lists.
#[derive(Debug)]
pub struct TumWriter {
    root: PathBuf,
    camera: Camera,
    rgb: Vec<(f64, String)>,
    depth: Vec<(f64, String)>,
}

impl TumWriter {
    /// Creates `root/rgb/` and `root/depth/`.
    pub fn create(root: &Path, camera: Camera) -> Result<TumWriter> {
        camera.validate(root)?;
        for sub in ["rgb", "depth"] {
            let d = root.join(sub);
            std::fs::create_dir_all(&d).map_err(|e| DataError::io(&d, e))?;
        }
        Ok(TumWriter { root: root.to_path_buf(), camera, rgb: Vec::new(), depth: Vec::new() })
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Writes a frame whose depth is in metres (0 or non-finite = invalid, stored as 0).
    pub fn write_frame(&mut self, frame: &RgbdFrame) -> Result<()> {
        let (w, h) = frame.rgb.dimensions();
        let depth_name = format!("depth/{:.6}.png", frame.depth_timestamp);
        if frame.depth.len() != (w as usize) * (h as usize) {
            return Err(DataError::format(
                self.root.join(&depth_name),
                format!("frame has {} depth values for a {w}x{h} image", frame.depth.len()),
            ));
        }
        let scale = self.camera.depth_scale;
        let max_m = f64::from(u16::MAX) / scale;
        let mut raw = Vec::with_capacity(frame.depth.len());
        for &d in &frame.depth {
            let d = f64::from(d);
            if !(d.is_finite() && d > 0.0) {
                raw.push(0);
            } else if d > max_m {
                return Err(DataError::format(
                    self.root.join(&depth_name),
                    format!("depth {d:.3} m exceeds the 16-bit range at depth scale {scale} ({max_m:.3} m)"),
                ));
            } else {
                raw.push((d * scale).round().max(1.0) as u16);
            }
        }
        let depth = Depth16::from_raw(w, h, raw).expect("length checked above");
        self.write_raw(frame.timestamp, &frame.rgb, frame.depth_timestamp, &depth)
    }

    /// Writes an RGB image and a 16-bit depth image (in the camera's depth units) as they are.
    pub fn write_raw(&mut self, rgb_ts: f64, rgb: &RgbImage, depth_ts: f64, depth: &Depth16) -> Result<()> {
        let rgb_name = format!("rgb/{rgb_ts:.6}.png");
        let depth_name = format!("depth/{depth_ts:.6}.png");
        for (name, dims) in [(&rgb_name, rgb.dimensions()), (&depth_name, depth.dimensions())] {
            if dims != (self.camera.width, self.camera.height) {
                return Err(DataError::format(
                    self.root.join(name),
                    format!(
                        "image is {}x{}, camera is {}x{}",
                        dims.0, dims.1, self.camera.width, self.camera.height
                    ),
                ));
            }
        }
        write_png(&self.root.join(&rgb_name), &DynamicImage::ImageRgb8(rgb.clone()))?;
        write_png(&self.root.join(&depth_name), &DynamicImage::ImageLuma16(depth.clone()))?;
        self.rgb.push((rgb_ts, rgb_name));
        self.depth.push((depth_ts, depth_name));
        Ok(())
    }

    /// Writes `rgb.txt`, `depth.txt`, `camera.json` and `groundtruth.txt` (when given).
    pub fn finish(self, groundtruth: Option<&[StampedPose]>) -> Result<()> {
        // TUM's three comment lines.
        write_list(
            &self.root.join("rgb.txt"),
            &["color images", "file: 'matmap'", "timestamp filename"],
            self.rgb,
        )?;
        write_list(
            &self.root.join("depth.txt"),
            &["depth maps", "file: 'matmap'", "timestamp filename"],
            self.depth,
        )?;
        let json = self.root.join("camera.json");
        let text = serde_json::to_string_pretty(&self.camera)
            .map_err(|e| DataError::format(&json, e.to_string()))?;
        write_atomic(&json, format!("{text}\n").as_bytes())?;
        if let Some(gt) = groundtruth {
            write_trajectory(&self.root.join("groundtruth.txt"), gt)?;
        }
        Ok(())
    }
}
