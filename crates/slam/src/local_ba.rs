//! Local bundle adjustment (Mur-Artal et al. 2015, §VI-D; ORB-SLAM2 §IV-B, Eq. 3): the current
//! keyframe, its covisible keyframes and every point they see are optimised together; keyframes
//! that see those points but are not covisible with the current one stay fixed,
//!
//! `{X_i, R_l, t_l} = argmin Σ_k Σ_j ρ(E_kj)`,  `E_kj = ‖x_j − π(R_k X_j + t_k)‖²_Σ`.
//!
//! Levenberg–Marquardt on the normal equations, with the point blocks eliminated by the Schur
//! complement: the reduced camera system `S = H_pp − H_pl H_ll⁻¹ H_lp` is only 6·(free poses)
//! square, and each point is then recovered from its own 3×3 block. As ORB-SLAM: a robust (Huber)
//! stage, removal of χ² outliers, a plain stage, and the outlier observations are erased.

use std::collections::{BTreeSet, HashMap};
use std::sync::atomic::{AtomicBool, Ordering};

use matmap_data::frame::Camera;

use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, Point3, SMatrix, Vector3, Vector6};
use serde::{Deserialize, Serialize};

use super::geometry::{left_update, skew};
use super::map::{KeyframeId, Map, MapPointId};
use super::pose_opt::{CHI2_MONO, CHI2_STEREO, huber_cost, huber_weight, residual_and_jacobian};

/// Local BA settings (`[local_ba]` in `configs/slam.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LocalBaConfig {
    /// Iterations of the robust stage (ORB-SLAM: 5) and of the stage after outlier removal (10).
    pub iterations_robust: usize,
    pub iterations_refine: usize,
}

struct Obs {
    kf: usize,
    pt: usize,
    u: f64,
    v: f64,
    ur: Option<f64>,
    info: f64,
    chi2_th: f64,
    active: bool,
}

/// Outcome of one local BA.
#[derive(Debug, Clone, Default)]
pub struct LocalBaReport {
    pub keyframes: usize,
    pub fixed_keyframes: usize,
    pub points: usize,
    pub observations: usize,
    pub erased_observations: usize,
    pub initial_cost: f64,
    pub final_cost: f64,
    /// Stopped early because a new keyframe arrived.
    pub aborted: bool,
}

/// Runs local BA around keyframe `current` and writes the result back into `map`.
pub fn local_bundle_adjustment(map: &mut Map, current: KeyframeId, cfg: &LocalBaConfig) -> LocalBaReport {
    match LocalBa::build(map, current) {
        Some(mut ba) => {
            ba.solve(cfg, None);
            ba.write_back(map)
        }
        None => LocalBaReport::default(),
    }
}

/// One local BA problem, copied out of the map so that it can be solved without holding the map
/// (the local-mapping thread builds it under a read lock, solves it unlocked while tracking goes
/// on, and writes it back under a short write lock).
pub struct LocalBa {
    /// Free keyframes first (`n_free`), then the fixed ones.
    kf_ids: Vec<KeyframeId>,
    n_free: usize,
    pt_ids: Vec<MapPointId>,
    poses: Vec<Isometry3<f64>>,
    pos: Vec<Vector3<f64>>,
    obs: Vec<Obs>,
    cam: Camera,
    bf: f64,
    report: LocalBaReport,
}

impl LocalBa {
    /// The problem around keyframe `current`; `None` when there is nothing to optimise.
    pub fn build(map: &Map, current: KeyframeId) -> Option<LocalBa> {
        // Local keyframes: current plus its covisible ones. Keyframe 0 anchors the gauge.
        let mut local: BTreeSet<KeyframeId> = map.keyframes[current].covisible.keys().copied().collect();
        local.insert(current);
        local.retain(|&k| !map.keyframes[k].bad);
        let mut points: BTreeSet<MapPointId> = BTreeSet::new();
        for &k in &local {
            for &m in map.keyframes[k].map_points.iter().flatten() {
                if !map.points[m].bad {
                    points.insert(m);
                }
            }
        }
        let mut fixed: BTreeSet<KeyframeId> = BTreeSet::new();
        for &m in &points {
            for &k in map.points[m].observations.keys() {
                if !local.contains(&k) && !map.keyframes[k].bad {
                    fixed.insert(k);
                }
            }
        }
        if local.contains(&0) {
            local.remove(&0);
            fixed.insert(0);
        }
        if local.is_empty() || points.is_empty() {
            return None;
        }
        // Index the variables: free poses 0..n_free, then fixed poses.
        let kf_ids: Vec<KeyframeId> = local.iter().chain(fixed.iter()).copied().collect();
        let n_free = local.len();
        let kf_index: HashMap<KeyframeId, usize> = kf_ids.iter().enumerate().map(|(i, &k)| (k, i)).collect();
        let pt_ids: Vec<MapPointId> = points.iter().copied().collect();
        let poses: Vec<Isometry3<f64>> = kf_ids.iter().map(|&k| map.keyframes[k].camera_from_world).collect();
        let pos: Vec<Vector3<f64>> = pt_ids.iter().map(|&m| map.points[m].position).collect();
        let mut obs = Vec::new();
        for (pi, &m) in pt_ids.iter().enumerate() {
            for (&k, &idx) in &map.points[m].observations {
                let Some(&ki) = kf_index.get(&k) else { continue };
                let kf = &map.keyframes[k];
                let kp = &kf.keypoints[idx];
                let ur = (kf.u_right[idx] >= 0.0).then_some(kf.u_right[idx] as f64);
                obs.push(Obs {
                    kf: ki,
                    pt: pi,
                    u: kp.x as f64,
                    v: kp.y as f64,
                    ur,
                    info: 1.0 / map.pyramid.sigma2[kp.level] as f64,
                    chi2_th: if ur.is_some() { CHI2_STEREO } else { CHI2_MONO },
                    active: true,
                });
            }
        }
        let report = LocalBaReport {
            keyframes: n_free,
            fixed_keyframes: fixed.len(),
            points: pt_ids.len(),
            observations: obs.len(),
            ..Default::default()
        };
        let cam = map.keyframes[current].camera;
        let bf = map.keyframes[current].bf;
        Some(LocalBa { kf_ids, n_free, pt_ids, poses, pos, obs, cam, bf, report })
    }

