//! Where a TUM folder's intrinsics come from (docs/datasets.md): an explicit camera file, the folder's
//! `camera.json`, or the Freiburg camera named in the folder name.

use std::fmt;
use std::path::{Path, PathBuf};

use crate::error::{DataError, Result};
use crate::frame::Camera;

/// Depth units per metre used for the Freiburg presets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DepthFactor {
    /// TUM's published 5000 for every camera.
    #[default]
    Tum,
    /// ORB-SLAM2's `DepthMapFactor`: 5000 for fr1 and fr3, 5208 for fr2 (a ≈ 1.0416 correction
    /// of the fr2 Kinect's depth).
    OrbSlam2,
}

/// Which source gave the camera, for reports.
#[derive(Debug, Clone, PartialEq)]
pub enum CameraSource {
    /// Given by the caller (`--camera FILE`).
    Given,
    /// The folder's own `camera.json`.
    CameraJson(PathBuf),
    /// `freiburgN` found in the folder name.
    FolderName(u8),
}

impl fmt::Display for CameraSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CameraSource::Given => f.write_str("given"),
            CameraSource::CameraJson(p) => write!(f, "{}", p.display()),
            CameraSource::FolderName(n) => write!(f, "freiburg{n} (folder name)"),
        }
    }
}

const FREIBURG: [&str; 3] = [
    include_str!("../../../../configs/cameras/tum_freiburg1.json"),
    include_str!("../../../../configs/cameras/tum_freiburg2.json"),
    include_str!("../../../../configs/cameras/tum_freiburg3.json"),
];

/// The ORB-SLAM2 TUM1/2/3 intrinsics (640×480) of Freiburg camera `n` (1, 2 or 3).
pub fn freiburg_camera(n: u8, factor: DepthFactor) -> Option<Camera> {
    let text = FREIBURG.get(usize::from(n).checked_sub(1)?)?;
    let mut cam: Camera = serde_json::from_str(text).ok()?;
    if n == 2 && factor == DepthFactor::OrbSlam2 {
        cam.depth_scale = 5208.0;
    }
    Some(cam)
}

/// `freiburg1/2/3` in the folder's own name (TUM names folders `rgbd_dataset_freiburgN_<name>`).
fn freiburg_in_name(dir: &Path) -> Option<u8> {
    let full = std::fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf());
    let name = full.file_name()?.to_string_lossy().to_lowercase();
    (1..=3u8).find(|n| name.contains(&format!("freiburg{n}")))
}

/// The camera of TUM folder `dir`: `given`, else `dir/camera.json`, else the Freiburg camera in
/// the folder name, else an error that says to pass `--camera`.
pub fn resolve_camera(
    dir: &Path,
    given: Option<Camera>,
    factor: DepthFactor,
) -> Result<(Camera, CameraSource)> {
    if let Some(c) = given {
        c.validate(dir)?;
        return Ok((c, CameraSource::Given));
    }
    let json = dir.join("camera.json");
    if json.is_file() {
        return Ok((Camera::load(&json)?, CameraSource::CameraJson(json)));
    }
    if let Some(n) = freiburg_in_name(dir) {
        let cam = freiburg_camera(n, factor)
            .ok_or_else(|| DataError::format(dir, format!("built-in freiburg{n} camera is unreadable")))?;
        return Ok((cam, CameraSource::FolderName(n)));
    }
    Err(DataError::format(
        dir,
        "no camera intrinsics: no camera.json in the folder and no freiburg1/2/3 in its name; \
         pass --camera FILE (a camera.json, e.g. configs/cameras/tum_freiburg1.json)",
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_match_orbslam2_yaml() {
        let c1 = freiburg_camera(1, DepthFactor::Tum).unwrap();
        assert_eq!((c1.fx, c1.cy, c1.width, c1.height), (517.306408, 255.313989, 640, 480));
        assert_eq!(freiburg_camera(2, DepthFactor::Tum).unwrap().depth_scale, 5000.0);
        assert_eq!(freiburg_camera(2, DepthFactor::OrbSlam2).unwrap().depth_scale, 5208.0);
        assert_eq!(freiburg_camera(3, DepthFactor::OrbSlam2).unwrap().depth_scale, 5000.0);
        assert_eq!(freiburg_camera(3, DepthFactor::Tum).unwrap().fx, 535.4);
        assert!(
            freiburg_camera(0, DepthFactor::Tum).is_none() && freiburg_camera(4, DepthFactor::Tum).is_none()
        );
    }

    #[test]
    fn camera_from_folder_name_or_error() {
        let tmp = tempfile::tempdir().unwrap();
        let fr2 = tmp.path().join("rgbd_dataset_freiburg2_desk");
        std::fs::create_dir(&fr2).unwrap();
        let (c, src) = resolve_camera(&fr2, None, DepthFactor::OrbSlam2).unwrap();
        assert_eq!((c.fx, c.depth_scale, src), (520.908620, 5208.0, CameraSource::FolderName(2)));
        let plain = tmp.path().join("my_sequence");
        std::fs::create_dir(&plain).unwrap();
        let e = resolve_camera(&plain, None, DepthFactor::Tum).unwrap_err().to_string();
        assert!(e.contains("my_sequence") && e.contains("--camera"), "{e}");
        // camera.json wins over the folder name.
        let cam =
            Camera { fx: 100.0, fy: 101.0, cx: 31.5, cy: 23.5, width: 64, height: 48, depth_scale: 1000.0 };
        std::fs::write(fr2.join("camera.json"), serde_json::to_string(&cam).unwrap()).unwrap();
        let (c, src) = resolve_camera(&fr2, None, DepthFactor::Tum).unwrap();
        assert_eq!(c, cam);
        assert!(matches!(src, CameraSource::CameraJson(_)));
        std::fs::write(fr2.join("camera.json"), "{\"fx\": 1}").unwrap();
        let e = resolve_camera(&fr2, None, DepthFactor::Tum).unwrap_err().to_string();
        assert!(e.contains("camera.json"), "{e}");
    }
}
