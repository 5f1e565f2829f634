//! SLAM settings: one struct per module, read from `configs/slam.toml` (the defaults are that
//! file, embedded at build time, so code holds no tuning constants).

use matmap_data::config_file::{self, Overrides};
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::local_mapping::LocalMappingConfig;
use super::loop_closing::LoopClosingConfig;
use super::mapping_thread::LocalMappingThreadConfig;
use super::orb::OrbConfig;
use super::tracking::TrackingConfig;
use crate::error::SlamError;

/// All SLAM settings (`configs/slam.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlamConfig {
    pub orb: OrbConfig,
    pub tracking: TrackingConfig,
    pub mapping: LocalMappingConfig,
    pub local_mapping: LocalMappingThreadConfig,
    pub loop_closing: LoopClosingConfig,
}

/// The shipped defaults.
pub const DEFAULT_TOML: &str = include_str!("../../../configs/slam.toml");

impl Default for SlamConfig {
    fn default() -> Self {
        toml::from_str(DEFAULT_TOML).expect("configs/slam.toml is valid (checked by a test)")
    }
}

impl SlamConfig {
    /// Reads a settings file; every field is required (start from `configs/slam.toml`).
    pub fn load(path: &Path) -> Result<SlamConfig, SlamError> {
        Self::load_with(path, &Overrides::default())
    }

    /// The shipped defaults with `--set` overrides.
    pub fn default_with(overrides: &Overrides) -> Result<SlamConfig, SlamError> {
        config_file::from_text(DEFAULT_TOML, Path::new("configs/slam.toml"), overrides)
            .map_err(|e| SlamError::Config(e.path, e.message))
    }

    /// [`SlamConfig::load`] with its `extends` chain and `--set` overrides.
    pub fn load_with(path: &Path, overrides: &Overrides) -> Result<SlamConfig, SlamError> {
        config_file::load(path, overrides).map_err(|e| SlamError::Config(e.path, e.message))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_defaults_parse() {
        let c: SlamConfig = toml::from_str(DEFAULT_TOML).unwrap();
        assert_eq!(c.orb.n_levels, 8);
        assert_eq!((c.orb.ini_th_fast, c.orb.min_th_fast), (20, 7));
    }

    #[test]
    fn small_image_settings_parse() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/slam-160x120.toml");
        let c = SlamConfig::load(&path).unwrap();
        assert_eq!((c.orb.n_features, c.orb.n_levels, c.tracking.min_init_points), (400, 5, 150));
    }

    #[test]
    fn bad_file_names_itself() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("slam.toml");
        std::fs::write(&p, "[orb]\nn_features = \"many\"\n").unwrap();
        let e = SlamConfig::load(&p).unwrap_err().to_string();
        assert!(e.contains("slam.toml"), "{e}");
    }
}
