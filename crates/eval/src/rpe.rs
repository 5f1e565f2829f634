//! Relative pose error as TUM's `evaluate_rpe.py --fixed_delta` (see the module docs).

use std::collections::HashSet;
use std::fmt;
use std::str::FromStr;

use matmap_data::trajectory::StampedPose;
use nalgebra::Isometry3;
use serde::Serialize;

use super::error::EvalError;
use super::py_random::PyRandom;
use super::stamped::{closest_index, unique_sorted};
use super::stats::ErrorStats;

/// What the pose distance `delta` is measured in (`--delta_unit` of `evaluate_rpe.py`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DeltaUnit {
    /// Seconds between the two timestamps.
    Seconds,
    /// Frames (poses of the estimate).
    Frames,
    /// Metres travelled along the estimate.
    Meters,
    /// Radians turned along the estimate.
    Radians,
    /// Degrees turned along the estimate.
    Degrees,
}

impl FromStr for DeltaUnit {
    type Err = EvalError;
    fn from_str(s: &str) -> Result<Self, EvalError> {
        match s {
            "s" => Ok(DeltaUnit::Seconds),
            "f" => Ok(DeltaUnit::Frames),
            "m" => Ok(DeltaUnit::Meters),
            "rad" => Ok(DeltaUnit::Radians),
            "deg" => Ok(DeltaUnit::Degrees),
            _ => Err(EvalError::Option(format!("unknown delta unit `{s}` (s, f, m, rad, deg)"))),
        }
    }
}

impl fmt::Display for DeltaUnit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            DeltaUnit::Seconds => "s",
            DeltaUnit::Frames => "f",
            DeltaUnit::Meters => "m",
            DeltaUnit::Radians => "rad",
            DeltaUnit::Degrees => "deg",
        })
    }
}

/// Options of `evaluate_rpe.py` (`--fixed_delta`, `--delta`, `--delta_unit`, `--offset`,
/// `--max_pairs`). The default is the benchmark's `--fixed_delta --delta 1 --delta_unit s`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RpeOptions {
    /// Pairs `delta` apart (`--fixed_delta`); `false` compares all pairs of estimated poses.
    pub fixed_delta: bool,
    pub delta: f64,
    pub delta_unit: DeltaUnit,
    /// Added to the estimated timestamps when looking up ground truth (seconds).
    pub offset: f64,
    /// More candidate pairs than this are subsampled as TUM does (Python's `random` seeded with
    /// 0); 0 keeps all.
    pub max_pairs: usize,
}

impl Default for RpeOptions {
    fn default() -> Self {
        RpeOptions {
            fixed_delta: true,
            delta: 1.0,
            delta_unit: DeltaUnit::Seconds,
            offset: 0.0,
            max_pairs: 10_000,
        }
    }
}

/// RPE figures; `translation` in metres, `rotation` in degrees.
#[derive(Debug, Clone, Serialize)]
pub struct RpeResult {
    pub pairs: usize,
    pub translation: ErrorStats,
    pub rotation: ErrorStats,
}

/// `a ⊖ b = a⁻¹ b`, the motion from `a` to `b`.
fn ominus(a: &Isometry3<f64>, b: &Isometry3<f64>) -> Isometry3<f64> {
    a.inverse() * b
}

/// Rotation angle of a pose from the trace of its rotation matrix (Ma et al., "An Invitation to
/// 3-D Vision", p. 27), clipped as TUM does.
fn angle(p: &Isometry3<f64>) -> f64 {
    let tr = p.rotation.to_rotation_matrix().matrix().trace();
    ((tr - 1.0) / 2.0).clamp(-1.0, 1.0).acos()
}

/// Cumulative sums of `f(ominus(P_{k+1}, P_k))` along the trajectory, starting at 0.
fn along(est: &[StampedPose], f: impl Fn(&Isometry3<f64>) -> f64) -> Vec<f64> {
    let mut sum = 0.0;
    let mut out = Vec::with_capacity(est.len());
    out.push(0.0);
    for w in est.windows(2) {
        sum += f(&ominus(&w[1].world_from_camera, &w[0].world_from_camera));
        out.push(sum);
    }
    out
}

