//! Motion-only bundle adjustment (Mur-Artal & Tardós 2017, §IV-B, Eq. 2): the camera pose that
//! minimises the robust (Huber) reprojection error of its matched map points,
//!
//! `{R, t} = argmin Σ_i ρ(‖x_i − π(R·X_i + t)‖²_Σ)`,
//!
//! with stereo-like observations `x = (u_L, v_L, u_R)` where depth is known and monocular
//! `(u_L, v_L)` elsewhere, `Σ = σ²_level·I`. As ORB-SLAM: four rounds of ten Levenberg–Marquardt
//! iterations; after each round observations with χ² above the 95% threshold (5.991 for 2 DoF,
//! 7.815 for 3 DoF) are set aside as outliers, and the last rounds run without the robust kernel.

use nalgebra::{Isometry3, Matrix3, Matrix6, Point3, SMatrix, Vector3, Vector6};

use super::geometry::{left_update, skew};
use matmap_data::frame::Camera;

pub const CHI2_MONO: f64 = 5.991;
pub const CHI2_STEREO: f64 = 7.815;

/// One observation of a known world point.
#[derive(Debug, Clone, Copy)]
pub struct Observation {
    pub point: Vector3<f64>,
    pub u: f64,
    pub v: f64,
    /// Virtual right coordinate; `None` for a keypoint without depth.
    pub u_right: Option<f64>,
    /// `1/σ²` of the keypoint's pyramid level.
    pub inv_sigma2: f64,
}

/// Residual `π(p_c) − x` (2 or 3 rows, the third 0 when monocular) and its Jacobian with respect
/// to the camera-frame point.
pub fn residual_and_jacobian(
    cam: &Camera,
    bf: f64,
    pc: &Vector3<f64>,
    obs_u: f64,
    obs_v: f64,
    obs_ur: Option<f64>,
) -> (Vector3<f64>, Matrix3<f64>) {
    let (x, y, z) = (pc.x, pc.y, pc.z);
    let iz = 1.0 / z;
    let iz2 = iz * iz;
    let u = cam.fx * x * iz + cam.cx;
    let v = cam.fy * y * iz + cam.cy;
    let mut r = Vector3::new(u - obs_u, v - obs_v, 0.0);
    let mut j =
        Matrix3::new(cam.fx * iz, 0.0, -cam.fx * x * iz2, 0.0, cam.fy * iz, -cam.fy * y * iz2, 0.0, 0.0, 0.0);
    if let Some(ur) = obs_ur {
        r[2] = u - bf * iz - ur;
        j[(2, 0)] = cam.fx * iz;
        j[(2, 2)] = -cam.fx * x * iz2 + bf * iz2;
    }
    (r, j)
}

/// Huber weight for a squared Mahalanobis error `chi2` with threshold `delta` (on the root).
pub fn huber_weight(chi2: f64, delta: f64) -> f64 {
    let e = chi2.sqrt();
    if e <= delta { 1.0 } else { delta / e }
}

/// Result of a pose optimisation.
#[derive(Debug, Clone)]
pub struct PoseResult {
    pub camera_from_world: Isometry3<f64>,
    pub outlier: Vec<bool>,
    pub inliers: usize,
}

fn chi2_threshold(o: &Observation) -> f64 {
    if o.u_right.is_some() { CHI2_STEREO } else { CHI2_MONO }
}

