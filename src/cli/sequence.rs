//! `--sequence PATH` for the commands that read RGB-D streams: a TUM folder (SPEC §4).

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;
use matmap_data::tum::{TumOptions, TumSequence};
use matmap_data::{Camera, RgbdSource};

#[derive(Args, Debug, Clone)]
pub struct SequenceArgs {
    /// TUM RGB-D sequence folder (rgb.txt, depth.txt, rgb/, depth/).
    #[arg(long)]
    pub sequence: PathBuf,
    /// Camera intrinsics JSON (`{"fx","fy","cx","cy","width","height","depth_scale"}`), overriding
    /// the sequence's camera.json or its freiburg preset.
    #[arg(long)]
    pub camera: Option<PathBuf>,
}

pub struct OpenedSequence {
    pub source: Box<dyn RgbdSource>,
    pub groundtruth: Option<Vec<matmap_data::trajectory::StampedPose>>,
}

pub fn open(args: &SequenceArgs) -> anyhow::Result<OpenedSequence> {
    let camera = args.camera.as_deref().map(Camera::load).transpose()?;
    open_tum(&args.sequence, camera)
}

fn open_tum(path: &Path, camera: Option<Camera>) -> anyhow::Result<OpenedSequence> {
    let opts = TumOptions { camera, ..TumOptions::default() };
    let seq =
        TumSequence::open(path, &opts).with_context(|| format!("opening sequence {}", path.display()))?;
    let groundtruth = seq.groundtruth().map(|g| g.to_vec());
    Ok(OpenedSequence { source: Box::new(seq), groundtruth })
}