/// Index pairs `(i, j)` of estimated poses to compare, as `evaluate_rpe.py` chooses them.
fn select_pairs(index: &[f64], opts: &RpeOptions) -> Result<Vec<(usize, usize)>, EvalError> {
    let n = index.len();
    let mut rng = PyRandom::new(0);
    if !opts.fixed_delta {
        if opts.max_pairs == 0 || (n as f64) < (opts.max_pairs as f64).sqrt() {
            if n.saturating_mul(n) > MAX_ALL_PAIRS {
                return Err(EvalError::Option(format!(
                    "all pairs of {n} poses are {} comparisons; give a max pairs bound (e.g. 10000)",
                    n.saturating_mul(n)
                )));
            }
            return Ok((0..n).flat_map(|i| (0..n).map(move |j| (i, j))).collect());
        }
        return Ok((0..opts.max_pairs)
            .map(|_| {
                let i = rng.randbelow(n);
                (i, rng.randbelow(n))
            })
            .collect());
    }
    let pairs: Vec<(usize, usize)> = (0..n)
        .filter_map(|i| {
            let j = closest_index(index, index[i] + opts.delta);
            // TUM drops a pair whose partner is the last pose (also when i + Δ lies beyond the end).
            (j != n - 1).then_some((i, j))
        })
        .collect();
    if opts.max_pairs != 0 && pairs.len() > opts.max_pairs {
        return Ok(rng.sample(pairs.len(), opts.max_pairs).into_iter().map(|k| pairs[k]).collect());
    }
    Ok(pairs)
}

/// Unbounded all-pairs RPE beyond this many comparisons (about 1.6 GB of pairs) is refused
/// rather than left to exhaust memory.
const MAX_ALL_PAIRS: usize = 100_000_000;

