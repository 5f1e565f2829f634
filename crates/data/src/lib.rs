//! matmap-data: readers for the real dataset formats (SPEC §4), the material taxonomy (§3),
//! splits and folds, Burn datasets, and the synthetic RGB-D world.

pub mod associate;
pub mod crops;
pub mod detections;
mod dirscan;
pub mod error;
pub mod fmd;
pub mod frame;
pub mod fsutil;
pub mod image_inspect;
pub mod image_io;
pub mod inspect;
pub mod materials;
pub mod minc;
pub mod raster;
pub mod rosbag;
pub mod sample;
pub mod splits;
pub mod synth;
pub mod taxonomy;
pub mod trajectory;
pub mod tum;
pub mod tum_text;
pub mod washington;

pub use error::{DataError, Result};
pub use frame::{Camera, RgbdFrame, RgbdSource};
pub use taxonomy::Material;
