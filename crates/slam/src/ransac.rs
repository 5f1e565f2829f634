//! Pose from 3D–3D correspondences with RANSAC: with depth, every matched keypoint gives a point
//! in the camera frame, so three matches fix the pose in closed form ([`align_rigid`], Horn
//! 1987). Hypotheses are scored by the stereo reprojection χ² test of the pose optimiser, and the
//! best one is refined by [`optimize_pose`] on its inliers. Used for relocalisation (ORB-SLAM uses
//! EPnP in the same RANSAC scheme, Mur-Artal et al. 2015 §V-C).

use matmap_data::frame::Camera;
use nalgebra::{Isometry3, Point3, Vector3};

use super::geometry::align_rigid;
use super::pose_opt::{
    CHI2_MONO, CHI2_STEREO, Observation, PoseResult, optimize_pose, residual_and_jacobian,
};

/// A correspondence: the world point and its observation; `camera_point` where depth is known.
#[derive(Debug, Clone, Copy)]
pub struct Correspondence {
    pub obs: Observation,
    pub camera_point: Option<Vector3<f64>>,
}

/// A small deterministic generator (xorshift64*), so runs are reproducible.
#[derive(Debug, Clone)]
pub struct XorShift(u64);

impl XorShift {
    pub fn new(seed: u64) -> Self {
        XorShift(seed.max(1))
    }
    pub fn below(&mut self, n: usize) -> usize {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 33) as usize % n.max(1)
    }
}

fn is_inlier(cam: &Camera, bf: f64, pose: &Isometry3<f64>, o: &Observation) -> bool {
    let pc = (pose * Point3::from(o.point)).coords;
    if pc.z <= 0.0 {
        return false;
    }
    let (r, _) = residual_and_jacobian(cam, bf, &pc, o.u, o.v, o.u_right);
    let th = if o.u_right.is_some() { CHI2_STEREO } else { CHI2_MONO };
    r.norm_squared() * o.inv_sigma2 <= th
}

/// RANSAC over `corr`; `None` when no hypothesis reaches `min_inliers` after refinement.
pub fn ransac_pose(
    cam: &Camera,
    bf: f64,
    corr: &[Correspondence],
    iterations: usize,
    min_inliers: usize,
    seed: u64,
) -> Option<PoseResult> {
    let with_depth: Vec<usize> = (0..corr.len()).filter(|&i| corr[i].camera_point.is_some()).collect();
    if with_depth.len() < 3 {
        return None;
    }
    let mut rng = XorShift::new(seed);
    let mut best: Option<(usize, Isometry3<f64>)> = None;
    for _ in 0..iterations {
        let s: [usize; 3] = std::array::from_fn(|_| with_depth[rng.below(with_depth.len())]);
        if s[0] == s[1] || s[1] == s[2] || s[0] == s[2] {
            continue;
        }
        let world: Vec<Vector3<f64>> = s.iter().map(|&i| corr[i].obs.point).collect();
        let camera: Vec<Vector3<f64>> = s.iter().map(|&i| corr[i].camera_point.expect("has depth")).collect();
        let Some(pose) = align_rigid(&world, &camera) else { continue };
        let n = corr.iter().filter(|c| is_inlier(cam, bf, &pose, &c.obs)).count();
        if best.is_none_or(|(b, _)| n > b) {
            best = Some((n, pose));
        }
    }
    let (n, pose) = best?;
    if n < min_inliers {
        return None;
    }
    // Refine on the hypothesis' inliers only, then re-classify every correspondence.
    let inl: Vec<usize> = (0..corr.len()).filter(|&i| is_inlier(cam, bf, &pose, &corr[i].obs)).collect();
    let obs: Vec<Observation> = inl.iter().map(|&i| corr[i].obs).collect();
    let refined = optimize_pose(cam, bf, &pose, &obs);
    let outlier: Vec<bool> =
        corr.iter().map(|c| !is_inlier(cam, bf, &refined.camera_from_world, &c.obs)).collect();
    let inliers = outlier.iter().filter(|&&o| !o).count();
    (inliers >= min_inliers).then_some(PoseResult {
        camera_from_world: refined.camera_from_world,
        outlier,
        inliers,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_pose_with_half_outliers() {
        let cam = Camera {
            fx: 525.0,
            fy: 525.0,
            cx: 319.5,
            cy: 239.5,
            width: 640,
            height: 480,
            depth_scale: 5000.0,
        };
        let truth = Isometry3::new(Vector3::new(0.3, 0.1, -0.2), Vector3::new(0.1, -0.3, 0.05));
        let mut corr = Vec::new();
        for i in 0..80 {
            let pw = Vector3::new(
                (i % 9) as f64 * 0.2 - 0.8,
                (i % 7) as f64 * 0.15 - 0.5,
                2.5 + (i % 5) as f64 * 0.3,
            );
            let pc = (truth * Point3::from(pw)).coords;
            let [mut u, v] = cam.project([pc.x, pc.y, pc.z]).unwrap();
            let mut cp = pc;
            if i % 2 == 1 {
                u += 30.0 + i as f64;
                cp.x += 0.3;
            }
            corr.push(Correspondence {
                obs: Observation { point: pw, u, v, u_right: Some(u - 40.0 / pc.z), inv_sigma2: 1.0 },
                camera_point: Some(cp),
            });
        }
        let r = ransac_pose(&cam, 40.0, &corr, 100, 30, 7).unwrap();
        assert!((r.camera_from_world.translation.vector - truth.translation.vector).norm() < 1e-3);
        assert_eq!(r.inliers, 40);
        assert!(ransac_pose(&cam, 40.0, &corr[..2], 100, 1, 7).is_none());
    }
}
