//! SLAM settings: one struct per module, read from `configs/slam.toml` (the defaults are that
//! file, embedded at build time, so code holds no tuning constants).

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::dense::DenseConfig;
use super::local_mapping::MappingConfig;
use super::loop_closing::LoopClosingConfig;
use super::mapping_thread::LocalMappingThreadConfig;
use super::orb::OrbConfig;
use super::tracking::TrackingConfig;
use crate::slam::error::SlamError;

/// All SLAM settings (`configs/slam.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlamConfig {
    pub orb: OrbConfig,
    pub tracking: TrackingConfig,
    pub mapping: MappingConfig,
    pub local_mapping: LocalMappingThreadConfig,
    pub loop_closing: LoopClosingConfig,
    pub dense: DenseConfig,
}

/// The shipped defaults.
pub const DEFAULT_TOML: &str = include_str!("../../../../configs/slam.toml");

impl Default for SlamConfig {
    fn default() -> Self {
        toml::from_str(DEFAULT_TOML).expect("configs/slam.toml is valid (checked by a test)")
    }
}

impl SlamConfig {
    /// Reads a settings file; every field is required (start from `configs/slam.toml`).
    pub fn load(path: &Path) -> Result<SlamConfig, SlamError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| SlamError::Config(path.to_path_buf(), e.to_string()))?;
        toml::from_str(&text).map_err(|e| SlamError::Config(path.to_path_buf(), e.to_string()))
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
        let c: SlamConfig = toml::from_str(include_str!("../../../../configs/slam-160x120.toml")).unwrap();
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
