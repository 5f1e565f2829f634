//! The text side of a TUM folder: the image lists, their RGB/depth association and the ground
//! truth. No image is decoded here, so opening a 3,000-frame sequence is cheap.

use std::path::{Path, PathBuf};

use crate::associate::associate;
use crate::error::{DataError, Result};
use crate::trajectory::{StampedPose, read_trajectory};
use crate::tum_text::read_list;

/// One line of `rgb.txt` / `depth.txt`: a timestamp and the image it names.
#[derive(Debug, Clone, PartialEq)]
pub struct ListItem {
    pub timestamp: f64,
    /// Path as written in the list, relative to the folder.
    pub file: String,
    /// Line in the list file, for error messages.
    pub line: usize,
}

/// An associated RGB/depth pair.
#[derive(Debug, Clone, PartialEq)]
pub struct FramePair {
    pub rgb_timestamp: f64,
    pub rgb: PathBuf,
    pub depth_timestamp: f64,
    pub depth: PathBuf,
}

/// The lists of a TUM folder and their association.
#[derive(Debug, Clone)]
pub struct TumIndex {
    pub root: PathBuf,
    pub rgb: Vec<ListItem>,
    pub depth: Vec<ListItem>,
    /// RGB/depth pairs in RGB time order.
    pub associated: Vec<FramePair>,
    /// `groundtruth.txt`, when the folder has one.
    pub groundtruth: Option<Vec<StampedPose>>,
}

/// Reads an image list. A repeated timestamp keeps its last line, as `associate.py`'s `dict` does.
fn read_items(path: &Path) -> Result<Vec<ListItem>> {
    let mut items: Vec<ListItem> = Vec::new();
    for e in read_list(path)? {
        let Some(file) = e.fields.first() else {
            return Err(DataError::parse(path, format!("line {}: expected `timestamp filename`", e.line)));
        };
        items.push(ListItem { timestamp: e.timestamp, file: file.clone(), line: e.line });
    }
    // Stable sort: of equal stamps the last line comes last and replaces the earlier ones.
    items.sort_by(|a, b| a.timestamp.total_cmp(&b.timestamp));
    let mut unique: Vec<ListItem> = Vec::with_capacity(items.len());
    for item in items {
        match unique.last_mut() {
            Some(last) if last.timestamp == item.timestamp => *last = item,
            _ => unique.push(item),
        }
    }
    let items = unique;
    Ok(items)
}

impl TumIndex {
    /// Reads `rgb.txt`, `depth.txt` and `groundtruth.txt` (if present) of `root` and associates
    /// RGB to depth stamps with `associate.py`'s rule (`|t_rgb − (t_depth + offset)| <
    /// max_difference`). Every associated image must exist; the error names the missing one.
    pub fn read(root: &Path, max_difference: f64, offset: f64) -> Result<TumIndex> {
        if !root.is_dir() {
            return Err(DataError::format(root, "not a folder (expected a TUM RGB-D sequence folder)"));
        }
        if !(max_difference > 0.0 && max_difference.is_finite() && offset.is_finite()) {
            return Err(DataError::format(
                root,
                format!(
                    "association needs a positive max difference and a finite offset (got {max_difference}, {offset})"
                ),
            ));
        }
        let rgb_txt = root.join("rgb.txt");
        let depth_txt = root.join("depth.txt");
        let rgb = read_items(&rgb_txt)?;
        let depth = read_items(&depth_txt)?;
        let gt_path = root.join("groundtruth.txt");
        let groundtruth = if gt_path.exists() { Some(read_trajectory(&gt_path)?) } else { None };
        let a: Vec<f64> = rgb.iter().map(|x| x.timestamp).collect();
        let b: Vec<f64> = depth.iter().map(|x| x.timestamp).collect();
        let mut associated = Vec::new();
        for (i, j) in associate(&a, &b, offset, max_difference) {
            let (r, d) = (&rgb[i], &depth[j]);
            for (item, list) in [(r, &rgb_txt), (d, &depth_txt)] {
                let p = root.join(&item.file);
                if !p.is_file() {
                    return Err(DataError::format(
                        &p,
                        format!("missing image (listed in {} line {})", list.display(), item.line),
                    ));
                }
            }
            associated.push(FramePair {
                rgb_timestamp: r.timestamp,
                rgb: root.join(&r.file),
                depth_timestamp: d.timestamp,
                depth: root.join(&d.file),
            });
        }
        Ok(TumIndex { root: root.to_path_buf(), rgb, depth, associated, groundtruth })
    }
}
