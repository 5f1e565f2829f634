//! Camera paths: smooth hand-held or robot-like trajectories generated from the seed, or a real
//! TUM `groundtruth.txt` replayed (lerp + slerp to the frame times) and re-expressed in the room
//! frame, so that the scene stands where that camera actually looks (docs/synth.md).

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use crate::config::TrajectoryConfig;
use crate::geometry::V3;
use matmap_data::trajectory::StampedPose;

/// Camera-to-world rotation looking from `pos` at `target` with world `up`, turned by `roll`
/// about the optical axis. Camera frame as TUM: x right, y down, z forward.
pub fn look_at(pos: &V3, target: &V3, up: &V3, roll: f64) -> UnitQuaternion<f64> {
    let z = (target - pos).normalize();
    let mut x = z.cross(up);
    if x.norm() < 1e-9 {
        x = z.cross(&V3::new(1.0, 0.0, 0.0));
    }
    let x = x.normalize();
    let y = z.cross(&x);
    let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    UnitQuaternion::from_rotation_matrix(&r) * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), roll)
}

/// Frame times `start + k / fps` for a sequence of `duration` seconds, rounded to the microsecond
/// so that file names (`{:.6}`), lists, ground truth and detections carry the same stamps.
pub fn frame_times(start: f64, duration: f64, fps: f64) -> Vec<f64> {
    let n = (duration * fps).round().max(1.0) as usize;
    (0..n).map(|k| ((start + k as f64 / fps) * 1e6).round() / 1e6).collect()
}

/// Poses at `times` by linear interpolation of position and spherical interpolation of rotation
/// between the bracketing poses; times outside the trajectory take the end pose. `traj` must be
/// sorted by time and non-empty.
pub fn interpolate(traj: &[StampedPose], times: &[f64]) -> Vec<StampedPose> {
    let mut j = 0usize;
    times
        .iter()
        .map(|&t| {
            while j + 1 < traj.len() && traj[j + 1].timestamp <= t {
                j += 1;
            }
            let a = &traj[j];
            let pose = if j + 1 >= traj.len() || t <= a.timestamp {
                a.world_from_camera
            } else {
                let b = &traj[j + 1];
                let s = ((t - a.timestamp) / (b.timestamp - a.timestamp)).clamp(0.0, 1.0);
                let p =
                    a.world_from_camera.translation.vector.lerp(&b.world_from_camera.translation.vector, s);
                let q = a
                    .world_from_camera
                    .rotation
                    .try_slerp(&b.world_from_camera.rotation, s, 1e-12)
                    .unwrap_or(a.world_from_camera.rotation);
                Isometry3::from_parts(Translation3::from(p), q)
            };
            StampedPose::new(t, pose)
        })
        .collect()
}