    fn chi2(&self, o: &Obs, poses: &[Isometry3<f64>], pos: &[Vector3<f64>]) -> Option<f64> {
        let pc = (poses[o.kf] * Point3::from(pos[o.pt])).coords;
        if pc.z <= 1e-6 {
            return None;
        }
        let (r, _) = residual_and_jacobian(&self.cam, self.bf, &pc, o.u, o.v, o.ur);
        Some(r.norm_squared() * o.info)
    }

    fn total_cost(&self, robust: bool, poses: &[Isometry3<f64>], pos: &[Vector3<f64>]) -> f64 {
        self.obs
            .iter()
            .filter(|o| o.active)
            .map(|o| match self.chi2(o, poses, pos) {
                Some(c) if robust => huber_cost(c, o.chi2_th.sqrt()),
                Some(c) => c,
                None => 1e6,
            })
            .sum()
    }

    /// Levenberg–Marquardt, robust stage then plain stage. Every accepted step lowers the cost,
    /// so stopping early (when `abort` is raised: a new keyframe is waiting, as ORB-SLAM's
    /// `mbAbortBA`) still leaves a better estimate than the start. Returns false when aborted.
    pub fn solve(&mut self, cfg: &LocalBaConfig, abort: Option<&AtomicBool>) -> bool {
        let aborted = || abort.is_some_and(|a| a.load(Ordering::Relaxed));
        self.report.initial_cost = self.total_cost(true, &self.poses, &self.pos);
        for (stage, iters) in [(true, cfg.iterations_robust), (false, cfg.iterations_refine)] {
            if !stage {
                for k in 0..self.obs.len() {
                    let o = &self.obs[k];
                    let active = matches!(self.chi2(o, &self.poses, &self.pos), Some(c) if c <= o.chi2_th);
                    self.obs[k].active = active;
                }
            }
            let mut lambda = 1e-4;
            let mut cost = self.total_cost(stage, &self.poses, &self.pos);
            for _ in 0..iters {
                if aborted() {
                    self.report.final_cost = cost;
                    self.report.aborted = true;
                    return false;
                }
                let Some((dp, dl)) = solve_step(
                    &self.obs,
                    &self.poses,
                    &self.pos,
                    self.n_free,
                    lambda,
                    stage,
                    &self.cam,
                    self.bf,
                ) else {
                    lambda *= 10.0;
                    continue;
                };
                let new_poses: Vec<Isometry3<f64>> = self
                    .poses
                    .iter()
                    .enumerate()
                    .map(|(i, p)| if i < self.n_free { left_update(p, &dp[i]) } else { *p })
                    .collect();
                let new_pos: Vec<Vector3<f64>> = self.pos.iter().zip(&dl).map(|(p, d)| p + d).collect();
                let c = self.total_cost(stage, &new_poses, &new_pos);
                if c < cost {
                    let gain = (cost - c) / cost.max(1e-12);
                    self.poses = new_poses;
                    self.pos = new_pos;
                    cost = c;
                    lambda = (lambda * 0.2).max(1e-9);
                    if gain < 1e-6 {
                        break;
                    }
                } else {
                    lambda *= 10.0;
                    if lambda > 1e6 {
                        break;
                    }
                }
            }
            self.report.final_cost = cost;
        }
        true
    }