/// Relative pose error of `estimate` against `ground_truth` over pose pairs `delta` apart.
pub fn rpe(
    ground_truth: &[StampedPose],
    estimate: &[StampedPose],
    opts: &RpeOptions,
) -> Result<RpeResult, EvalError> {
    if !(opts.delta.is_finite() && opts.offset.is_finite()) {
        return Err(EvalError::Option(format!(
            "delta and offset must be finite (got {} and {})",
            opts.delta, opts.offset
        )));
    }
    let gt = unique_sorted(ground_truth);
    let est = unique_sorted(estimate);
    if gt.len() < 2 || est.len() < 2 {
        return Err(EvalError::TooFewPairs {
            what: format!(
                "need at least 2 poses in each trajectory (ground truth {}, estimate {})",
                gt.len(),
                est.len()
            ),
        });
    }
    let gt_t: Vec<f64> = gt.iter().map(|p| p.timestamp).collect();
    let est_t: Vec<f64> = est.iter().map(|p| p.timestamp).collect();

    // Overlap check of evaluate_rpe.py: estimated stamps reached by a round trip through the
    // closest ground-truth stamp.
    let reached: HashSet<usize> = est_t
        .iter()
        .map(|&t| closest_index(&est_t, gt_t[closest_index(&gt_t, t + opts.offset)] - opts.offset))
        .collect();
    if reached.len() < 2 {
        return Err(EvalError::TooFewPairs {
            what: "the timestamps of the two trajectories barely overlap: are these the same sequence?"
                .into(),
        });
    }

    let index: Vec<f64> = match opts.delta_unit {
        DeltaUnit::Seconds => est_t.clone(),
        DeltaUnit::Frames => (0..est.len()).map(|i| i as f64).collect(),
        DeltaUnit::Meters => along(&est, |m| m.translation.vector.norm()),
        DeltaUnit::Radians => along(&est, angle),
        DeltaUnit::Degrees => along(&est, |m| angle(m) * (180.0 / std::f64::consts::PI)),
    };
    let pairs = select_pairs(&index, opts)?;
    let mut gt_dt: Vec<f64> = gt_t.windows(2).map(|w| w[1] - w[0]).collect();
    gt_dt.sort_by(f64::total_cmp);
    let m = gt_dt.len() / 2;
    let gt_interval = if gt_dt.len() % 2 == 1 { gt_dt[m] } else { 0.5 * (gt_dt[m - 1] + gt_dt[m]) };
    let max_time_difference = 2.0 * gt_interval;

    let (mut trans, mut rot) = (Vec::new(), Vec::new());
    for (i, j) in pairs {
        let (t0, t1) = (est_t[i] + opts.offset, est_t[j] + opts.offset);
        let (g0, g1) = (closest_index(&gt_t, t0), closest_index(&gt_t, t1));
        if (gt_t[g0] - t0).abs() > max_time_difference || (gt_t[g1] - t1).abs() > max_time_difference {
            continue;
        }
        let error = ominus(
            &ominus(&est[j].world_from_camera, &est[i].world_from_camera),
            &ominus(&gt[g1].world_from_camera, &gt[g0].world_from_camera),
        );
        trans.push(error.translation.vector.norm());
        rot.push(angle(&error));
    }
    if trans.len() < 2 {
        return Err(EvalError::TooFewPairs {
            what: format!(
                "only {} pose pairs have ground truth within {:.4} s (need 2)",
                trans.len(),
                max_time_difference
            ),
        });
    }
    Ok(RpeResult {
        pairs: trans.len(),
        translation: ErrorStats::of(&trans).expect("two pairs"),
        rotation: ErrorStats::of(&rot).expect("two pairs").scaled(180.0 / std::f64::consts::PI),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    fn path(t: f64) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(t, 0.5 * (t * 1.3).sin(), 0.1 * t * t),
            UnitQuaternion::from_euler_angles(0.2 * t, (0.7 * t).sin(), 0.1),
        )
    }

    #[test]
    fn estimate_in_another_frame_has_zero_error() {
        let gt: Vec<StampedPose> =
            (0..1000).map(|i| StampedPose::new(i as f64 * 0.01, path(i as f64 * 0.01))).collect();
        let frame = Isometry3::from_parts(
            Translation3::new(1.0, 2.0, 3.0),
            UnitQuaternion::from_euler_angles(1.0, 0.5, 0.1),
        );
        let est: Vec<StampedPose> = (0..300)
            .map(|i| StampedPose::new(i as f64 * 0.03 + 0.001, frame * path(i as f64 * 0.03)))
            .collect();
        for unit in [DeltaUnit::Seconds, DeltaUnit::Frames, DeltaUnit::Meters, DeltaUnit::Degrees] {
            let delta = if unit == DeltaUnit::Frames { 10.0 } else { 1.0 };
            let r =
                rpe(&gt, &est, &RpeOptions { delta, delta_unit: unit, offset: -0.001, ..Default::default() })
                    .unwrap();
            assert!(r.pairs > 100, "{unit}: {}", r.pairs);
            assert!(r.translation.max < 1e-6 && r.rotation.max < 1e-4, "{unit}: {r:?}");
        }
    }

    #[test]
    fn constant_drift_per_step_is_measured() {
        // Constant orientation, and the estimate drifts 1 cm per second along world x: then
        // E = R⁻¹ T(d_j − d_i) R, whose translation is exactly 1 cm for pairs 1 s apart.
        let r0 = UnitQuaternion::from_euler_angles(0.4, -0.2, 1.0);
        let at = |t: f64, drift: f64| {
            StampedPose::new(
                t,
                Isometry3::from_parts(Translation3::new(t.sin() + drift * t, t * t, 0.5 * t), r0),
            )
        };
        let gt: Vec<StampedPose> = (0..501).map(|i| at(i as f64 * 0.01, 0.0)).collect();
        let est: Vec<StampedPose> = (0..501).map(|i| at(i as f64 * 0.01, 0.01)).collect();
        let r = rpe(&gt, &est, &RpeOptions::default()).unwrap();
        // Pairs from 0 s to 3.99 s (j = the last pose, 5 s, is dropped as TUM does).
        assert_eq!(r.pairs, 400);
        assert!((r.translation.rmse - 0.01).abs() < 1e-9 && (r.translation.std).abs() < 1e-9, "{r:?}");
        assert!(r.rotation.max < 1e-5, "{r:?}");
    }

    #[test]
    fn pairs_without_close_ground_truth_are_dropped() {
        let gt: Vec<StampedPose> =
            (0..200).map(|i| StampedPose::new(i as f64 * 0.01, path(i as f64 * 0.01))).collect();
        // The estimate goes on 10 s past the ground truth: those pairs have no GT.
        let est: Vec<StampedPose> =
            (0..120).map(|i| StampedPose::new(i as f64 * 0.1, path(i as f64 * 0.1))).collect();
        let r = rpe(&gt, &est, &RpeOptions::default()).unwrap();
        // Starts 0.0 … 1.0 s: the end 2.0 s is 0.01 s from the last GT stamp 1.99 (< 2 × 0.01 s).
        assert_eq!(r.pairs, 11);
        let rot = Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_scaled_axis(Vector3::new(0.0, 0.0, 0.3)),
        );
        assert!((angle(&rot) - 0.3).abs() < 1e-12);
        let e = rpe(&gt[..1], &est, &RpeOptions::default()).unwrap_err().to_string();
        assert!(e.contains("at least 2"), "{e}");
        assert!("x".parse::<DeltaUnit>().is_err());
        // All pairs: 120² candidates (i = j included); kept where both ends (0.0 … 2.0 s) have GT.
        let all = RpeOptions { fixed_delta: false, max_pairs: 0, ..Default::default() };
        assert_eq!(rpe(&gt, &est, &all).unwrap().pairs, 21 * 21);
        let sampled = RpeOptions { fixed_delta: false, max_pairs: 1000, ..Default::default() };
        let r = rpe(&gt, &est, &sampled).unwrap();
        assert!(r.pairs > 0 && r.pairs < 1000, "{}", r.pairs);
    }
}
