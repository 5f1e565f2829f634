//! Stamped camera poses in TUM format: `timestamp tx ty tz qx qy qz qw` (qw last), the pose of
//! the camera in the world/map frame.

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};

use crate::error::{DataError, Result};
use crate::tum_text::parse_list;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StampedPose {
    pub timestamp: f64,
    /// The camera's pose: camera coordinates → world (map) coordinates.
    pub world_from_camera: Isometry3<f64>,
}

impl StampedPose {
    pub fn new(timestamp: f64, pose: Isometry3<f64>) -> Self {
        StampedPose { timestamp, world_from_camera: pose }
    }
}

/// Parses TUM trajectory text. Lines with NaN or an all-zero quaternion are skipped, as TUM's
/// `evaluate_rpe.py` does; any other malformed line is an error naming the line.
pub fn parse_trajectory(text: &str, origin: &Path) -> Result<Vec<StampedPose>> {
    let mut out = Vec::new();
    for e in parse_list(text, origin)? {
        if e.fields.len() < 7 {
            return Err(DataError::parse(
                origin,
                format!(
                    "line {}: expected `timestamp tx ty tz qx qy qz qw`, found {} fields",
                    e.line,
                    e.fields.len() + 1
                ),
            ));
        }
        let mut v = [0f64; 7];
        for (k, f) in e.fields.iter().take(7).enumerate() {
            v[k] = f
                .parse()
                .map_err(|_| DataError::parse(origin, format!("line {}: `{f}` is not a number", e.line)))?;
        }
        if v.iter().any(|x| x.is_nan()) || v[3..7].iter().all(|&q| q == 0.0) {
            continue;
        }
        let qn = (v[3] * v[3] + v[4] * v[4] + v[5] * v[5] + v[6] * v[6]).sqrt();
        if v.iter().any(|x| x.is_infinite()) || !qn.is_finite() || qn < 1e-6 {
            return Err(DataError::parse(
                origin,
                format!("line {}: pose is not finite or its quaternion cannot be normalised", e.line),
            ));
        }
        let q = UnitQuaternion::from_quaternion(Quaternion::new(v[6], v[3], v[4], v[5]));
        out.push(StampedPose::new(
            e.timestamp,
            Isometry3::from_parts(Translation3::new(v[0], v[1], v[2]), q),
        ));
    }
    Ok(out)
}

pub fn read_trajectory(path: &Path) -> Result<Vec<StampedPose>> {
    let text = std::fs::read_to_string(path).map_err(|e| DataError::io(path, e))?;
    parse_trajectory(&text, path)
}

/// Formats poses as TUM trajectory text (with a one-line header comment).
pub fn format_trajectory(poses: &[StampedPose]) -> String {
    let mut s = String::from("# timestamp tx ty tz qx qy qz qw\n");
    for p in poses {
        let t = p.world_from_camera.translation.vector;
        let q = p.world_from_camera.rotation.quaternion();
        let _ = writeln!(
            s,
            "{:.6} {:.9} {:.9} {:.9} {:.9} {:.9} {:.9} {:.9}",
            p.timestamp, t.x, t.y, t.z, q.i, q.j, q.k, q.w
        );
    }
    s
}

/// Writes a TUM trajectory atomically.
pub fn write_trajectory(path: &Path, poses: &[StampedPose]) -> Result<()> {
    crate::fsutil::write_atomic(path, format_trajectory(poses).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_skips() {
        let text = "# gt\n1.0 1 2 3 0 0 0 1\n2.0,0,0,0,0,0,0,0\n3.0 nan 0 0 0 0 0 1\n4.0 0 0 1 0 0.7071068 0 0.7071068\n";
        let p = parse_trajectory(text, Path::new("gt.txt")).unwrap();
        assert_eq!(p.len(), 2);
        assert_eq!(p[0].world_from_camera.translation.vector.y, 2.0);
        let back = parse_trajectory(&format_trajectory(&p), Path::new("x")).unwrap();
        for (a, b) in p.iter().zip(&back) {
            assert!((a.world_from_camera.rotation.angle_to(&b.world_from_camera.rotation)) < 1e-8);
            assert!(
                (a.world_from_camera.translation.vector - b.world_from_camera.translation.vector).norm()
                    < 1e-9
            );
        }
        let e = parse_trajectory("1.0 1 2 3\n", Path::new("gt.txt")).unwrap_err().to_string();
        assert!(e.contains("gt.txt") && e.contains("line 1"), "{e}");
        assert!(parse_trajectory("1.0 1 2 3 1e300 1e300 0 0\n", Path::new("gt.txt")).is_err());
        assert!(parse_trajectory("1.0 inf 2 3 0 0 0 1\n", Path::new("gt.txt")).is_err());
    }
}
