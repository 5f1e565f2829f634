//! `matmap data inspect`: what a dataset folder or bag holds.
//!
//! Each reader fills one [`InspectReport`]; the CLI prints it as text or, with `--json`, as one
//! JSON object whose keys docs/formats.md lists.

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use serde::Serialize;

use crate::error::{DataError, Result};
use crate::image_inspect;
pub use crate::image_inspect::InspectOptions;

/// The dataset formats matmap reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum DatasetFormat {
    Minc,
    Fmd,
    Washington,
    Tum,
    Rosbag,
    Rosbag2,
}

impl DatasetFormat {
    pub fn name(self) -> &'static str {
        match self {
            DatasetFormat::Minc => "minc",
            DatasetFormat::Fmd => "fmd",
            DatasetFormat::Washington => "washington",
            DatasetFormat::Tum => "tum",
            DatasetFormat::Rosbag => "rosbag",
            DatasetFormat::Rosbag2 => "rosbag2",
        }
    }

    /// Recognises a dataset by the files its original release always has.
    pub fn detect(path: &Path) -> Result<DatasetFormat> {
        if crate::rosbag2::is_rosbag2(path) {
            return Ok(DatasetFormat::Rosbag2);
        }
        if path.is_file() {
            let mut magic = [0u8; 13];
            use std::io::Read;
            let n = std::fs::File::open(path)
                .and_then(|mut f| f.read(&mut magic))
                .map_err(|e| DataError::io(path, e))?;
            if &magic[..n] == b"#ROSBAG V2.0\n" {
                return Ok(DatasetFormat::Rosbag);
            }
            return Err(DataError::format(
                path,
                "not a dataset folder, not a ROS 1 v2.0 bag (no `#ROSBAG V2.0` magic) and not a ROS 2 bag file (MCAP or SQLite)",
            ));
        }
        if !path.is_dir() {
            return Err(DataError::format(path, "no such file or folder"));
        }
        let has = |p: &str| path.join(p).exists();
        if has("categories.txt") && has("images") && has("labels") {
            Ok(DatasetFormat::Minc)
        } else if has("image") && has("mask") {
            Ok(DatasetFormat::Fmd)
        } else if has("rgb.txt") && has("depth.txt") {
            Ok(DatasetFormat::Tum)
        } else if has("rgbd-dataset") || has("testinstance_ids.txt") || looks_like_washington(path) {
            Ok(DatasetFormat::Washington)
        } else {
            Err(DataError::format(
                path,
                "cannot tell the dataset format (expected MINC-2500 categories.txt+images/+labels/, FMD image/+mask/, \
                 Washington rgbd-dataset/, TUM rgb.txt+depth.txt, a ROS 2 bag's metadata.yaml, or a .bag); pass --format",
            ))
        }
    }
}

/// A folder of `<cat>/<cat>_<inst>/` instance folders, as in Washington's `rgbd-dataset/`.
fn looks_like_washington(path: &Path) -> bool {
    let Ok(entries) = std::fs::read_dir(path) else { return false };
    entries.flatten().filter(|e| e.path().is_dir()).take(4).any(|cat| {
        let name = cat.file_name().to_string_lossy().into_owned();
        std::fs::read_dir(cat.path())
            .map(|inner| {
                inner.flatten().any(|i| {
                    let n = i.file_name().to_string_lossy().into_owned();
                    n.strip_prefix(&format!("{name}_")).is_some_and(|rest| rest.parse::<u32>().is_ok())
                })
            })
            .unwrap_or(false)
    })
}

impl FromStr for DatasetFormat {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "minc" => Ok(DatasetFormat::Minc),
            "fmd" => Ok(DatasetFormat::Fmd),
            "washington" => Ok(DatasetFormat::Washington),
            "tum" => Ok(DatasetFormat::Tum),
            "rosbag" | "bag" => Ok(DatasetFormat::Rosbag),
            "rosbag2" => Ok(DatasetFormat::Rosbag2),
            _ => Err(format!("unknown format `{s}` (auto, minc, fmd, washington, tum, rosbag, rosbag2)")),
        }
    }
}

/// Depth statistics over the frames that were read.
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct DepthStats {
    pub min_m: f64,
    pub max_m: f64,
    /// Fraction of pixels with no depth (0, NaN) over all depth pixels read.
    pub invalid_fraction: f64,
    pub frames_read: usize,
}

/// One topic of a bag.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct TopicInfo {
    pub topic: String,
    #[serde(rename = "type")]
    pub msg_type: String,
    pub messages: u64,
}