/// Optimises `initial` against `obs`; `outlier` marks observations to start as outliers.
pub fn optimize_pose(cam: &Camera, bf: f64, initial: &Isometry3<f64>, obs: &[Observation]) -> PoseResult {
    let mut pose = *initial;
    let mut outlier = vec![false; obs.len()];
    const ROUNDS: usize = 4;
    const ITERS: usize = 10;
    for round in 0..ROUNDS {
        let robust = round < 2;
        let cost = |pose: &Isometry3<f64>, outlier: &[bool]| -> f64 {
            let mut c = 0.0;
            for (o, &out) in obs.iter().zip(outlier) {
                if out {
                    continue;
                }
                let pc = (pose * Point3::from(o.point)).coords;
                if pc.z <= 1e-6 {
                    c += 1e6;
                    continue;
                }
                let (r, _) = residual_and_jacobian(cam, bf, &pc, o.u, o.v, o.u_right);
                let chi2 = r.norm_squared() * o.inv_sigma2;
                c += if robust { huber_cost(chi2, chi2_threshold(o).sqrt()) } else { chi2 };
            }
            c
        };
        let mut lambda = 1e-3;
        let mut current = cost(&pose, &outlier);
        for _ in 0..ITERS {
            let mut h = Matrix6::<f64>::zeros();
            let mut g = Vector6::<f64>::zeros();
            for (o, &out) in obs.iter().zip(&outlier) {
                if out {
                    continue;
                }
                let pc = (pose * Point3::from(o.point)).coords;
                if pc.z <= 1e-6 {
                    continue;
                }
                let (r, jp) = residual_and_jacobian(cam, bf, &pc, o.u, o.v, o.u_right);
                let chi2 = r.norm_squared() * o.inv_sigma2;
                let w =
                    o.inv_sigma2 * if robust { huber_weight(chi2, chi2_threshold(o).sqrt()) } else { 1.0 };
                let mut dp = SMatrix::<f64, 3, 6>::zeros();
                dp.fixed_view_mut::<3, 3>(0, 0).copy_from(&(-skew(&pc)));
                dp.fixed_view_mut::<3, 3>(0, 3).copy_from(&Matrix3::identity());
                let j = jp * dp;
                h += j.transpose() * j * w;
                g += j.transpose() * r * w;
            }
            let mut accepted = false;
            for _ in 0..5 {
                let mut hd = h;
                for k in 0..6 {
                    hd[(k, k)] += lambda * (1.0 + h[(k, k)]);
                }
                let Some(delta) = hd.cholesky().map(|c| c.solve(&(-g))) else {
                    lambda *= 10.0;
                    continue;
                };
                let cand = left_update(&pose, &delta);
                let c = cost(&cand, &outlier);
                if c <= current {
                    pose = cand;
                    current = c;
                    lambda = (lambda * 0.3).max(1e-7);
                    accepted = true;
                    break;
                }
                lambda *= 10.0;
            }
            if !accepted || g.norm() < 1e-9 {
                break;
            }
        }
        // Re-classify every observation, including earlier outliers (they can come back).
        for (o, out) in obs.iter().zip(outlier.iter_mut()) {
            let pc = (pose * Point3::from(o.point)).coords;
            if pc.z <= 1e-6 {
                *out = true;
                continue;
            }
            let (r, _) = residual_and_jacobian(cam, bf, &pc, o.u, o.v, o.u_right);
            *out = r.norm_squared() * o.inv_sigma2 > chi2_threshold(o);
        }
        if outlier.iter().filter(|&&o| !o).count() < 10 {
            break;
        }
    }
    let inliers = outlier.iter().filter(|&&o| !o).count();
    PoseResult { camera_from_world: pose, outlier, inliers }
}

/// Huber cost of a squared error `chi2`: quadratic inside `delta`, linear outside.
pub fn huber_cost(chi2: f64, delta: f64) -> f64 {
    let e = chi2.sqrt();
    if e <= delta { chi2 } else { 2.0 * delta * e - delta * delta }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam() -> Camera {
        Camera { fx: 525.0, fy: 525.0, cx: 319.5, cy: 239.5, width: 640, height: 480, depth_scale: 5000.0 }
    }

    fn scene(truth: &Isometry3<f64>, n: usize) -> Vec<Observation> {
        let c = cam();
        (0..n)
            .map(|i| {
                let pw = Vector3::new(
                    ((i * 37) % 100) as f64 / 50.0 - 1.0,
                    ((i * 61) % 100) as f64 / 70.0 - 0.7,
                    3.0 + ((i * 17) % 10) as f64 * 0.2,
                );
                let pc = truth * Point3::from(pw);
                let [u, v] = c.project([pc.x, pc.y, pc.z]).unwrap();
                Observation {
                    point: pw,
                    u,
                    v,
                    u_right: (i % 3 != 0).then(|| u - 40.0 / pc.z),
                    inv_sigma2: 1.0,
                }
            })
            .collect()
    }

    #[test]
    fn recovers_pose_and_rejects_outliers() {
        let truth = Isometry3::new(Vector3::new(0.1, -0.05, 0.2), Vector3::new(0.02, 0.05, -0.03));
        let mut obs = scene(&truth, 120);
        for o in obs.iter_mut().take(15) {
            o.u += 40.0; // gross outliers
        }
        let start = Isometry3::identity();
        let res = optimize_pose(&cam(), 40.0, &start, &obs);
        assert!(
            (res.camera_from_world.translation.vector - truth.translation.vector).norm() < 1e-3,
            "{:?}",
            res.camera_from_world
        );
        assert!(res.camera_from_world.rotation.angle_to(&truth.rotation) < 1e-4);
        assert!(res.outlier[..15].iter().all(|&o| o), "all gross outliers flagged");
        assert_eq!(res.inliers, 105);
    }
}
