//! The `tum` arm of `matmap data inspect`: list and association counts, the camera and
//! where it came from, and image sizes and depth statistics over a bounded sample of frames.

use std::collections::BTreeMap;
use std::path::Path;

use serde_json::json;

use crate::error::Result;
use crate::inspect::{DatasetFormat, DepthStats, InspectReport};

use super::camera::{DepthFactor, resolve_camera};
use super::index::TumIndex;
use super::sequence::decode_pair;

/// At most this many frames, spread evenly over the sequence, are decoded for sizes and depth
/// statistics, so inspecting a long sequence stays quick.
pub const INSPECT_SAMPLE_FRAMES: usize = 8;

/// Inspects TUM folder `path` with the default association (0.02 s).
pub fn inspect_tum(path: &Path) -> Result<InspectReport> {
    let index = TumIndex::read(path, 0.02, 0.0)?;
    let mut report = InspectReport::new(DatasetFormat::Tum, path);
    report.rgb = Some(index.rgb.len());
    report.depth = Some(index.depth.len());
    report.groundtruth = index.groundtruth.as_ref().map(Vec::len);
    report.associated = Some(index.associated.len());
    // A folder without intrinsics can still be inspected; its depth is read at TUM's 5000.
    let (depth_scale, camera) = match resolve_camera(path, None, DepthFactor::Tum) {
        Ok((c, src)) => (
            c.depth_scale,
            json!({"fx": c.fx, "fy": c.fy, "cx": c.cx, "cy": c.cy, "width": c.width, "height": c.height,
                   "depth_scale": c.depth_scale, "source": src.to_string()}),
        ),
        Err(e) => (5000.0, json!(format!("unknown ({e})"))),
    };
    report.camera = Some(camera);

    let n = index.associated.len();
    let k = n.min(INSPECT_SAMPLE_FRAMES);
    let mut sizes: BTreeMap<String, usize> = BTreeMap::new();
    let (mut min, mut max, mut invalid, mut total) = (f64::INFINITY, 0.0f64, 0usize, 0usize);
    for s in 0..k {
        let i = if k > 1 { s * (n - 1) / (k - 1) } else { 0 };
        let f = decode_pair(&index.associated[i], depth_scale)?;
        *sizes.entry(format!("{}x{}", f.width(), f.height())).or_default() += 1;
        for &d in &f.depth {
            if d > 0.0 && d.is_finite() {
                min = min.min(f64::from(d));
                max = max.max(f64::from(d));
            } else {
                invalid += 1;
            }
        }
        total += f.depth.len();
    }
    if k > 0 {
        report.image_sizes = Some(sizes);
        report.depth_stats = Some(DepthStats {
            min_m: if min.is_finite() { min } else { 0.0 },
            max_m: max,
            invalid_fraction: if total > 0 { invalid as f64 / total as f64 } else { 0.0 },
            frames_read: k,
        });
    }
    Ok(report)
}
