//! "Up" in a map frame, from the camera poses (docs/mapping.md): a SLAM map starts in the first
//! camera's frame, whose up is arbitrary. Cameras held upright (a robot's, a hand-held one) keep
//! their x axis horizontal whatever they pitch, so up is the direction most orthogonal to every
//! camera's x axis (the smallest eigenvector of Σ x xᵀ), signed to agree with the cameras' mean
//! −y (image up). When the cameras all face one way that direction is not determined, and the mean
//! −y is up. The floor rule of [`super::room_planes`] and the top-down picture of `matmap map` use
//! it.

use nalgebra::{Isometry3, Matrix3, SymmetricEigen, Translation3, UnitQuaternion, Vector3};

/// The unit up vector of the map frame seen by `world_from_camera`; `None` without poses.
pub fn up_from_cameras(world_from_camera: &[Isometry3<f64>]) -> Option<Vector3<f64>> {
    if world_from_camera.is_empty() {
        return None;
    }
    let mut scatter = Matrix3::zeros();
    let mut image_up = Vector3::zeros();
    for p in world_from_camera {
        let x = p.rotation * Vector3::x();
        scatter += x * x.transpose();
        image_up -= p.rotation * Vector3::y();
    }
    let n = world_from_camera.len() as f64;
    let eig = SymmetricEigen::new(scatter / n);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    // The x axes span a plane when the yaw varies: two eigenvalues well above zero.
    let up = if eig.eigenvalues[order[1]] > 0.02 {
        let v = eig.eigenvectors.column(order[0]).into_owned();
        if v.dot(&image_up) < 0.0 { -v } else { v }
    } else {
        image_up
    };
    up.try_normalize(1e-9)
}

/// The rotation taking the unit vector `up` to +z (the z-up frame a top-down picture is drawn in).
pub fn z_up_from(up: &Vector3<f64>) -> Isometry3<f64> {
    let turn = UnitQuaternion::rotation_between(up, &Vector3::z())
        .unwrap_or_else(|| UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI));
    Isometry3::from_parts(Translation3::identity(), turn)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn up_comes_from_the_cameras_x_axes() {
        // Cameras in a z-up room, looking around (yaw) and down 30° (pitch): a camera's
        // optical axis is z, x right, y down; the rotation from a level camera facing +y.
        let level = nalgebra::Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -1.0, 0.0);
        let level = UnitQuaternion::from_matrix(&level);
        let poses: Vec<Isometry3<f64>> = (0..12)
            .map(|k| {
                let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), k as f64 * 0.3);
                let pitch = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -0.5);
                Isometry3::from_parts(Translation3::new(k as f64, 0.0, 1.5), yaw * level * pitch)
            })
            .collect();
        let up = up_from_cameras(&poses).unwrap();
        assert!((up - Vector3::z()).norm() < 1e-6, "z-up stays z-up despite the pitch: {up:?}");
        assert!((z_up_from(&up) * Vector3::z() - Vector3::z()).norm() < 1e-9);
        // The same cameras in the first camera's frame (y down): up is that frame's -y.
        let first = poses[0].inverse();
        let local: Vec<Isometry3<f64>> = poses.iter().map(|p| first * p).collect();
        let up = up_from_cameras(&local).unwrap();
        let up_local = first.rotation * Vector3::z();
        assert!((up - up_local).norm() < 1e-6, "{up:?} against {up_local:?}");
        assert!((z_up_from(&up) * up_local - Vector3::z()).norm() < 1e-6);
        assert!(up_from_cameras(&[]).is_none());
    }
}
