//! `matmap eval ate|rpe|map|classify`: trajectory metrics with the numbers of TUM's
//! `evaluate_ate.py` and `evaluate_rpe.py --fixed_delta`, map scores (both in `matmap_eval`), and
//! the accuracy of a material checkpoint (`matmap_train::evaluate`).

use std::path::{Path, PathBuf};

use clap::{Args, Subcommand};
use matmap_data::rosbag::poses::{PoseSource, read_bag_poses};
use matmap_data::trajectory::read_trajectory;
use matmap_eval::{AteOptions, DeltaUnit, ErrorStats, RpeOptions, ate, rpe};

#[derive(Subcommand, Debug)]
pub enum EvalCommand {
    /// Absolute trajectory error: associate stamps, align the estimate to the ground truth
    /// (Horn, rotation + translation, no scale), statistics of the position errors in metres.
    Ate(AteArgs),
    /// Relative pose error over pose pairs `--delta` apart (TUM's `--fixed_delta`, or all pairs
    /// with `--all-pairs`): translational (m) and rotational (degrees) error statistics.
    Rpe(RpeArgs),
    /// Semantic map against a synthetic sequence's ground truth: per-material voxel IoU, mean IoU,
    /// coverage, and object AP/mAP at 3D IoU 0.25 and 0.5 (the paper's Tables III and IV).
    Map(super::eval_map::EvalMapArgs),
    /// Score a material-classifier checkpoint on a dataset: accuracy, per-class accuracy,
    /// macro F1 and the confusion matrix.
    Classify(ClassifyArgs),
    /// Score a detector checkpoint on a YOLO-layout split: mAP@0.5, mAP@0.5:0.95 and AP per
    /// class, with the NMS thresholds of YOLOv5's mAP convention.
    Detect(DetectArgs),
}