/// What `data inspect` reports; absent fields are left out of the JSON.
#[derive(Debug, Clone, Serialize, Default)]
pub struct InspectReport {
    pub format: Option<DatasetFormat>,
    pub path: PathBuf,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub categories: Option<BTreeMap<String, usize>>,
    /// Taxonomy material → samples kept (image datasets).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub materials: Option<BTreeMap<String, usize>>,
    /// Where the category → material table came from (a file, or the embedded default).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub materials_source: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub splits: Option<BTreeMap<String, usize>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub skipped: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub skipped_reasons: Option<BTreeMap<String, usize>>,
    /// `"WxH"` → number of images of that size.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub image_sizes: Option<BTreeMap<String, usize>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub depth_stats: Option<DepthStats>,
    // TUM sequences.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rgb: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub depth: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub groundtruth: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub associated: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub camera: Option<serde_json::Value>,
    // ROS bags.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub topics: Option<Vec<TopicInfo>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub chunks: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub compression: Option<BTreeMap<String, usize>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub start: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub end: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub indexed: Option<bool>,
    /// ROS 2 bags: the storage plugin (`mcap`, `sqlite3`) and the number of storage files.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub storage: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub files: Option<usize>,
}

impl InspectReport {
    pub fn new(format: DatasetFormat, path: &Path) -> Self {
        InspectReport { format: Some(format), path: path.to_path_buf(), ..Default::default() }
    }
}

impl fmt::Display for InspectReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let fmt_name = self.format.map(|x| x.name()).unwrap_or("?");
        writeln!(f, "{} ({fmt_name})", self.path.display())?;
        let table = |f: &mut fmt::Formatter<'_>, title: &str, m: &BTreeMap<String, usize>| -> fmt::Result {
            writeln!(f, "{title}:")?;
            if m.is_empty() {
                writeln!(f, "  (none)")?;
            }
            let w = m.keys().map(|k| k.len()).max().unwrap_or(0);
            for (k, v) in m {
                writeln!(f, "  {k:<w$}  {v}")?;
            }
            Ok(())
        };
        if let Some(m) = &self.categories {
            table(f, &format!("categories ({}, {} items)", m.len(), m.values().sum::<usize>()), m)?;
        }
        if let Some(m) = &self.materials {
            let title = match &self.materials_source {
                Some(src) => format!("materials (map: {src})"),
                None => "materials".to_string(),
            };
            table(f, &title, m)?;
        }
        if let Some(m) = &self.splits {
            table(f, "splits", m)?;
        }
        if let Some(m) = &self.image_sizes {
            table(f, "image sizes", m)?;
        }
        for (name, v) in [
            ("rgb frames", self.rgb),
            ("depth frames", self.depth),
            ("ground-truth poses", self.groundtruth),
            ("associated pairs", self.associated),
        ] {
            if let Some(v) = v {
                writeln!(f, "{name}: {v}")?;
            }
        }
        if let Some(c) = &self.camera {
            writeln!(f, "camera: {c}")?;
        }
        if let Some(d) = &self.depth_stats {
            writeln!(
                f,
                "depth: {:.3}–{:.3} m over {} frames, {:.1}% invalid pixels",
                d.min_m,
                d.max_m,
                d.frames_read,
                100.0 * d.invalid_fraction
            )?;
        }
        if let Some(s) = &self.storage {
            writeln!(
                f,
                "storage: {s} ({} file{})",
                self.files.unwrap_or(1),
                if self.files == Some(1) { "" } else { "s" }
            )?;
        }
        if let Some(t) = &self.topics {
            writeln!(f, "topics:")?;
            for ti in t {
                writeln!(f, "  {}  {}  {} messages", ti.topic, ti.msg_type, ti.messages)?;
            }
        }
        if let Some(c) = self.chunks {
            writeln!(f, "chunks: {c}")?;
        }
        if let Some(m) = &self.compression {
            table(f, "chunk compression", m)?;
        }
        if let (Some(s), Some(e)) = (self.start, self.end) {
            writeln!(f, "time span: {s:.6} – {e:.6} ({:.3} s)", e - s)?;
        }
        if let Some(i) = self.indexed {
            writeln!(f, "indexed: {i}")?;
        }
        if let Some(s) = self.skipped {
            writeln!(f, "skipped: {s}")?;
            if let Some(r) = &self.skipped_reasons {
                for (k, v) in r {
                    writeln!(f, "  {v}  {k}")?;
                }
            }
        }
        Ok(())
    }
}

/// Inspects `path`, detecting its format unless one is given, with default [`InspectOptions`].
pub fn inspect(path: &Path, format: Option<DatasetFormat>) -> Result<InspectReport> {
    inspect_with(path, format, &InspectOptions::default())
}

/// Inspects `path` with explicit options (material map file, sample sizes).
pub fn inspect_with(
    path: &Path,
    format: Option<DatasetFormat>,
    opts: &InspectOptions,
) -> Result<InspectReport> {
    let format = match format {
        Some(f) => f,
        None => DatasetFormat::detect(path)?,
    };
    match format {
        DatasetFormat::Tum => crate::tum::inspect_tum(path),
        DatasetFormat::Minc => image_inspect::inspect_minc(path, opts),
        DatasetFormat::Fmd => image_inspect::inspect_fmd(path, opts),
        DatasetFormat::Washington => image_inspect::inspect_washington(path, opts),
        DatasetFormat::Rosbag => crate::rosbag::inspect(path),
        DatasetFormat::Rosbag2 => crate::rosbag2::inspect(path),
    }
}