/// A generated path orbiting the focus point `focus` (the desk top centre) inside a room of
/// extent `room` (x, y). Hand-held: radius and height breathe, jitter of a few sinusoids and a
/// little roll; robot: planar at the lowest configured height, no roll; loop: hand-held, with the
/// angular rate set so the orbit makes `revolutions` turns between the first and last frame
/// (the random draws are the hand-held ones, so only the rate differs).
pub fn generate(
    cfg: &TrajectoryConfig,
    times: &[f64],
    room: [f64; 2],
    focus: V3,
    rng: &mut ChaCha8Rng,
) -> Vec<StampedPose> {
    use std::f64::consts::TAU;
    let robot = cfg.kind == "robot";
    let max_r = ((focus.x).min(room[0] - focus.x).min(focus.y).min(room[1] - focus.y) - 0.45).max(0.6);
    let r0 = rng.random_range(cfg.radius_m[0]..=cfg.radius_m[1].max(cfg.radius_m[0])).min(max_r);
    let h0 = if robot {
        cfg.height_m[0]
    } else {
        rng.random_range(cfg.height_m[0]..=cfg.height_m[1].max(cfg.height_m[0]))
    };
    let theta0 = rng.random::<f64>() * TAU;
    let dir = if rng.random::<bool>() { 1.0 } else { -1.0 };
    let t0 = times.first().copied().unwrap_or(0.0);
    let span = times.last().map_or(0.0, |&t| t - t0);
    let omega = match cfg.revolutions {
        Some(n) if cfg.kind == "loop" && span > 0.0 => dir * n * TAU / span,
        _ => dir * cfg.speed_mps / r0,
    };
    let mut phase = || rng.random::<f64>() * TAU;
    let (p1, p2, p3, p4, p5) = (phase(), phase(), phase(), phase(), phase());
    let jit_scale = if robot { 0.2 } else { 1.0 };
    let jitter: Vec<(f64, f64, [f64; 3])> = (0..3)
        .map(|_| {
            let f = rng.random_range(cfg.jitter_hz[0]..=cfg.jitter_hz[1].max(cfg.jitter_hz[0]));
            (
                f,
                cfg.jitter_m * jit_scale / 3.0,
                [rng.random::<f64>() * TAU, rng.random::<f64>() * TAU, rng.random::<f64>() * TAU],
            )
        })
        .collect();
    let up = V3::z();
    times
        .iter()
        .map(|&ts| {
            let t = ts - t0;
            let theta = theta0 + omega * t;
            let r = r0 * (1.0 + 0.06 * (0.3 * t + p1).sin());
            let z = if robot { h0 } else { h0 + 0.06 * (0.45 * t + p2).sin() };
            let mut pos = V3::new(focus.x + r * theta.cos(), focus.y + r * theta.sin(), z);
            for (f, a, ph) in &jitter {
                for k in 0..3 {
                    pos[k] += a * (TAU * f * t + ph[k]).sin();
                }
            }
            let w = cfg.look_wander_m;
            let target = focus + V3::new(w * (0.21 * t + p3).sin(), w * (0.17 * t + p4).cos(), 0.0);
            let roll = if robot { 0.0 } else { cfg.roll_deg.to_radians() * (TAU * 0.3 * t + p5).sin() };
            let q = look_at(&pos, &target, &up, roll);
            StampedPose::new(ts, Isometry3::from_parts(Translation3::from(pos), q))
        })
        .collect()
}

/// The world "up" of a recorded path. Hand-held and robot cameras barely roll, so their x axes
/// are horizontal: up is the direction most orthogonal to all of them (smallest eigenvector of
/// Σ x xᵀ), signed to agree with the cameras' −y axes. This is unbiased by the camera's pitch,
/// unlike the mean −y axis. When the camera never turns (all x axes parallel), up is taken in the
/// plane orthogonal to them, nearest to the source frame's +z (motion-capture frames are z-up),
/// or else nearest to the mean −y axis.
pub fn up_of(poses: &[StampedPose]) -> V3 {
    let mut m = Matrix3::zeros();
    let mut minus_y = V3::zeros();
    for p in poses {
        let r = p.world_from_camera.rotation.to_rotation_matrix();
        let x = r.matrix().column(0).into_owned();
        m += x * x.transpose();
        minus_y -= r.matrix().column(1).into_owned();
    }
    let n = poses.len().max(1) as f64;
    let eig = m.symmetric_eigen();
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let e0 = eig.eigenvectors.column(order[0]).into_owned();
    let e1 = eig.eigenvectors.column(order[1]).into_owned();
    let up = if eig.eigenvalues[order[1]] / n > 0.05 {
        e0
    } else {
        let in_plane = |v: V3| e0 * e0.dot(&v) + e1 * e1.dot(&v);
        let z = in_plane(V3::z());
        if z.norm() > 0.7 { z } else { in_plane(minus_y) }
    };
    let up = if up.norm() > 1e-9 { up.normalize() } else { V3::z() };
    if up.dot(&minus_y) < 0.0 { -up } else { up }
}