#[derive(Args, Debug)]
pub struct DetectArgs {
    /// Detector checkpoint folder, or a training run folder (its best/).
    #[arg(long)]
    pub checkpoint: PathBuf,
    /// YOLO-layout dataset folder (classes.txt, images/<split>, labels/<split>).
    #[arg(long)]
    pub data: PathBuf,
    /// The split to score.
    #[arg(long, default_value = "val")]
    pub split: String,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct ClassifyArgs {
    /// Checkpoint folder (model.bpk + model.json written by matmap train).
    #[arg(long)]
    pub checkpoint: PathBuf,
    /// Dataset folder; every sample is scored.
    #[arg(long)]
    pub data: PathBuf,
    /// Dataset format (washington, minc, fmd); default: the one the checkpoint was trained on.
    #[arg(long)]
    pub format: Option<String>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Where the ground truth of `eval ate` / `eval rpe` is: a TUM file, or a bag with a pose
/// topic or TF chain.
#[derive(Args, Debug)]
pub struct GroundTruthArgs {
    /// GT is a bag (ROS 1 or ROS 2): read its geometry_msgs PoseStamped topic.
    #[arg(long, value_name = "TOPIC", conflicts_with = "gt_tf")]
    pub gt_topic: Option<String>,
    /// GT is a bag: read the /tf and /tf_static chain PARENT:CHILD.
    #[arg(long, value_name = "PARENT:CHILD", value_parser = PoseSource::tf)]
    pub gt_tf: Option<PoseSource>,
}

impl GroundTruthArgs {
    fn read(&self, gt: &Path) -> anyhow::Result<Vec<matmap_data::trajectory::StampedPose>> {
        match self.gt_topic.clone().map(PoseSource::Topic).or_else(|| self.gt_tf.clone()) {
            Some(src) => Ok(read_bag_poses(gt, &src)?),
            None => Ok(read_trajectory(gt)?),
        }
    }
}

#[derive(Args, Debug)]
pub struct AteArgs {
    /// Ground-truth trajectory (TUM format: timestamp tx ty tz qx qy qz qw), or a bag with
    /// --gt-topic / --gt-tf.
    pub gt: PathBuf,
    #[command(flatten)]
    pub source: GroundTruthArgs,
    /// Estimated trajectory (TUM format).
    pub est: PathBuf,
    /// Print one JSON object {pairs, rmse, mean, median, std, min, max} instead of text.
    #[arg(long)]
    pub json: bool,
    /// Time offset added to the estimate's stamps (seconds).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub offset: f64,
    /// Largest time difference of an associated pair (seconds).
    #[arg(long, default_value_t = 0.02)]
    pub max_difference: f64,
}

#[derive(Args, Debug)]
pub struct RpeArgs {
    /// Ground-truth trajectory (TUM format), or a bag with --gt-topic / --gt-tf.
    pub gt: PathBuf,
    #[command(flatten)]
    pub source: GroundTruthArgs,
    /// Estimated trajectory (TUM format).
    pub est: PathBuf,
    /// Print one JSON object {pairs, translation: {...}, rotation: {...}} instead of text.
    #[arg(long)]
    pub json: bool,
    /// Distance between the two poses of a pair, in `--delta-unit`.
    #[arg(long, default_value_t = 1.0)]
    pub delta: f64,
    /// Unit of `--delta`: s (seconds), f (frames), m (metres travelled), rad or deg (turned).
    #[arg(long, default_value = "s")]
    pub delta_unit: String,
    /// Time offset added to the estimate's stamps (seconds).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub offset: f64,
    /// Subsample more pairs than this as TUM does (same random subset); 0 keeps all.
    #[arg(long, default_value_t = 10_000)]
    pub max_pairs: usize,
    /// Compare all pairs of estimated poses instead of pairs `--delta` apart (TUM's RPE
    /// without `--fixed_delta`).
    #[arg(long)]
    pub all_pairs: bool,
}

pub fn run(cmd: EvalCommand, backend: matmap_model::BackendKind) -> anyhow::Result<()> {
    match cmd {
        EvalCommand::Map(a) => super::eval_map::run(a),
        EvalCommand::Classify(a) => {
            let r = matmap_train::evaluate::eval_classify(
                &a.checkpoint,
                &a.data,
                a.format.as_deref(),
                &backend.device()?,
            )?;
            if a.json {
                return super::print_json(&r);
            }
            println!(
                "{} on {} ({}): {} samples",
                a.checkpoint.display(),
                a.data.display(),
                r.format,
                r.samples
            );
            println!("  accuracy  {:.2} %", 100.0 * r.accuracy);
            println!("  macro F1  {:.4}", r.macro_f1);
            for (class, acc) in &r.per_class {
                println!("  {class:<10} {:.2} %", 100.0 * acc);
            }
            Ok(())
        }
        EvalCommand::Detect(a) => {
            let r = matmap_train::detector::evaluate::eval_detect(
                &a.checkpoint,
                &a.data,
                &a.split,
                &backend.device()?,
            )?;
            if a.json {
                return super::print_json(&r);
            }
            println!("{} on {} ({}): {} images", a.checkpoint.display(), a.data.display(), r.split, r.images);
            println!("  mAP@0.5       {:.4}", r.map50);
            println!("  mAP@0.5:0.95  {:.4}", r.map50_95);
            for c in r.metrics.per_class.iter().filter(|c| c.ground_truth > 0) {
                println!("  {:<12} AP@0.5 {:.4}  ({} boxes)", c.class, c.ap50.unwrap_or(0.0), c.ground_truth);
            }
            Ok(())
        }
        EvalCommand::Ate(a) => {
            let (gt, est) = (a.source.read(&a.gt)?, read_trajectory(&a.est)?);
            let opts = AteOptions { offset: a.offset, max_difference: a.max_difference };
            let r = ate(&gt, &est, &opts).map_err(|e| e.with_files(&a.gt, &a.est))?;
            if a.json {
                return super::print_json(&r);
            }
            println!("ATE of {} against {}", a.est.display(), a.gt.display());
            println!(
                "  (TUM evaluate_ate.py: Horn alignment without scale, max difference {} s)",
                a.max_difference
            );
            println!("  pairs   {}", r.pairs);
            print_stats(&r.stats, "m");
            Ok(())
        }
        EvalCommand::Rpe(a) => {
            let (gt, est) = (a.source.read(&a.gt)?, read_trajectory(&a.est)?);
            let delta_unit: DeltaUnit = a.delta_unit.parse()?;
            let opts = RpeOptions {
                fixed_delta: !a.all_pairs,
                delta: a.delta,
                delta_unit,
                offset: a.offset,
                max_pairs: a.max_pairs,
            };
            let r = rpe(&gt, &est, &opts).map_err(|e| e.with_files(&a.gt, &a.est))?;
            if a.json {
                return super::print_json(&r);
            }
            println!("RPE of {} against {}", a.est.display(), a.gt.display());
            if a.all_pairs {
                println!("  (TUM evaluate_rpe.py, all pairs, --max_pairs {})", a.max_pairs);
            } else {
                println!(
                    "  (TUM evaluate_rpe.py --fixed_delta --delta {} --delta_unit {delta_unit} --max_pairs {})",
                    a.delta, a.max_pairs
                );
            }
            println!("  pairs   {}", r.pairs);
            println!("  translation:");
            print_stats(&r.translation, "m");
            println!("  rotation:");
            print_stats(&r.rotation, "deg");
            Ok(())
        }
    }
}

fn print_stats(s: &ErrorStats, unit: &str) {
    for (name, v) in [
        ("rmse", s.rmse),
        ("mean", s.mean),
        ("median", s.median),
        ("std", s.std),
        ("min", s.min),
        ("max", s.max),
    ] {
        println!("  {name:<7} {v:.6} {unit}");
    }
}