    /// Writes poses and points back, then erases the observations that are still outliers.
    /// Keyframes and points erased meanwhile are skipped (the map may have moved on while the
    /// problem was solved off the lock).
    pub fn write_back(self, map: &mut Map) -> LocalBaReport {
        let mut report = self.report.clone();
        for (i, &k) in self.kf_ids.iter().enumerate().take(self.n_free) {
            if !map.keyframes[k].bad {
                map.keyframes[k].camera_from_world = self.poses[i];
            }
        }
        for (i, &m) in self.pt_ids.iter().enumerate() {
            if !map.points[m].bad {
                map.points[m].position = self.pos[i];
            }
        }
        for o in &self.obs {
            let bad = !matches!(self.chi2(o, &self.poses, &self.pos), Some(c) if c <= o.chi2_th);
            if bad && !map.points[self.pt_ids[o.pt]].bad {
                map.erase_observation(self.pt_ids[o.pt], self.kf_ids[o.kf]);
                report.erased_observations += 1;
            }
        }
        for &m in &self.pt_ids {
            if !map.points[m].bad {
                map.update_normal_and_depth(m);
            }
        }
        report
    }
}

type PoseBlock = SMatrix<f64, 6, 3>;
/// Increments of the free poses and of the points.
type Step = (Vec<Vector6<f64>>, Vec<Vector3<f64>>);

/// One damped Gauss–Newton step via the Schur complement on the pose blocks.
#[allow(clippy::too_many_arguments)]
fn solve_step(
    obs: &[Obs],
    poses: &[Isometry3<f64>],
    pos: &[Vector3<f64>],
    n_free: usize,
    lambda: f64,
    robust: bool,
    cam: &Camera,
    bf: f64,
) -> Option<Step> {
    let np = pos.len();
    let mut hpp = vec![SMatrix::<f64, 6, 6>::zeros(); n_free];
    let mut gp = vec![Vector6::<f64>::zeros(); n_free];
    let mut hll = vec![Matrix3::<f64>::zeros(); np];
    let mut gl = vec![Vector3::<f64>::zeros(); np];
    // Per point: (free pose index, H_pl block).
    let mut hpl: Vec<Vec<(usize, PoseBlock)>> = vec![Vec::new(); np];
    for o in obs.iter().filter(|o| o.active) {
        let pose = &poses[o.kf];
        let pc = (pose * Point3::from(pos[o.pt])).coords;
        if pc.z <= 1e-6 {
            continue;
        }
        let (r, jp) = residual_and_jacobian(cam, bf, &pc, o.u, o.v, o.ur);
        let chi2 = r.norm_squared() * o.info;
        let w = o.info * if robust { huber_weight(chi2, o.chi2_th.sqrt()) } else { 1.0 };
        let jl = jp * pose.rotation.to_rotation_matrix().matrix();
        hll[o.pt] += jl.transpose() * jl * w;
        gl[o.pt] += jl.transpose() * r * w;
        if o.kf < n_free {
            let mut dp = SMatrix::<f64, 3, 6>::zeros();
            dp.fixed_view_mut::<3, 3>(0, 0).copy_from(&(-skew(&pc)));
            dp.fixed_view_mut::<3, 3>(0, 3).copy_from(&Matrix3::identity());
            let jc = jp * dp;
            hpp[o.kf] += jc.transpose() * jc * w;
            gp[o.kf] += jc.transpose() * r * w;
            hpl[o.pt].push((o.kf, jc.transpose() * jl * w));
        }
    }
    let n = 6 * n_free;
    let mut s = DMatrix::<f64>::zeros(n, n);
    let mut b = DVector::<f64>::zeros(n);
    for k in 0..n_free {
        let mut h = hpp[k];
        for d in 0..6 {
            h[(d, d)] += lambda * (1.0 + h[(d, d)]);
        }
        s.view_mut((6 * k, 6 * k), (6, 6)).copy_from(&h);
        b.rows_mut(6 * k, 6).copy_from(&(-gp[k]));
    }
    let mut hll_inv = vec![Matrix3::<f64>::zeros(); np];
    for j in 0..np {
        let mut h = hll[j];
        for d in 0..3 {
            h[(d, d)] += lambda * (1.0 + h[(d, d)]);
        }
        // A point without active observations has a zero block: leave it where it is.
        let inv =
            if h.norm() > 0.0 { h.try_inverse().unwrap_or_else(Matrix3::zeros) } else { Matrix3::zeros() };
        hll_inv[j] = inv;
        let blocks = &hpl[j];
        for (a, wa) in blocks {
            let t = wa * inv; // 6×3
            let ba = -(t * (-gl[j]));
            let mut rows = b.rows_mut(6 * a, 6);
            rows += ba;
            for (c, wc) in blocks {
                let blk = t * wc.transpose();
                let mut v = s.view_mut((6 * a, 6 * c), (6, 6));
                v -= blk;
            }
        }
    }
    let dp_all = if n > 0 { s.cholesky()?.solve(&b) } else { DVector::zeros(0) };
    let dp: Vec<Vector6<f64>> =
        (0..n_free).map(|k| Vector6::from_iterator(dp_all.rows(6 * k, 6).iter().copied())).collect();
    let dl: Vec<Vector3<f64>> = (0..np)
        .map(|j| {
            let mut rhs = -gl[j];
            for (a, w) in &hpl[j] {
                rhs -= w.transpose() * dp[*a];
            }
            hll_inv[j] * rhs
        })
        .collect();
    Some((dp, dl))
}
