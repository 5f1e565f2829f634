//! Washington RGB-D Object dataset, cropped release (Lai, Bo, Ren, Fox, ICRA 2011), read as
//! published (docs/datasets.md):
//! `rgbd-dataset/<cat>/<cat>_<i>/<cat>_<i>_<video>_<frame>_{crop.png,depthcrop.png,maskcrop.png,loc.txt}`,
//! plus the category-recognition trials of `testinstance_ids.txt`.
//!
//! Error or skip: a category folder with no `<cat>_<i>` instance folder, an unreadable folder, a
//! malformed `loc.txt`, and a malformed or inconsistent `testinstance_ids.txt` are errors naming
//! the file. Skipped and counted, one count per frame group: groups missing any of the four files
//! (the release has such frames), groups of categories the material map drops. Also counted:
//! unrecognised files and folders. Frames left out by `frame_step` are counted apart
//! ([`Washington::subsampled_out`]), not as skipped. Pixel-level problems (truncated PNG, 8-bit
//! depth, RGB/depth/mask size mismatch) are found when a crop is read ([`crop::load_crop`]) or
//! checked ([`crop::check_headers`], [`crop::check_all`]), as errors naming the file.

pub mod cloud;
pub mod crop;
pub mod trials;

use std::collections::{BTreeMap, HashSet};
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::dirscan;
use crate::error::{DataError, Result};
use crate::sample::{MaterialDataset, MaterialSample, Split};
use crate::taxonomy::{Material, MaterialMap};

/// The four files of one frame group, in this order.
pub const KINDS: [&str; 4] = ["crop.png", "depthcrop.png", "maskcrop.png", "loc.txt"];
/// The trial list's file name.
pub const TRIALS_FILE: &str = "testinstance_ids.txt";

/// How to read the dataset.
#[derive(Debug, Clone)]
pub struct WashingtonOptions {
    /// Keep frames 1, 1 + step, 1 + 2·step, … of every video. The category-recognition protocol
    /// subsamples every 5th frame ([`WashingtonOptions::protocol`]); 1 keeps all.
    pub frame_step: u32,
    /// The trial list; when `None` it is looked for as `testinstance_ids.txt` in the given root,
    /// in `rgbd-dataset/` and beside it, and its absence means no trials.
    pub testinstance_ids: Option<PathBuf>,
}

impl Default for WashingtonOptions {
    fn default() -> Self {
        WashingtonOptions { frame_step: 1, testinstance_ids: None }
    }
}

impl WashingtonOptions {
    /// Lai et al.'s category-recognition setting: every 5th frame.
    pub fn protocol() -> Self {
        WashingtonOptions { frame_step: 5, ..Default::default() }
    }
}

/// A loaded Washington RGB-D folder.
#[derive(Debug, Clone)]
pub struct Washington {
    pub dataset: MaterialDataset,
    /// Complete frame groups per category (after subsampling), mapped or not.
    pub category_counts: BTreeMap<String, usize>,
    /// The 10 leave-one-instance-out trials, in file order (empty when there is no trial list).
    pub trials: Vec<Split>,
    /// The trial list that was read.
    pub trials_file: Option<PathBuf>,
    /// Frame groups left out by `frame_step`.
    pub subsampled_out: usize,
}

/// The folder holding the category folders: `root/rgbd-dataset` if present, else `root`.
pub fn data_dir(root: &Path) -> PathBuf {
    let inner = root.join("rgbd-dataset");
    if inner.is_dir() { inner } else { root.to_path_buf() }
}

/// `<cat>_<i>` → i, for an instance folder of category `cat`.
pub fn instance_number(cat: &str, name: &str) -> Option<u32> {
    name.strip_prefix(cat)?.strip_prefix('_')?.parse().ok()
}

/// `<inst>_<video>_<frame>_<kind>` → (video, frame, kind index into [`KINDS`]).
pub fn parse_file_name(instance: &str, name: &str) -> Option<(u32, u32, usize)> {
    let rest = name.strip_prefix(instance)?.strip_prefix('_')?;
    let (video, rest) = rest.split_once('_')?;
    let (frame, kind) = rest.split_once('_')?;
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    if !digits(video) || !digits(frame) {
        return None;
    }
    Some((video.parse().ok()?, frame.parse().ok()?, KINDS.iter().position(|k| *k == kind)?))
}

/// Reads `loc.txt`: one line `x,y`, the crop's top-left corner in the 640×480 frame (1-based, as
/// `depthToCloud.m`'s `topleft`).
pub fn read_loc(path: &Path) -> Result<[u32; 2]> {
    let text = std::fs::read_to_string(path).map_err(|e| DataError::io(path, e))?;
    let line = text.lines().map(str::trim).find(|l| !l.is_empty()).unwrap_or("");
    let parsed =
        line.split_once(',').and_then(|(x, y)| Some([x.trim().parse().ok()?, y.trim().parse().ok()?]));
    parsed.ok_or_else(|| DataError::parse(path, format!("expected `x,y` (two integers), found `{line}`")))
}

struct InstanceJob {
    category: String,
    instance: String,
    dir: PathBuf,
    material: Option<Material>,
}

