//! SE(3) helpers for the optimisers and the rigid 3D–3D alignment (Horn 1987, closed form via
//! SVD as in Umeyama 1991 without scale) used by RANSAC relocalisation and for ATE in tests.
//!
//! Poses are `T_cw` (world → camera). Updates are applied on the left:
//! `T ← (exp([ω]×), v) · T`, so that the Jacobian of a camera-frame point `p_c` with respect to
//! the increment `(ω, v)` is `[−[p_c]×  I]` (the parametrisation of ORB-SLAM's g2o vertices).

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3, Vector6};

/// Skew-symmetric matrix `[v]×`, with `[v]× w = v × w`.
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Applies a left increment `δ = (ω, v)` to a pose.
pub fn left_update(pose: &Isometry3<f64>, delta: &Vector6<f64>) -> Isometry3<f64> {
    let omega = Vector3::new(delta[0], delta[1], delta[2]);
    let v = Vector3::new(delta[3], delta[4], delta[5]);
    let dr = UnitQuaternion::from_scaled_axis(omega);
    let inc = Isometry3::from_parts(Translation3::from(v), dr);
    renormalised(&(inc * pose))
}

/// `pose` with its quaternion scaled back to unit norm. Composing and inverting unit quaternions
/// drifts off the unit sphere by rounding, and the drift compounds through the motion model
/// (`v = T_k T_{k−1}⁻¹`, `T_{k+1} = v T_k` multiplies norms), so every composed pose that is kept
/// passes through here: a quaternion of norm `n` rotates and scales points by `n²`.
pub fn renormalised(pose: &Isometry3<f64>) -> Isometry3<f64> {
    let mut p = *pose;
    p.rotation.renormalize();
    p
}

/// The rigid transform `T` minimising `Σ |T·a_i − b_i|²` (no scale), or `None` when the points
/// are degenerate (fewer than 3, or collinear).
pub fn align_rigid(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> Option<Isometry3<f64>> {
    let n = a.len();
    if n < 3 || b.len() != n {
        return None;
    }
    let ca = a.iter().sum::<Vector3<f64>>() / n as f64;
    let cb = b.iter().sum::<Vector3<f64>>() / n as f64;
    let mut h = Matrix3::zeros();
    for (pa, pb) in a.iter().zip(b) {
        h += (pb - cb) * (pa - ca).transpose();
    }
    let svd = h.svd(true, true);
    let (u, v_t) = (svd.u?, svd.v_t?);
    let s = &svd.singular_values;
    // Collinear (rank < 2) point sets leave the rotation undetermined.
    if s.max() <= 0.0 || sorted_second(s) < 1e-9 * s.max() {
        return None;
    }
    let mut d = Matrix3::identity();
    if (u * v_t).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    let r = u * d * v_t;
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    let t = cb - rot * ca;
    Some(Isometry3::from_parts(Translation3::from(t), rot))
}

fn sorted_second(s: &Vector3<f64>) -> f64 {
    let mut v = [s[0], s[1], s[2]];
    v.sort_by(|a, b| b.total_cmp(a));
    v[1]
}

/// Camera centre in world coordinates of a `T_cw` pose.
pub fn camera_centre(t_cw: &Isometry3<f64>) -> Vector3<f64> {
    t_cw.inverse_transform_point(&Point3::origin()).coords
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alignment_recovers_a_known_transform() {
        let t = Isometry3::new(Vector3::new(0.3, -1.0, 2.0), Vector3::new(0.2, -0.5, 0.9));
        let a: Vec<Vector3<f64>> = (0..10)
            .map(|i| Vector3::new(i as f64 * 0.3, (i * i % 7) as f64 * 0.2, (i % 3) as f64 - 1.0))
            .collect();
        let b: Vec<Vector3<f64>> = a.iter().map(|p| t.transform_vector(p) + t.translation.vector).collect();
        let est = align_rigid(&a, &b).unwrap();
        assert!((est.translation.vector - t.translation.vector).norm() < 1e-9);
        assert!(est.rotation.angle_to(&t.rotation) < 1e-9);
        let line: Vec<Vector3<f64>> = (0..5).map(|i| Vector3::new(i as f64, 0.0, 0.0)).collect();
        assert!(align_rigid(&line, &line).is_none());
    }

    #[test]
    fn motion_model_composition_stays_on_the_unit_sphere() {
        // v = T_k T_{k-1}^-1, T_{k+1} = v T_k as in tracking: without renormalising, the norm
        // error compounds (it multiplies) and reaches O(1) within tens of frames.
        let step = Isometry3::new(Vector3::new(0.01, 0.0, 0.002), Vector3::new(0.003, 0.011, -0.002));
        let (mut prev, mut cur) = (Isometry3::identity(), step);
        for _ in 0..500 {
            let v = renormalised(&(cur * prev.inverse()));
            prev = cur;
            cur = left_update(&(v * cur), &Vector6::new(1e-4, -2e-4, 1e-4, 1e-3, 0.0, -1e-3));
            assert!((cur.rotation.norm() - 1.0).abs() < 1e-12, "|q| = {}", cur.rotation.norm());
        }
    }

    #[test]
    fn left_update_jacobian_matches_finite_difference() {
        let pose = Isometry3::new(Vector3::new(0.1, 0.2, 0.3), Vector3::new(0.3, 0.1, -0.2));
        let pw = Point3::new(0.5, -0.4, 2.0);
        let pc = pose * pw;
        let j = skew(&pc.coords) * -1.0;
        for k in 0..6 {
            let mut d = Vector6::zeros();
            d[k] = 1e-7;
            let num = ((left_update(&pose, &d) * pw).coords - pc.coords) / 1e-7;
            let ana = if k < 3 { j.column(k).into_owned() } else { Vector3::ith(k - 3, 1.0) };
            assert!((num - ana).norm() < 1e-5, "column {k}: {num} vs {ana}");
        }
    }
}
