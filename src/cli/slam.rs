//! `matmap slam --sequence PATH --out trajectory.txt`: runs RGB-D SLAM over a sequence and writes
//! the camera trajectory in TUM format.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::Arc;

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use matmap_data::trajectory::write_trajectory;
use matmap_mapping::slam::bow::Vocabulary;
use matmap_mapping::slam::dense::write_ply;
use matmap_mapping::slam::{Slam, SlamConfig, TrackingState};

use super::sequence::{self, SequenceArgs};

#[derive(Args, Debug)]
pub struct SlamArgs {
    #[command(flatten)]
    pub sequence: SequenceArgs,
    /// Output trajectory (TUM format, camera-to-map poses of the tracked frames).
    #[arg(long)]
    pub out: PathBuf,
    /// SLAM settings (defaults: configs/slam.toml).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Also write the dense keyframe cloud (binary PLY, from the final keyframe poses).
    #[arg(long)]
    pub cloud: Option<PathBuf>,
    /// BoW vocabulary for relocalisation and loop closing (default: the shipped
    /// configs/slam/vocab-synth.bin, embedded; train one with `matmap vocab`).
    #[arg(long)]
    pub vocabulary: Option<PathBuf>,
    /// Print the summary as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: SlamArgs) -> anyhow::Result<()> {
    let config = match &a.config {
        Some(p) => SlamConfig::load(p)?,
        None => SlamConfig::default(),
    };
    let mut opened = sequence::open(&a.sequence)?;
    let source = opened.source.as_mut();
    let n = source.len_hint().unwrap_or(0);
    let bar = if std::io::stderr().is_terminal() {
        let b = ProgressBar::new(n as u64);
        b.set_style(ProgressStyle::with_template("{bar:40} {pos}/{len} frames {msg} [{elapsed} < {eta}]")?);
        b
    } else {
        ProgressBar::hidden()
    };
    let mut slam = match &a.vocabulary {
        Some(p) => Slam::with_vocabulary(&config, source.camera(), Arc::new(Vocabulary::load(p)?)),
        None => Slam::new(&config, source.camera()),
    };
    let log =
        |bar: &ProgressBar, msg: String| if bar.is_hidden() { eprintln!("{msg}") } else { bar.println(msg) };
    let mut lost_run = 0usize;
    let summary = slam.run(source, |i, out| {
        bar.inc(1);
        let lost = out.state == TrackingState::Lost;
        if lost && lost_run == 0 {
            log(&bar, format!("frame {i}: tracking lost"));
        }
        if out.relocalised {
            log(&bar, format!("frame {i}: relocalised"));
        }
        if let Some(l) = &out.loop_closure {
            log(
                &bar,
                format!(
                    "frame {i}: loop closed, keyframe {} ↔ {} ({} matches, correction {:.3} m)",
                    l.keyframe, l.loop_keyframe, l.inliers, l.correction_m
                ),
            );
        }
        lost_run = if lost { lost_run + 1 } else { 0 };
        if bar.is_hidden() && (i + 1) % 100 == 0 {
            eprintln!("{}/{n} frames", i + 1);
        }
    })?;
    bar.finish_and_clear();
    let trajectory = slam.trajectory();
    write_trajectory(&a.out, &trajectory)?;
    if let Some(path) = &a.cloud {
        let cloud = slam.dense_cloud();
        write_ply(path, &cloud)?;
        if !a.json {
            eprintln!("wrote {} dense points to {}", cloud.len(), path.display());
        }
    }
    if a.json {
        super::print_json(&summary)?;
    } else {
        eprintln!(
            "frames {} (tracked {}, lost {}), relocalisations {}, loops {}, keyframes {} (created {}), map points {}, {:.1} ms/frame (ORB {:.1})",
            summary.frames,
            summary.tracked_frames,
            summary.lost_frames,
            summary.relocalisations,
            summary.loops,
            summary.keyframes,
            summary.keyframes_created,
            summary.map_points,
            summary.ms_per_frame,
            summary.ms_orb_per_frame
        );
        eprintln!("wrote {} poses to {}", trajectory.len(), a.out.display());
    }
    Ok(())
}
