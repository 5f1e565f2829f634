//! Evaluation against ground truth: trajectories (below) and semantic maps ([`map`]).
//!
//! Trajectory evaluation with the numbers of TUM RGB-D's own tools (`evaluate_ate.py`,
//! `evaluate_rpe.py`, Sturm et al., IROS 2012), re-implemented from their published description
//! so that `matmap eval ate|rpe` and the map evaluator agree with the benchmark to ~1e-6.
//!
//! # Metrics
//!
//! Both inputs are TUM trajectories (`timestamp tx ty tz qx qy qz qw`, camera-to-world). As in
//! the Python scripts, which keep poses in a `dict` keyed by timestamp, a repeated timestamp
//! keeps its last pose (the real fr2_desk ground truth has one). Lines with NaN or an all-zero
//! quaternion are skipped for both metrics (`evaluate_rpe.py` does so; `evaluate_ate.py` would
//! still use such a line's position).
//!
//! **ATE** ([`ate`]): absolute trajectory error.
//! 1. Associate ground-truth and estimated stamps as `associate.py`: every pair with
//!    `|t_gt − (t_est + offset)| < max_difference` (default 0.02 s) is a candidate, candidates are
//!    accepted greedily by increasing difference, each stamp at most once.
//! 2. Align the estimated positions `p_i` to the ground-truth positions `q_i` with Horn's closed
//!    form, rotation and translation only (no scale): with centred points `p'_i, q'_i`,
//!    `W = Σ p'_i q'_iᵀ`, `Wᵀ = U D Vᵀ` (SVD), `S = diag(1, 1, ±1)` making `det(U S Vᵀ) = +1`,
//!    `R = U S Vᵀ`, `t = q̄ − R p̄`.
//! 3. `e_i = ‖R p_i + t − q_i‖`; ATE = RMSE = `sqrt(Σ e_i² / N)`; also mean, median, population
//!    standard deviation, min and max of `e_i`. Only positions enter; orientations are ignored.
//!
//! **RPE** ([`rpe`]): relative pose error, `evaluate_rpe.py` semantics (by default
//! `--fixed_delta --delta 1 --delta_unit s`).
//! 1. Sort both trajectories by time. For each estimated pose `i`, `j` is the pose whose index
//!    value is closest to `index_i + Δ`, where the index is the timestamp (`s`), the frame number
//!    (`f`), the travelled distance (`m`) or the accumulated rotation angle (`rad`, `deg`). The pair
//!    is dropped when `j` is the last pose.
//! 2. Each of `t_est_i + offset` and `t_est_j + offset` is matched to the closest ground-truth
//!    stamp; the pair is dropped when either is further than twice the median ground-truth
//!    sampling interval.
//! 3. With `a ⊖ b = a⁻¹ b` on 4×4 poses (`P` estimate, `Q` ground truth), in TUM's argument
//!    order `E = (P_j ⊖ P_i) ⊖ (Q_j ⊖ Q_i)`. Translational error `‖trans(E)‖` (metres),
//!    rotational error `arccos(clip((tr(R_E) − 1) / 2, −1, 1))`, reported in degrees.
//!    When more than `max_pairs` (10,000) pairs remain after step 1, TUM keeps a random subset
//!    (`random.seed(0); random.sample(pairs, max_pairs)`); matmap reproduces Python's generator
//!    so it keeps the same subset. Without `fixed_delta` all ordered pairs `(i, j)` are used, or
//!    `max_pairs` pairs drawn with `random.randint` when there are more than `max_pairs`.
//! 4. RMSE, mean, median, std, min, max of both, and the number of pairs. The TUM benchmark's
//!    "RPE [m/s]" is the translational RMSE with `Δ = 1 s`.
//!
//! TUM's `--scale` (scaling the estimate, default 1) is not offered.

mod align;
mod ate;
mod error;
pub mod ground_truth;
pub mod map;
pub mod map_folder;
pub mod plot;
mod py_random;
mod rpe;
mod stamped;
mod stats;

pub use align::{RigidAlignment, horn_align};
pub use ate::{AteOptions, AteResult, ate};
pub use error::EvalError;
pub use rpe::{DeltaUnit, RpeOptions, RpeResult, rpe};
pub use stats::ErrorStats;
