//! Pose-graph optimisation on SE(3) (Mur-Artal et al. 2015, §VII-D; RGB-D has no scale drift, so
//! SE(3) takes the place of Sim(3)). Each edge `(i, j, Δ_ij)` holds a measured relative pose
//! `Δ_ij ≈ T_i T_j⁻¹`; the residual is `e_ij = log(Δ_ij T_j T_i⁻¹)` as (rotation vector,
//! translation), with identity information as ORB-SLAM's essential-graph edges. Gauss–Newton
//! with Levenberg–Marquardt damping on left increments, numerical Jacobians (6×12 per edge,
//! central differences; a graph has tens to hundreds of keyframes, so the dense normal equations
//! are small).

use nalgebra::{DMatrix, DVector, Isometry3, Vector6};

use super::geometry::left_update;

#[derive(Debug, Clone, Copy)]
pub struct PoseEdge {
    pub i: usize,
    pub j: usize,
    pub measurement: Isometry3<f64>,
}

fn residual(e: &PoseEdge, ti: &Isometry3<f64>, tj: &Isometry3<f64>) -> Vector6<f64> {
    let err = e.measurement * tj * ti.inverse();
    let r = err.rotation.scaled_axis();
    let t = err.translation.vector;
    Vector6::new(r.x, r.y, r.z, t.x, t.y, t.z)
}

fn total_cost(edges: &[PoseEdge], poses: &[Isometry3<f64>]) -> f64 {
    edges.iter().map(|e| residual(e, &poses[e.i], &poses[e.j]).norm_squared()).sum()
}

/// What an optimisation did.
#[derive(Debug, Clone, Copy, Default)]
pub struct PoseGraphReport {
    pub initial_cost: f64,
    pub final_cost: f64,
    pub iterations: usize,
}

/// Optimises `poses` (world → camera) in place; `fixed[k]` poses do not move.
pub fn optimize_pose_graph(
    poses: &mut [Isometry3<f64>],
    fixed: &[bool],
    edges: &[PoseEdge],
    iterations: usize,
) -> PoseGraphReport {
    let n = poses.len();
    // Variable index of each free pose.
    let mut var = vec![usize::MAX; n];
    let mut n_free = 0;
    for k in 0..n {
        if !fixed[k] {
            var[k] = n_free;
            n_free += 1;
        }
    }
    let mut report = PoseGraphReport { initial_cost: total_cost(edges, poses), ..Default::default() };
    report.final_cost = report.initial_cost;
    if n_free == 0 || edges.is_empty() {
        return report;
    }
    let mut lambda = 1e-4;
    let h_step = 1e-6;
    let mut cost = report.initial_cost;
    for it in 0..iterations {
        report.iterations = it + 1;
        let mut h = DMatrix::<f64>::zeros(6 * n_free, 6 * n_free);
        let mut g = DVector::<f64>::zeros(6 * n_free);
        for e in edges {
            let r0 = residual(e, &poses[e.i], &poses[e.j]);
            let mut jac: [Option<nalgebra::Matrix6<f64>>; 2] = [None, None];
            for (side, &k) in [e.i, e.j].iter().enumerate() {
                if fixed[k] {
                    continue;
                }
                let mut jm = nalgebra::Matrix6::zeros();
                for c in 0..6 {
                    let mut d = Vector6::zeros();
                    d[c] = h_step;
                    let (mut pp, mut pm) = (poses[e.i], poses[e.i]);
                    let (mut qp, mut qm) = (poses[e.j], poses[e.j]);
                    if side == 0 {
                        pp = left_update(&poses[e.i], &d);
                        pm = left_update(&poses[e.i], &-d);
                    } else {
                        qp = left_update(&poses[e.j], &d);
                        qm = left_update(&poses[e.j], &-d);
                    }
                    let col = (residual(e, &pp, &qp) - residual(e, &pm, &qm)) / (2.0 * h_step);
                    jm.set_column(c, &col);
                }
                jac[side] = Some(jm);
            }
            for (a, &ka) in [e.i, e.j].iter().enumerate() {
                let Some(ja) = jac[a] else { continue };
                let va = var[ka];
                let ga = ja.transpose() * r0;
                for r in 0..6 {
                    g[6 * va + r] += ga[r];
                }
                for (b, &kb) in [e.i, e.j].iter().enumerate() {
                    let Some(jb) = jac[b] else { continue };
                    let vb = var[kb];
                    let blk = ja.transpose() * jb;
                    let mut view = h.view_mut((6 * va, 6 * vb), (6, 6));
                    view += blk;
                }
            }
        }
        let mut improved = false;
        for _ in 0..10 {
            let mut hd = h.clone();
            for d in 0..6 * n_free {
                hd[(d, d)] += lambda * (1.0 + h[(d, d)]);
            }
            let Some(chol) = hd.cholesky() else {
                lambda *= 10.0;
                continue;
            };
            let step = chol.solve(&(-&g));
            let trial: Vec<Isometry3<f64>> = (0..n)
                .map(|k| {
                    if fixed[k] {
                        poses[k]
                    } else {
                        let v = var[k];
                        left_update(&poses[k], &Vector6::from_fn(|r, _| step[6 * v + r]))
                    }
                })
                .collect();
            let c = total_cost(edges, &trial);
            if c < cost {
                poses.copy_from_slice(&trial);
                let converged = cost - c < 1e-12 * cost.max(1e-30);
                cost = c;
                lambda = (lambda / 10.0).max(1e-12);
                improved = !converged;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    report.final_cost = cost;
    report
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    /// A ring of poses with exact odometry except a drifted loop edge: optimisation spreads the
    /// loop error and brings the last pose back towards where the loop says it is.
    #[test]
    fn loop_edge_corrects_accumulated_drift() {
        let n = 12;
        let truth: Vec<Isometry3<f64>> = (0..n)
            .map(|k| {
                let a = k as f64 / n as f64 * std::f64::consts::TAU;
                Isometry3::new(Vector3::new(a.cos(), 0.0, a.sin()), Vector3::new(0.0, a, 0.0)).inverse()
            })
            .collect();
        // Odometry with a small systematic bias, chained from pose 0.
        let bias = Isometry3::new(Vector3::new(0.01, 0.0, 0.005), Vector3::new(0.0, 0.004, 0.0));
        let mut est = vec![truth[0]];
        let mut edges = Vec::new();
        for k in 1..n {
            let m = truth[k] * truth[k - 1].inverse();
            edges.push(PoseEdge { i: k, j: k - 1, measurement: m });
            est.push(bias * m * est[k - 1]);
        }
        // The loop edge measures the true relation between the last and the first pose.
        edges.push(PoseEdge { i: n - 1, j: 0, measurement: truth[n - 1] * truth[0].inverse() });
        let err = |p: &[Isometry3<f64>]| {
            (0..n)
                .map(|k| (p[k].inverse().translation.vector - truth[k].inverse().translation.vector).norm())
                .fold(0.0, f64::max)
        };
        let before = err(&est);
        let mut fixed = vec![false; n];
        fixed[0] = true;
        let rep = optimize_pose_graph(&mut est, &fixed, &edges, 20);
        let after = err(&est);
        assert!(rep.final_cost < 1e-3 * rep.initial_cost, "{rep:?}");
        assert!(after < 1e-4 && before > 0.05, "max error {before} → {after}");
        assert_eq!(est[0], truth[0]);
    }
}
