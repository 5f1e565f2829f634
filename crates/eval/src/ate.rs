//! Absolute trajectory error as TUM's `evaluate_ate.py` (see the module docs for the definition).

use matmap_data::associate::associate;
use matmap_data::trajectory::StampedPose;
use nalgebra::Vector3;
use serde::Serialize;

use super::align::{RigidAlignment, horn_align};
use super::error::EvalError;
use super::stamped::unique_sorted;
use super::stats::ErrorStats;

/// Options of `evaluate_ate.py` (`--offset`, `--max_difference`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AteOptions {
    /// Added to the estimated timestamps before association (seconds).
    pub offset: f64,
    /// Largest accepted time difference of an associated pair (seconds, exclusive).
    pub max_difference: f64,
}

impl Default for AteOptions {
    fn default() -> Self {
        AteOptions { offset: 0.0, max_difference: 0.02 }
    }
}

/// ATE figures plus what the map evaluator reuses: the alignment and the matched stamps.
#[derive(Debug, Clone, Serialize)]
pub struct AteResult {
    /// Number of associated pose pairs.
    pub pairs: usize,
    /// Statistics of the per-pair position errors (metres).
    #[serde(flatten)]
    pub stats: ErrorStats,
    /// Maps estimated positions onto the ground truth.
    #[serde(skip)]
    pub alignment: RigidAlignment,
    /// `(ground-truth stamp, estimated stamp, error in metres)` per pair, sorted by the first.
    #[serde(skip)]
    pub matches: Vec<(f64, f64, f64)>,
}

/// Absolute trajectory error of `estimate` against `ground_truth`.
pub fn ate(
    ground_truth: &[StampedPose],
    estimate: &[StampedPose],
    opts: &AteOptions,
) -> Result<AteResult, EvalError> {
    if !(opts.max_difference > 0.0 && opts.max_difference.is_finite() && opts.offset.is_finite()) {
        return Err(EvalError::Option(format!(
            "max difference must be positive and offset finite (got {} and {})",
            opts.max_difference, opts.offset
        )));
    }
    let gt = unique_sorted(ground_truth);
    let est = unique_sorted(estimate);
    let gt_t: Vec<f64> = gt.iter().map(|p| p.timestamp).collect();
    let est_t: Vec<f64> = est.iter().map(|p| p.timestamp).collect();
    let matches = associate(&gt_t, &est_t, opts.offset, opts.max_difference);
    if matches.len() < 2 {
        return Err(EvalError::TooFewPairs {
            what: format!(
                "only {} ground-truth/estimate stamp pairs closer than {} s (need 2): are these the same sequence?",
                matches.len(),
                opts.max_difference
            ),
        });
    }
    let data: Vec<Vector3<f64>> =
        matches.iter().map(|&(i, _)| gt[i].world_from_camera.translation.vector).collect();
    let model: Vec<Vector3<f64>> =
        matches.iter().map(|&(_, j)| est[j].world_from_camera.translation.vector).collect();
    let alignment = horn_align(&model, &data)
        .ok_or_else(|| EvalError::TooFewPairs { what: "the alignment's SVD did not converge".into() })?;
    let errors: Vec<f64> = model.iter().zip(&data).map(|(p, q)| (alignment.apply(p) - q).norm()).collect();
    let stats = ErrorStats::of(&errors).expect("at least two pairs");
    let matches = matches.iter().zip(&errors).map(|(&(i, j), &e)| (gt_t[i], est_t[j], e)).collect();
    Ok(AteResult { pairs: errors.len(), stats, alignment, matches })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Isometry3, Translation3, UnitQuaternion};

    fn traj(stamps: impl Iterator<Item = f64>, f: impl Fn(f64) -> Isometry3<f64>) -> Vec<StampedPose> {
        stamps.map(|t| StampedPose::new(t, f(t))).collect()
    }

    #[test]
    fn rigidly_moved_estimate_has_zero_error_and_known_alignment() {
        let path = |t: f64| {
            Isometry3::from_parts(
                Translation3::new(t.sin(), (2.0 * t).cos(), 0.3 * t),
                UnitQuaternion::from_euler_angles(0.1 * t, 0.0, 0.2),
            )
        };
        let gt = traj((0..300).map(|i| i as f64 * 0.01), path);
        let frame = Isometry3::from_parts(
            Translation3::new(3.0, -1.0, 2.0),
            UnitQuaternion::from_euler_angles(0.5, 0.2, -1.0),
        );
        // Estimate in another frame, stamps shifted by 5 ms, plus one pose outside the window.
        let mut est = traj((0..100).map(|i| i as f64 * 0.03 + 0.005), |t| frame * path(t - 0.005));
        est.push(StampedPose::new(50.0, Isometry3::identity()));
        let r = ate(&gt, &est, &AteOptions { offset: -0.005, max_difference: 0.001 }).unwrap();
        assert_eq!(r.pairs, 100);
        assert!(r.stats.rmse < 1e-9 && r.stats.max < 1e-9, "{:?}", r.stats);
        let inv = frame.inverse();
        assert!((r.alignment.isometry().translation.vector - inv.translation.vector).norm() < 1e-8);
        // Without the offset nothing associates within 1 ms.
        let e = ate(&gt, &est, &AteOptions { offset: 0.0, max_difference: 0.001 }).unwrap_err().to_string();
        assert!(e.contains("only 0"), "{e}");
    }

    #[test]
    fn alternating_displacement_is_measured() {
        // Every other pose displaced by ±d off the ground-truth plane: no rigid motion can undo
        // that, so the aligned error stays close to d (never above it: identity is a candidate).
        let gt = traj((0..40).map(|i| i as f64 * 0.1), |t| Isometry3::translation(t, (t * 3.0).sin(), 0.0));
        let d = 0.01;
        let est: Vec<StampedPose> = gt
            .iter()
            .enumerate()
            .map(|(k, p)| {
                let s = if k % 2 == 0 { d } else { -d };
                StampedPose::new(p.timestamp, Isometry3::translation(0.0, 0.0, s) * p.world_from_camera)
            })
            .collect();
        let r = ate(&gt, &est, &AteOptions::default()).unwrap();
        assert_eq!(r.pairs, 40);
        assert!(r.stats.rmse <= d + 1e-12 && r.stats.rmse > 0.9 * d, "{:?}", r.stats);
        assert!(r.stats.min <= r.stats.median && r.stats.median <= r.stats.max);
    }
}
