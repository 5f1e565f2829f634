//! matmap-mapping: RGB-D SLAM, the point-cloud map, VOXM, MSCC, label fusion, map I/O and evaluation.

pub mod error;
pub mod eval;
pub mod semantic;
pub mod slam;

pub use error::{MappingError, Result};
