//! matmap-data: readers for the real dataset formats (MINC-2500, FMD, Washington RGB-D, TUM RGB-D,
//! ROS 1 bags), the material taxonomy, splits and folds, crop datasets (Burn batchers behind the
//! `burn` feature), and the file formats every other crate exchanges: frames, trajectories,
//! detections and stage profiles.

pub mod associate;
pub mod config_file;
pub mod crops;
pub mod depth_fit;
pub mod detections;
mod dirscan;
pub mod error;
pub mod fmd;
pub mod frame;
pub mod fsutil;
pub mod image_inspect;
pub mod image_io;
pub mod inspect;
pub mod labelled_ply;
pub mod manifest;
pub mod materials;
pub mod minc;
pub mod mutate;
pub mod ply;
pub mod profile;
pub mod progress;
pub mod raster;
pub mod rosbag;
pub mod rosbag2;
pub mod sample;
pub mod splits;
pub mod taxonomy;
pub mod trajectory;
pub mod tum;
pub mod tum_text;
pub mod washington;

pub use error::{DataError, Result};
pub use frame::{Camera, RgbdFrame, RgbdSource};
pub use taxonomy::Material;

#[cfg(test)]
mod mutation_tests;
