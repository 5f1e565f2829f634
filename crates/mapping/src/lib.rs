//! matmap-mapping: RGB-D SLAM, the point-cloud map, VOXM, MSCC, label fusion, map I/O and evaluation.
pub mod slam;
