//! TUM list and trajectory parsers on arbitrary text: never panic, and every accepted pose has a
//! finite timestamp and a unit quaternion.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use matmap_data::{trajectory, tum_text};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let origin = Path::new("fuzz.txt");
    if let Ok(list) = tum_text::parse_list(text, origin) {
        assert!(list.iter().all(|e| e.timestamp.is_finite()));
    }
    if let Ok(poses) = trajectory::parse_trajectory(text, origin) {
        for p in poses {
            assert!(p.timestamp.is_finite());
            assert!((p.world_from_camera.rotation.quaternion().norm() - 1.0).abs() < 1e-6);
            assert!(p.world_from_camera.translation.vector.iter().all(|c| c.is_finite()));
        }
    }
});
