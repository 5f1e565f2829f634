//! `matmap slam --sequence PATH --out trajectory.txt`: runs RGB-D SLAM over a sequence and writes
//! the camera trajectory in TUM format.

use std::path::PathBuf;
use std::sync::Arc;

use clap::Args;
use matmap_data::config_file::Overrides;
use matmap_data::progress::ProgressSink;
use matmap_data::trajectory::write_trajectory;

/// The keyframes-only trajectory written beside `--out`, named as ORB-SLAM names it.
const KEYFRAME_TRAJECTORY: &str = "KeyFrameTrajectory.txt";
use matmap_mapping::MappingConfig;
use matmap_mapping::ply::write_cloud_ply;
use matmap_pipeline::slam_job::run_slam;
use matmap_slam::bow::Vocabulary;
use matmap_slam::{Slam, SlamConfig, TrackingState};

use super::progress::Terminal;
use super::sequence::{self, SequenceArgs};

#[derive(Args, Debug)]
pub struct SlamArgs {
    #[command(flatten)]
    pub sequence: SequenceArgs,
    /// Output trajectory (TUM format, camera-to-map poses of the tracked frames); the keyframes'
    /// poses go to KeyFrameTrajectory.txt in the same folder.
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
    /// Override a SLAM setting, `section.key=value` (TOML value; repeatable), after --config
    /// (or the shipped defaults).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Write the SLAM map (keyframes, map points, descriptors, covisibility, the vocabulary's
    /// identity) to FILE at the end, for --load-map (docs/slam.md).
    #[arg(long, value_name = "FILE")]
    pub save_map: Option<PathBuf>,
    /// Start from a map saved by --save-map: the first frame relocalises in it. It must have
    /// been built with the same vocabulary, ORB settings and camera.
    #[arg(long, value_name = "FILE")]
    pub load_map: Option<PathBuf>,
    /// Localisation only: track against the loaded map (relocalising when lost) without adding
    /// keyframes or map points.
    #[arg(long, requires = "load_map")]
    pub localize: bool,
    /// Print the summary as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: SlamArgs) -> anyhow::Result<()> {
    let overrides = Overrides::parse(&a.set)?;
    let config = match &a.config {
        Some(p) => SlamConfig::load_with(p, &overrides)?,
        None => SlamConfig::default_with(&overrides)?,
    };
    let mut opened = sequence::open(&a.sequence)?;
    let source = opened.source.as_mut();
    let n = source.len_hint();
    let progress = Terminal::new();
    let vocabulary = match &a.vocabulary {
        Some(p) => Arc::new(Vocabulary::load(p)?),
        None => matmap_slam::bow::shipped(),
    };
    let mut slam = match &a.load_map {
        Some(p) => Slam::from_saved_map(&config, source.camera(), vocabulary, p)?,
        None => Slam::with_vocabulary(&config, source.camera(), vocabulary),
    };
    slam.set_localize(a.localize);
    let mut lost_run = 0usize;
    let cloud_config = a.cloud.as_ref().map(|_| MappingConfig::default().cloud);
    let run = run_slam(&mut slam, source, cloud_config.as_ref(), |i, out| {
        progress.update("slam", i + 1, n, "frames");
        let lost = out.state == TrackingState::Lost;
        if lost && lost_run == 0 {
            progress.note(&format!("frame {i}: tracking lost"));
        }
        if out.relocalised {
            progress.note(&format!("frame {i}: relocalised"));
        }
        if let Some(l) = &out.loop_closure {
            progress.note(&format!(
                "frame {i}: loop closed, keyframe {} ↔ {} ({} matches, correction {:.3} m)",
                l.keyframe, l.loop_keyframe, l.inliers, l.correction_m
            ));
        }
        lost_run = if lost { lost_run + 1 } else { 0 };
    })?;
    progress.finish("slam");
    let (summary, trajectory) = (run.summary, run.trajectory);
    if summary.tracked_frames == 0 || trajectory.is_empty() {
        if a.json {
            super::print_json(&summary)?;
        }
        if let Some(map) = &a.load_map {
            anyhow::bail!(
                "{}: no frame of {} relocalised in the map {}, so no trajectory was written to {} \
                 (is it the same place, seen from views like those the map was built from?)",
                a.sequence.sequence.display(),
                summary.frames,
                map.display(),
                a.out.display()
            );
        }
        anyhow::bail!(
            "{}: tracked 0 of {} frames, so no trajectory was written to {} (too few ORB features: \
             too little texture, too small images or no valid depth; docs/slam.md)",
            a.sequence.sequence.display(),
            summary.frames,
            a.out.display()
        );
    }
    write_trajectory(&a.out, &trajectory)?;
    if let Some(p) = &a.save_map {
        slam.save_map(p)?;
        if !a.json {
            eprintln!(
                "wrote the SLAM map ({} keyframes, {} map points) to {}",
                summary.keyframes,
                summary.map_points,
                p.display()
            );
        }
    }
    let keyframes_path = a.out.with_file_name(KEYFRAME_TRAJECTORY);
    write_trajectory(&keyframes_path, &run.keyframe_trajectory)?;
    if let (Some(path), Some(cloud)) = (&a.cloud, &run.cloud) {
        write_cloud_ply(path, cloud)?;
        if !a.json {
            eprintln!("wrote {} dense points to {}", cloud.len(), path.display());
        }
    }
    if let Some(why) = &summary.local_mapping_inline {
        eprintln!("{why}");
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
        eprintln!("wrote {} keyframe poses to {}", run.keyframe_trajectory.len(), keyframes_path.display());
    }
    Ok(())
}