/// Where a replayed camera looks: the point nearest to all optical axes in the least-squares
/// sense; 1.5 m ahead of the mean camera when the axes are near parallel or meet behind it.
pub fn focus_of(poses: &[StampedPose]) -> V3 {
    let n = poses.len().max(1) as f64;
    let mut a = Matrix3::zeros();
    let mut b = V3::zeros();
    let mut mean_c = V3::zeros();
    let mut mean_d = V3::zeros();
    for p in poses {
        let d = p.world_from_camera.rotation * V3::z();
        let c = p.world_from_camera.translation.vector;
        let m = Matrix3::identity() - d * d.transpose();
        a += m;
        b += m * c;
        mean_c += c;
        mean_d += d;
    }
    mean_c /= n;
    let fallback = mean_c + mean_d.normalize() * 1.5;
    let eig = a.symmetric_eigen();
    if eig.eigenvalues.min() / n > 0.02 {
        a.lu()
            .solve(&b)
            .filter(|f| (f - mean_c).norm() < 5.0 && (f - mean_c).dot(&mean_d) > 0.0)
            .unwrap_or(fallback)
    } else {
        fallback
    }
}

/// The rigid transform room ← world for a replayed path: z along `up`, the focus point above the
/// floor at `table_h`, the room corner at the origin so that the room spans [0, size]. Returns
/// the transform and the room size (at least `min_size`, with `margin` around every camera).
pub fn room_from_world(
    poses: &[StampedPose],
    up: &V3,
    focus: &V3,
    table_h: f64,
    min_size: V3,
    margin: f64,
) -> (Isometry3<f64>, V3) {
    let mut x = V3::x() - up * up.x;
    if x.norm() < 1e-6 {
        x = V3::y() - up * up.y;
    }
    let x = x.normalize();
    let y = up.cross(&x);
    let rot =
        Rotation3::from_matrix_unchecked(Matrix3::from_rows(&[x.transpose(), y.transpose(), up.transpose()]));
    let q = UnitQuaternion::from_rotation_matrix(&rot);
    let local = |p: &V3| q * (p - focus);
    let cams: Vec<V3> = poses.iter().map(|p| local(&p.world_from_camera.translation.vector)).collect();
    let (mut lo, mut hi) = (V3::new(-0.9, -0.9, 0.0), V3::new(0.9, 0.9, 0.0));
    for c in &cams {
        lo = lo.inf(c);
        hi = hi.sup(c);
    }
    // Floor `table_h` below the focus, or lower so every camera is at least 0.3 m above it.
    let floor = (-table_h).min(lo.z - 0.3);
    let mut size = V3::new(hi.x - lo.x + 2.0 * margin, hi.y - lo.y + 2.0 * margin, hi.z - floor + 0.4);
    let mut corner = V3::new(lo.x - margin, lo.y - margin, floor);
    for k in 0..3 {
        if size[k] < min_size[k] {
            if k < 2 {
                corner[k] -= (min_size[k] - size[k]) / 2.0;
            }
            size[k] = min_size[k];
        }
    }
    let t = Isometry3::from_parts(Translation3::from(-corner), UnitQuaternion::identity())
        * Isometry3::from_parts(Translation3::from(q * (-focus)), q);
    (t, size)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn look_at_points_optical_axis_at_target_and_keeps_image_upright() {
        let pos = V3::new(1.0, 2.0, 1.5);
        let q = look_at(&pos, &V3::new(3.0, 2.0, 0.75), &V3::z(), 0.0);
        let z = q * V3::z();
        assert!((z - (V3::new(2.0, 0.0, -0.75)).normalize()).norm() < 1e-12);
        let y = q * V3::y();
        assert!(y.z < 0.0, "image y must point down: {y}");
    }

    fn trajectory(kind: &str, revolutions: Option<f64>) -> TrajectoryConfig {
        TrajectoryConfig {
            kind: kind.into(),
            speed_mps: 0.2,
            revolutions,
            height_m: [1.25, 1.6],
            radius_m: [1.3, 1.9],
            jitter_m: 0.012,
            jitter_hz: [0.4, 2.0],
            roll_deg: 2.0,
            look_wander_m: 0.25,
        }
    }

    /// Unwrapped angle swept about the focus by the camera centre.
    fn swept(poses: &[StampedPose], focus: &V3) -> f64 {
        let angle = |p: &StampedPose| {
            let d = p.world_from_camera.translation.vector - focus;
            d.y.atan2(d.x)
        };
        let mut total = 0.0;
        for w in poses.windows(2) {
            let mut d = angle(&w[1]) - angle(&w[0]);
            d -= std::f64::consts::TAU * (d / std::f64::consts::TAU).round();
            total += d;
        }
        total
    }

    #[test]
    fn loop_path_turns_the_configured_revolutions_and_handheld_keeps_its_speed() {
        use rand::SeedableRng;
        let times = frame_times(0.0, 12.0, 30.0);
        let focus = V3::new(3.0, 2.5, 0.75);
        let path = |cfg: &TrajectoryConfig| {
            generate(cfg, &times, [6.0, 5.0], focus, &mut ChaCha8Rng::seed_from_u64(7))
        };
        let lp = path(&trajectory("loop", Some(1.3)));
        let turns = swept(&lp, &focus).abs() / std::f64::consts::TAU;
        assert!((turns - 1.3).abs() < 0.02, "{turns} turns");
        // Same draws as hand-held: only the angular rate differs, so the first pose agrees.
        let hh = path(&trajectory("handheld", None));
        assert!(
            (lp[0].world_from_camera.translation.vector - hh[0].world_from_camera.translation.vector).norm()
                < 1e-12
        );
        let length: f64 = hh
            .windows(2)
            .map(|w| {
                (w[1].world_from_camera.translation.vector - w[0].world_from_camera.translation.vector).norm()
            })
            .sum();
        let speed = length / (times[times.len() - 1] - times[0]);
        assert!(speed > 0.18 && speed < 0.3, "hand-held speed {speed} m/s");
        assert!(swept(&hh, &focus).abs() < std::f64::consts::PI, "hand-held must not come round");
    }

    #[test]
    fn interpolation_lerps_and_slerps() {
        let a = StampedPose::new(0.0, Isometry3::identity());
        let b = StampedPose::new(
            1.0,
            Isometry3::from_parts(
                Translation3::new(2.0, 0.0, 0.0),
                UnitQuaternion::from_euler_angles(0.0, 0.0, 1.0),
            ),
        );
        let p = interpolate(&[a, b], &[-1.0, 0.25, 0.5, 2.0]);
        assert_eq!(p[0].world_from_camera, a.world_from_camera);
        assert!((p[1].world_from_camera.translation.vector.x - 0.5).abs() < 1e-12);
        assert!((p[2].world_from_camera.rotation.angle() - 0.5).abs() < 1e-12);
        assert_eq!(p[3].world_from_camera, b.world_from_camera);
    }

    #[test]
    fn focus_is_where_the_cameras_look() {
        let target = V3::new(0.3, -0.2, 0.8);
        let poses: Vec<StampedPose> = (0..20)
            .map(|k| {
                let a = k as f64 * 0.1;
                let pos = V3::new(1.5 * a.cos(), 1.5 * a.sin(), 1.5);
                StampedPose::new(
                    k as f64,
                    Isometry3::from_parts(Translation3::from(pos), look_at(&pos, &target, &V3::z(), 0.0)),
                )
            })
            .collect();
        let (up, focus) = (up_of(&poses), focus_of(&poses));
        assert!((focus - target).norm() < 1e-6, "{focus}");
        // The cameras look down at the target, yet up is found exactly.
        assert!((up - V3::z()).norm() < 1e-9, "{up}");
        let (t, size) = room_from_world(&poses, &V3::z(), &focus, 0.75, V3::new(4.0, 4.0, 2.5), 0.8);
        for p in &poses {
            let c = t * nalgebra::Point3::from(p.world_from_camera.translation.vector);
            assert!((0..3).all(|k| c[k] > 0.0 && c[k] < size[k]), "{c} outside {size}");
        }
        let f = t * nalgebra::Point3::from(focus);
        assert!((f.z - 0.75).abs() < 1e-9);
    }
}
