//! Test support: synthetic images and RGB-D sequences with exact ground truth.
#![allow(dead_code)]

pub mod room;
pub mod texture;

/// Settings for the 160×120 room frames: the 640×480 defaults with the feature budget scaled to
/// the smaller image and the initialisation threshold to match; local mapping in the caller's
/// thread, so runs are deterministic.
pub fn small_config() -> matmap_slam::SlamConfig {
    let mut c = matmap_slam::SlamConfig::default();
    c.orb.n_features = 400;
    c.orb.n_levels = 5;
    c.tracking.min_init_points = 150;
    c.tracking.min_new_points = 50;
    c.local_mapping.threaded = false;
    c
}
