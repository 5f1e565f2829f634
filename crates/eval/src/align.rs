//! Horn's closed-form rigid alignment (rotation + translation, no scale) of two point sets,
//! computed as TUM's `evaluate_ate.py` does it (Horn 1987; SVD form of Umeyama 1991 with s = 1).

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::Serialize;

/// The rigid transform that maps the estimate's frame onto the ground-truth frame:
/// `q ≈ R p + t`. The map evaluator applies it to the estimated map (docs/evaluation.md).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RigidAlignment {
    pub rotation: Matrix3<f64>,
    pub translation: Vector3<f64>,
}

impl RigidAlignment {
    pub fn apply(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * p + self.translation
    }

    /// The alignment as an isometry (the rotation re-orthonormalised through a quaternion).
    pub fn isometry(&self) -> Isometry3<f64> {
        let r = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(self.rotation));
        Isometry3::from_parts(Translation3::from(self.translation), r)
    }
}

/// Aligns `model` (estimated positions) to `data` (ground-truth positions), pairwise by index.
/// `None` when fewer than one pair is given or the SVD fails.
pub fn horn_align(model: &[Vector3<f64>], data: &[Vector3<f64>]) -> Option<RigidAlignment> {
    if model.is_empty() || model.len() != data.len() {
        return None;
    }
    let n = model.len() as f64;
    let model_mean = model.iter().sum::<Vector3<f64>>() / n;
    let data_mean = data.iter().sum::<Vector3<f64>>() / n;
    // W = Σ (p_i − p̄)(q_i − q̄)ᵀ
    let w = model
        .iter()
        .zip(data)
        .fold(Matrix3::zeros(), |w, (p, q)| w + (p - model_mean) * (q - data_mean).transpose());
    // Wᵀ = U D Vᵀ, R = U S Vᵀ.
    let svd = w.transpose().svd(true, true);
    let (u, v_t) = (svd.u?, svd.v_t?);
    let mut s = Matrix3::identity();
    if u.determinant() * v_t.determinant() < 0.0 {
        // Flip the direction of least variance (numpy orders singular values decreasingly, so
        // TUM flips the last one; nalgebra's order is found explicitly).
        s[(svd.singular_values.imin(), svd.singular_values.imin())] = -1.0;
    }
    let rotation = u * s * v_t;
    Some(RigidAlignment { rotation, translation: data_mean - rotation * model_mean })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_known_rigid_motion() {
        let r = Rotation3::from_euler_angles(0.3, -1.1, 2.0);
        let t = Vector3::new(1.0, -2.0, 0.5);
        let model: Vec<Vector3<f64>> = (0..50)
            .map(|i| Vector3::new((i as f64 * 0.7).sin(), (i as f64 * 0.3).cos() * 2.0, i as f64 * 0.05))
            .collect();
        let data: Vec<Vector3<f64>> = model.iter().map(|p| r * p + t).collect();
        let a = horn_align(&model, &data).unwrap();
        assert!((a.rotation - r.matrix()).norm() < 1e-10);
        assert!((a.translation - t).norm() < 1e-10);
        assert!((a.rotation.determinant() - 1.0).abs() < 1e-12);
        let iso = a.isometry();
        assert!((iso * nalgebra::Point3::from(model[7]) - nalgebra::Point3::from(data[7])).norm() < 1e-9);
    }

    #[test]
    fn mirrored_data_still_gives_a_rotation() {
        let model: Vec<Vector3<f64>> =
            (0..20).map(|i| Vector3::new(i as f64, (i * i) as f64 * 0.1, (i as f64).sin())).collect();
        let data: Vec<Vector3<f64>> = model.iter().map(|p| Vector3::new(p.x, p.y, -p.z)).collect();
        let a = horn_align(&model, &data).unwrap();
        assert!((a.rotation.determinant() - 1.0).abs() < 1e-12);
        assert!(horn_align(&[], &[]).is_none());
    }
}
