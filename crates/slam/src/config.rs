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
        let origin = Path::new("configs/slam.toml");
        let c: SlamConfig = config_file::from_text(DEFAULT_TOML, origin, overrides)
            .map_err(|e| SlamError::Config(e.path, e.message))?;
        c.validate(origin)?;
        Ok(c)
    }

    /// [`SlamConfig::load`] with its `extends` chain and `--set` overrides.
    pub fn load_with(path: &Path, overrides: &Overrides) -> Result<SlamConfig, SlamError> {
        let c: SlamConfig =
            config_file::load(path, overrides).map_err(|e| SlamError::Config(e.path, e.message))?;
        c.validate(path)?;
        Ok(c)
    }

    /// The numeric ranges every module relies on (a division, a loop bound or a pyramid level);
    /// the error names `origin`, the key, the value and the range.
    pub fn validate(&self, origin: &Path) -> Result<(), SlamError> {
        let (o, t, m) = (&self.orb, &self.tracking, &self.mapping);
        let real: [(&str, f64, f64, f64); 13] = [
            ("orb.scale_factor", o.scale_factor as f64, 1.01, 2.0),
            ("orb.blur_sigma", o.blur_sigma as f64, 0.1, 10.0),
            ("tracking.baseline", t.baseline, 1e-3, 10.0),
            ("tracking.th_depth", t.th_depth, 1.0, 1000.0),
            ("tracking.search_radius_motion", t.search_radius_motion as f64, 0.5, 1000.0),
            ("tracking.search_th_local", t.search_th_local as f64, 0.5, 1000.0),
            ("tracking.search_th_local_relocalised", t.search_th_local_relocalised as f64, 0.5, 1000.0),
            ("tracking.kf_ref_ratio", t.kf_ref_ratio as f64, 0.0, 1.0),
            ("tracking.reloc_ratio", t.reloc_ratio as f64, 0.01, 1.0),
            ("tracking.depth_fit_radius", t.depth_fit_radius as f64, 0.0, 16.0),
            ("tracking.depth_fit_tolerance", t.depth_fit_tolerance as f64, 0.0, 1.0),
            ("mapping.culling_found_ratio", m.culling_found_ratio as f64, 0.0, 1.0),
            ("mapping.kf_redundancy", m.kf_redundancy as f64, 0.0, 1.0),
        ];
        for (key, v, lo, hi) in real {
            if !(lo..=hi).contains(&v) {
                return Err(SlamError::Config(
                    origin.to_path_buf(),
                    format!("{key} = {v} is outside its range [{lo}, {hi}]"),
                ));
            }
        }
        let whole: [(&str, usize, usize, usize); 4] = [
            ("orb.n_features", o.n_features, 1, 100_000),
            ("orb.n_levels", o.n_levels, 1, 16),
            ("orb.blur_ksize", o.blur_ksize, 1, 31),
            ("tracking.max_frames_between_kf", t.max_frames_between_kf, 1, 100_000),
        ];
        for (key, v, lo, hi) in whole {
            if !(lo..=hi).contains(&v) {
                return Err(SlamError::Config(
                    origin.to_path_buf(),
                    format!("{key} = {v} is outside its range [{lo}, {hi}]"),
                ));
            }
        }
        if o.blur_ksize % 2 == 0 {
            return Err(SlamError::Config(
                origin.to_path_buf(),
                format!("orb.blur_ksize = {} must be odd", o.blur_ksize),
            ));
        }
        if o.min_th_fast > o.ini_th_fast {
            return Err(SlamError::Config(
                origin.to_path_buf(),
                "orb.min_th_fast must not exceed orb.ini_th_fast".to_string(),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mutated_configs_load_or_fail_naming_the_file_never_panic() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("slam.toml");
        for (k, bytes) in
            matmap_data::mutate::mutations(DEFAULT_TOML.as_bytes(), 300, 0x51A3).into_iter().enumerate()
        {
            std::fs::write(&path, &bytes).unwrap();
            match SlamConfig::load(&path) {
                Err(e) => assert!(e.to_string().contains("slam.toml"), "case {k}: {e}"),
                Ok(c) => assert!(c.validate(&path).is_ok(), "case {k}"),
            }
        }
    }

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
    fn out_of_range_values_name_the_key_and_the_range() {
        for (kv, key) in [
            ("orb.scale_factor=0", "orb.scale_factor"),
            ("orb.n_levels=0", "orb.n_levels"),
            ("orb.blur_ksize=4", "orb.blur_ksize"),
            ("tracking.baseline=-1", "tracking.baseline"),
        ] {
            let overrides = Overrides::parse(&[kv.to_string()]).unwrap();
            let e = SlamConfig::default_with(&overrides).unwrap_err().to_string();
            assert!(e.contains(key) && e.contains("slam.toml"), "{kv}: {e}");
        }
        SlamConfig::default().validate(Path::new("configs/slam.toml")).unwrap();
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/slam-160x120.toml");
        SlamConfig::load(&path).unwrap();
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
