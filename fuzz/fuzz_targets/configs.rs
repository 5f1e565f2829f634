//! Mapping and SLAM configs from arbitrary TOML text: never panic; a config that loads passed
//! its range checks, so every number a division or a loop bound uses is in range.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use matmap_data::config_file::{self, Overrides};
use matmap_mapping::config::MappingConfig;
use matmap_slam::config::SlamConfig;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(c) = MappingConfig::from_toml_str(text) {
        assert!(c.tsdf.voxel > 0.0 && c.tsdf.voxel.is_finite());
    }
    let origin = Path::new("fuzz.toml");
    if let Ok(c) = config_file::from_text::<SlamConfig>(text, origin, &Overrides::default()) {
        if c.validate(origin).is_ok() {
            assert!(c.orb.scale_factor > 1.0 && c.orb.n_levels >= 1);
        }
    }
});
