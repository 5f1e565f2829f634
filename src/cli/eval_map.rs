//! `matmap eval map DIR --ground-truth SEQUENCE [--json]`.

use std::path::PathBuf;

use clap::Args;
use matmap_eval::map_folder::{MapAlignment, MapEvalOptions, evaluate_map_folder};

#[derive(Args, Debug)]
pub struct EvalMapArgs {
    /// Map folder written by `matmap map` (map.ply, objects.json, trajectory.txt).
    pub dir: PathBuf,
    /// Synthetic sequence with ground truth (labels/, instances/, objects.json, groundtruth.txt).
    #[arg(long)]
    pub ground_truth: PathBuf,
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
        ..MapEvalOptions::default()
    };
    let e = evaluate_map_folder(&a.dir, &a.ground_truth, &opts)?;
    if a.json {
        return super::print_json(&e);
    }
    let s = &e.scores;
    println!(
        "map {} against {} ({} ground-truth frames, voxel {} m)",
        a.dir.display(),
        a.ground_truth.display(),
        e.gt_frames_used,
        s.voxel
    );
    println!(
        "trajectory ATE RMSE {:.4} m over {} pairs (alignment used for the map)",
        e.ate_rmse, e.ate_pairs
    );
    println!("| material | #objects | IoU | AP@0.25 | AP@0.5 |");
    println!("|---|---|---|---|---|");
    let f = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{x:.3}"));
    for m in &s.per_material {
        println!("| {} | {} | {:.3} | {} | {} |", m.material, m.gt_objects, m.iou, f(m.ap25), f(m.ap50));
    }
    println!("mean IoU {:.3}, coverage {:.3}", s.mean_iou, s.coverage);
    println!(
        "mAP@0.25 {:.3} / mAP@0.5 {:.3} by material; {:.3} / {:.3} by class",
        s.map25_material, s.map50_material, s.map25_class, s.map50_class
    );
    println!("objects: {} detected, {} in ground truth", s.detected_objects, s.gt_objects);
    Ok(())
}
