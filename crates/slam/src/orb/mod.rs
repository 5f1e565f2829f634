//! ORB features (Rublee et al. 2011) as ORB-SLAM uses them: pyramid, FAST with per-cell
//! thresholds, quadtree distribution, intensity-centroid orientation, steered BRIEF, matching.

pub mod descriptor;
pub mod extractor;
pub mod fast;
pub mod image;
pub mod matcher;
pub mod orientation;
pub mod pattern;
pub mod quadtree;

pub use descriptor::{Descriptor, hamming};
pub use extractor::{KeyPoint, OrbConfig, OrbExtractor, ScalePyramid};
pub use image::GrayImage;
