//! A TUM folder as an [`RgbdSource`]: frames are decoded one at a time, on demand.

use std::path::Path;

use crate::error::{DataError, Result};
use crate::frame::{Camera, RgbdFrame, RgbdSource};
use crate::image_io::{read_depth16, read_rgb};
use crate::trajectory::StampedPose;

use super::camera::{CameraSource, DepthFactor, resolve_camera};
use super::index::{FramePair, TumIndex};

/// How to read a TUM folder.
#[derive(Debug, Clone, PartialEq)]
pub struct TumOptions {
    /// RGB/depth association window in seconds (`associate.py --max_difference`, 0.02).
    pub max_difference: f64,
    /// Added to depth stamps before association (`associate.py --offset`, 0).
    pub offset: f64,
    /// Intrinsics given by the caller (`--camera FILE`); overrides `camera.json`.
    pub camera: Option<Camera>,
    /// Depth units per metre, overriding the camera's `depth_scale`.
    pub depth_scale: Option<f64>,
    /// Depth factor of the Freiburg presets used when the camera comes from the folder name.
    pub depth_factor: DepthFactor,
}

impl Default for TumOptions {
    fn default() -> Self {
        TumOptions {
            max_difference: 0.02,
            offset: 0.0,
            camera: None,
            depth_scale: None,
            depth_factor: DepthFactor::Tum,
        }
    }
}

/// An opened TUM sequence.
#[derive(Debug, Clone)]
pub struct TumSequence {
    index: TumIndex,
    camera: Camera,
    camera_source: CameraSource,
    cursor: usize,
}

impl TumSequence {
    pub fn open(root: &Path, opts: &TumOptions) -> Result<TumSequence> {
        let index = TumIndex::read(root, opts.max_difference, opts.offset)?;
        if index.associated.is_empty() {
            // Nothing to process: said here, naming the lists, not later as "0 frames tracked".
            return Err(DataError::format(
                root,
                format!(
                    "rgb.txt ({} images) and depth.txt ({} images) give no RGB-D pair within {} s: no frame to process",
                    index.rgb.len(),
                    index.depth.len(),
                    opts.max_difference
                ),
            ));
        }
        let (mut camera, camera_source) = resolve_camera(root, opts.camera, opts.depth_factor)?;
        if let Some(s) = opts.depth_scale {
            camera.depth_scale = s;
            camera.validate(root)?;
        }
        Ok(TumSequence { index, camera, camera_source, cursor: 0 })
    }

    pub fn index(&self) -> &TumIndex {
        &self.index
    }
    pub fn associated(&self) -> &[FramePair] {
        &self.index.associated
    }
    pub fn groundtruth(&self) -> Option<&[StampedPose]> {
        self.index.groundtruth.as_deref()
    }
    pub fn camera_source(&self) -> &CameraSource {
        &self.camera_source
    }
    pub fn len(&self) -> usize {
        self.index.associated.len()
    }
    pub fn is_empty(&self) -> bool {
        self.index.associated.is_empty()
    }
    /// Starts [`RgbdSource::next_frame`] from the first frame again.
    pub fn rewind(&mut self) {
        self.cursor = 0;
    }

    /// Decodes associated frame `i`: RGB, and depth in metres (raw / depth scale, 0 = invalid).
    /// RGB and depth must have the same size, and that of the camera.
    pub fn read_frame(&self, i: usize) -> Result<RgbdFrame> {
        let pair = self.index.associated.get(i).ok_or_else(|| {
            DataError::format(&self.index.root, format!("frame {i} out of range ({} frames)", self.len()))
        })?;
        let frame = decode_pair(pair, self.camera.depth_scale)?;
        let rgb = &frame.rgb;
        if rgb.dimensions() != (self.camera.width, self.camera.height) {
            return Err(DataError::format(
                &pair.rgb,
                format!(
                    "image is {}x{} but the camera ({}) is {}x{}",
                    rgb.width(),
                    rgb.height(),
                    self.camera_source,
                    self.camera.width,
                    self.camera.height
                ),
            ));
        }
        Ok(frame)
    }
}

/// Decodes one associated pair, depth in metres at `depth_scale` units per metre; RGB and depth
/// must have the same size (depth is registered to RGB pixel for pixel).
pub(crate) fn decode_pair(pair: &FramePair, depth_scale: f64) -> Result<RgbdFrame> {
    let rgb = read_rgb(&pair.rgb)?;
    let raw = read_depth16(&pair.depth)?;
    if raw.dimensions() != rgb.dimensions() {
        return Err(DataError::format(
            &pair.depth,
            format!(
                "depth is {}x{} but its RGB image {} is {}x{}",
                raw.width(),
                raw.height(),
                pair.rgb.display(),
                rgb.width(),
                rgb.height()
            ),
        ));
    }
    let scale = depth_scale as f32;
    let depth = raw.into_raw().into_iter().map(|d| if d == 0 { 0.0 } else { f32::from(d) / scale }).collect();
    Ok(RgbdFrame { timestamp: pair.rgb_timestamp, depth_timestamp: pair.depth_timestamp, rgb, depth })
}

impl RgbdSource for TumSequence {
    fn camera(&self) -> Camera {
        self.camera
    }
    fn len_hint(&self) -> Option<usize> {
        Some(self.len())
    }
    fn next_frame(&mut self) -> Option<Result<RgbdFrame>> {
        if self.cursor >= self.len() {
            return None;
        }
        let f = self.read_frame(self.cursor);
        self.cursor += 1;
        Some(f)
    }
    fn skip_frames(&mut self, n: usize) -> Result<usize> {
        let k = n.min(self.len() - self.cursor.min(self.len()));
        self.cursor += k;
        Ok(k)
    }
}
