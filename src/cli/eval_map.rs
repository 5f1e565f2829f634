//! `matmap eval map DIR --ground-truth SEQUENCE [--json] [--plot DIR]`.

use std::path::PathBuf;

use clap::Args;
use matmap_eval::ground_truth::GroundTruthSource;
use matmap_eval::map_folder::{MapAlignment, MapEvalOptions, evaluate_map_folder};

#[derive(Args, Debug)]
pub struct EvalMapArgs {
    /// Map folder written by `matmap map` (map.ply, objects.json, trajectory.txt).
    pub dir: PathBuf,
    /// Ground truth: a sequence folder (its ground_truth.ply when present, else its labels/,
    /// instances/ and objects.json back-projected; groundtruth.txt aligns the map), or a labelled
    /// PLY in map.ply's layout (the map must then be in its frame).
    #[arg(long)]
    pub ground_truth: PathBuf,
    /// With a sequence folder, score against its back-projected label images even when it has a
    /// ground_truth.ply.
    #[arg(long)]
    pub back_project: bool,
    /// Voxel size of the comparison (metres).
    #[arg(long, default_value_t = 0.05)]
    pub voxel: f32,
    /// Use every n-th ground-truth frame.
    #[arg(long, default_value_t = 5)]
    pub frame_stride: usize,
    /// Alignment of the map to the ground truth: positions (the ATE transform) or poses
    /// (camera centres and orientations; well-conditioned on short, straight paths).
    #[arg(long, default_value = "positions", value_parser = parse_align)]
    pub align: MapAlignment,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Also draw the scores into this folder: iou.png (per-material IoU bars with their
    /// ceilings) and confusion.png (voxels by ground-truth and map label).
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
}

fn parse_align(s: &str) -> Result<MapAlignment, String> {
    match s {
        "positions" => Ok(MapAlignment::Positions),
        "poses" => Ok(MapAlignment::Poses),
        _ => Err(format!("unknown alignment `{s}` (expected positions or poses)")),
    }
}

pub fn run(a: EvalMapArgs) -> anyhow::Result<()> {
    let opts = MapEvalOptions {
        voxel: a.voxel,
        frame_stride: a.frame_stride,
        align: a.align,
        back_project: a.back_project,
        ..MapEvalOptions::default()
    };
    let e = evaluate_map_folder(&a.dir, &a.ground_truth, &opts)?;
    for w in &e.warnings {
        eprintln!("warning: {w}");
    }
    if let Some(dir) = &a.plot {
        let title = a.dir.file_name().map_or("map".into(), |n| n.to_string_lossy().into_owned());
        for f in matmap_eval::plot::write_plots(dir, &e.scores, &title)? {
            eprintln!("wrote {}", f.display());
        }
    }
    if a.json {
        return super::print_json(&e);
    }
    let s = &e.scores;
    let source = match e.ground_truth {
        GroundTruthSource::LabelledPly => "labelled PLY".to_string(),
        GroundTruthSource::BackProjected => format!("{} back-projected frames", e.gt_frames_used),
    };
    println!("map {} against {} ({source}, voxel {} m)", a.dir.display(), a.ground_truth.display(), s.voxel);
    if e.alignment == MapAlignment::None {
        println!("no ground-truth trajectory: the map is scored in its own frame, unaligned");
    } else {
        println!(
            "trajectory ATE RMSE {:.4} m over {} pairs (alignment used for the map)",
            e.ate_rmse, e.ate_pairs
        );
    }
    println!("| material | #objects | IoU | AP@0.25 | AP@0.5 |");
    println!("|---|---|---|---|---|");
    let f = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{x:.3}"));
    for m in &s.per_material {
        println!("| {} | {} | {:.3} | {} | {} |", m.material, m.gt_objects, m.iou, f(m.ap25), f(m.ap50));
    }
    println!(
        "mean IoU {:.3}, coverage {:.3}, material accuracy on covered object voxels {:.3}",
        s.mean_iou, s.coverage, s.material_accuracy
    );
    println!(
        "ceiling (these points labelled perfectly) mean IoU {:.3}; geometric agreement {:.3} of {} map voxels",
        s.ceiling_mean_iou, s.geometric_agreement, s.map_voxels
    );
    println!(
        "mAP@0.25 {:.3} / mAP@0.5 {:.3} by material; {:.3} / {:.3} by class",
        s.map25_material, s.map50_material, s.map25_class, s.map50_class
    );
    println!("objects: {} detected, {} in ground truth", s.detected_objects, s.gt_objects);
    println!(
        "voxel errors (missed: unmapped / unlabelled / other material; false: on room / on other object / off surface):"
    );
    for m in &s.per_material {
        let e = &m.errors;
        println!(
            "  {:<10} missed {} / {} / {}; false {} / {} / {}",
            m.material.to_string(),
            e.missed_unmapped,
            e.missed_unlabelled,
            e.missed_other_material,
            e.false_on_background,
            e.false_on_other_object,
            e.false_off_surface
        );
    }
    Ok(())
}