#[derive(Default)]
struct InstanceScan {
    samples: Vec<MaterialSample>,
    complete: usize,
    subsampled_out: usize,
    skipped: BTreeMap<String, usize>,
}

fn scan_instance(job: &InstanceJob, step: u32) -> Result<InstanceScan> {
    let mut scan = InstanceScan::default();
    let mut groups: BTreeMap<(u32, u32), [Option<PathBuf>; 4]> = BTreeMap::new();
    for e in dirscan::list(&job.dir)? {
        match parse_file_name(&job.instance, &e.name).filter(|_| !e.is_dir) {
            Some((video, frame, kind)) => groups.entry((video, frame)).or_default()[kind] = Some(e.path),
            None => *scan.skipped.entry("unrecognised entry in an instance folder".into()).or_insert(0) += 1,
        }
    }
    for ((video, frame), files) in groups {
        if frame % step != 1 % step {
            scan.subsampled_out += 1;
            continue;
        }
        let missing: Vec<&str> = (0..4).filter(|&k| files[k].is_none()).map(|k| KINDS[k]).collect();
        if !missing.is_empty() {
            let reason = format!("incomplete frame group (no {})", missing.join(", "));
            *scan.skipped.entry(reason).or_insert(0) += 1;
            continue;
        }
        scan.complete += 1;
        let Some(material) = job.material else { continue };
        let [Some(rgb), Some(depth), Some(mask), Some(loc)] = files else { continue };
        scan.samples.push(MaterialSample {
            loc: Some(read_loc(&loc)?),
            rgb,
            depth: Some(depth),
            mask: Some(mask),
            category: job.category.clone(),
            instance: Some(job.instance.clone()),
            video: Some(video),
            frame: Some(frame),
            material,
        });
    }
    Ok(scan)
}

/// Loads the dataset under `root` (the folder holding `rgbd-dataset/`, or that folder itself).
pub fn load(root: &Path, map: &MaterialMap, opts: &WashingtonOptions) -> Result<Washington> {
    if opts.frame_step == 0 {
        return Err(DataError::format(root, "frame step must be at least 1"));
    }
    let dir = data_dir(root);
    let mut ds =
        MaterialDataset { format: "washington".into(), root: root.to_path_buf(), ..Default::default() };
    let mut jobs = Vec::new();
    let mut instance_folders: HashSet<String> = HashSet::new();
    let mut category_counts = BTreeMap::new();
    for cat in dirscan::list(&dir)? {
        // A `configs/materials/` folder may sit in the data root (see `materials::candidate_paths`).
        if cat.is_dir && cat.name == "configs" && cat.path.join("materials").is_dir() {
            continue;
        }
        if !cat.is_dir {
            if cat.name != TRIALS_FILE {
                *ds.skipped.entry("unexpected file beside the category folders".into()).or_insert(0) += 1;
            }
            continue;
        }
        let mut insts: Vec<(u32, dirscan::Entry)> = Vec::new();
        for e in dirscan::list(&cat.path)? {
            match instance_number(&cat.name, &e.name).filter(|_| e.is_dir) {
                Some(i) => insts.push((i, e)),
                None => *ds.skipped.entry("unexpected entry in a category folder".into()).or_insert(0) += 1,
            }
        }
        if insts.is_empty() {
            return Err(DataError::format(
                &cat.path,
                format!("category folder has no `{}_<n>` instance folders", cat.name),
            ));
        }
        insts.sort_by_key(|(i, _)| *i);
        category_counts.insert(cat.name.clone(), 0usize);
        let material = map.material(&cat.name);
        for (_, e) in insts {
            instance_folders.insert(e.name.clone());
            jobs.push(InstanceJob { category: cat.name.clone(), instance: e.name, dir: e.path, material });
        }
    }
    if category_counts.is_empty() {
        return Err(DataError::format(
            &dir,
            "no category folders (expected rgbd-dataset/<category>/<category>_<n>/)",
        ));
    }
    let scans: Vec<InstanceScan> =
        jobs.par_iter().map(|j| scan_instance(j, opts.frame_step)).collect::<Result<_>>()?;
    let mut subsampled_out = 0;
    for (job, scan) in jobs.iter().zip(scans) {
        *category_counts.entry(job.category.clone()).or_insert(0) += scan.complete;
        if job.material.is_none() && scan.complete > 0 {
            *ds.skipped.entry(format!("unmapped category: {}", job.category)).or_insert(0) += scan.complete;
        }
        for (reason, n) in scan.skipped {
            *ds.skipped.entry(reason).or_insert(0) += n;
        }
        subsampled_out += scan.subsampled_out;
        ds.samples.extend(scan.samples);
    }
    if ds.samples.is_empty() {
        return Err(DataError::format(
            &dir,
            "no samples: no complete frame group of a category that the material map maps",
        ));
    }
    let trials_file = match &opts.testinstance_ids {
        Some(p) => Some(p.clone()),
        None => trials::find(root, &dir),
    };
    let trials = match &trials_file {
        Some(p) => trials::splits(&ds, &trials::parse(p)?, p, &category_counts, &instance_folders)?,
        None => Vec::<Split>::new(),
    };
    Ok(Washington { dataset: ds, category_counts, trials, trials_file, subsampled_out })
}
