//! The synthetic RGB-D world with exact ground truth (`matmap synth`, docs/synth.md): rooms generated
//! from a seed and a config, a CPU ray caster with per-material reflectance, a Kinect-like depth
//! sensor model, generated or replayed camera paths, and writers for the formats of docs/formats.md (TUM
//! sequence with labels/instances/objects/detections, Washington crops, MINC patches, YOLO text,
//! and a ROS1 bag of the sequence).
//!
//! Same seed and config give byte-identical files: every random choice draws from a stream keyed
//! by (seed, purpose, item), never from thread order.

pub mod config;
pub mod contact;
pub mod crops;
pub mod geometry;
pub mod materials;
pub mod minc;
pub mod noise;
pub mod path;
pub mod render;
pub mod room_views;
pub mod rosbag;
pub mod scene;
pub mod sequence;
pub mod textures;
pub mod views;
pub mod washington;
pub mod world;
pub mod yolo;

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use matmap_data::progress::ProgressSink;

use serde::Serialize;

pub use config::SynthConfig;

use crate::materials::TextureLibrary;
use matmap_data::error::{DataError, Result};
use matmap_data::fsutil::write_atomic;

/// What to write and where.
#[derive(Debug, Clone)]
pub struct SynthOptions {
    pub out: PathBuf,
    pub seed: u64,
    /// A TUM `groundtruth.txt` to replay instead of a generated path.
    pub trajectory: Option<PathBuf>,
    pub sequence: bool,
    pub crops: bool,
    pub yolo: bool,
    /// Also write the sequence as `sequence.bag` (ROS1, TUM bag topics) with this chunk compression.
    pub bag: Option<rosbag::BagCompression>,
}

/// Figures of a run (also written, without timings, to `sequence/synth.json`).
#[derive(Debug, Clone, Serialize)]
pub struct SynthSummary {
    pub generator: String,
    pub config: String,
    pub seed: u64,
    pub camera: matmap_data::frame::Camera,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub path: Option<world::PathSource>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sequence: Option<sequence::SequenceStats>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub crops: Option<crops::CropStats>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub yolo: Option<yolo::YoloStats>,
    /// Frames in `sequence.bag`, when written.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bag_frames: Option<usize>,
    /// Real tiles found (stem → file) and missing, and per material the textures the sequence's
    /// objects wear.
    pub textures_found: BTreeMap<String, String>,
    pub textures_missing: Vec<String>,
    pub textures_unreadable: Vec<String>,
    pub textures_used: BTreeMap<String, BTreeSet<String>>,
    /// Wall-clock seconds of the sequence stage and ms per frame (not written to synth.json).
    #[serde(skip)]
    pub sequence_wall_s: f64,
}

/// Generates the world and writes the requested parts under `opts.out`:
/// `sequence/`, `washington/`, `minc/`, `yolo/` and optionally `sequence.bag`.
/// Progress goes to `progress` as the tasks `synth sequence`, `synth crops` and `synth yolo`.
pub fn synthesize(
    cfg: &SynthConfig,
    opts: &SynthOptions,
    progress: &dyn ProgressSink,
) -> Result<SynthSummary> {
    let task = |name: &'static str| move |d: usize, t: usize| progress.update(name, d, Some(t), "");
    let lib = TextureLibrary::load(cfg);
    std::fs::create_dir_all(&opts.out).map_err(|e| DataError::io(&opts.out, e))?;
    let mut summary = SynthSummary {
        generator: format!("matmap synth {}", env!("CARGO_PKG_VERSION")),
        config: cfg.name.clone(),
        seed: opts.seed,
        camera: cfg.camera,
        path: None,
        sequence: None,
        crops: None,
        yolo: None,
        bag_frames: None,
        textures_found: lib.found.clone(),
        textures_missing: lib.missing.clone(),
        textures_unreadable: lib.unreadable.clone(),
        textures_used: BTreeMap::new(),
        sequence_wall_s: 0.0,
    };
    let seq_dir = opts.out.join("sequence");
    if opts.sequence {
        let w = world::sequence_world(cfg, &lib, opts.seed, opts.trajectory.as_deref())?;
        for o in &w.scene.objects {
            summary
                .textures_used
                .entry(o.material.name().to_string())
                .or_default()
                .insert(o.look.albedo.describe());
        }
        let stats = sequence::write_sequence(cfg, &w, &seq_dir, opts.seed, &task("synth sequence"))?;
        progress.finish("synth sequence");
        summary.sequence_wall_s = stats.wall_s;
        summary.sequence = Some(stats);
        summary.path = Some(w.source);
        if let Some(c) = opts.bag {
            summary.bag_frames = Some(rosbag::write_bag(&seq_dir, &opts.out.join("sequence.bag"), c)?);
        }
    }
    if opts.crops {
        summary.crops = Some(crops::write_crop_datasets(
            cfg,
            &lib,
            opts.seed,
            &opts.out.join("washington"),
            &opts.out.join("minc"),
            &task("synth crops"),
        )?);
        progress.finish("synth crops");
    }
    if opts.yolo {
        summary.yolo =
            Some(yolo::write_yolo(cfg, &lib, opts.seed, &opts.out.join("yolo"), &task("synth yolo"))?);
        progress.finish("synth yolo");
    }
    let meta_dir = if opts.sequence { seq_dir } else { opts.out.clone() };
    write_metadata(&meta_dir.join("synth.json"), &summary)?;
    Ok(summary)
}

fn write_metadata(path: &Path, summary: &SynthSummary) -> Result<()> {
    let text = serde_json::to_string_pretty(summary).map_err(|e| DataError::parse(path, e.to_string()))?;
    write_atomic(path, text.as_bytes())
}
