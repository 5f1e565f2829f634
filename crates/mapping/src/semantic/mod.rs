//! The semantic material map of paper §III-D: 3D boxes from detections, VOXM voxel matching, MSCC
//! clustering, label propagation and fusion across keyframes, and `map.ply` I/O.

pub mod aabb;
pub mod config;
pub mod detect;
pub mod fusion;
pub mod lift;
pub mod map;
pub mod mscc;
pub mod pipeline;
pub mod ply;
pub mod profile;
pub mod state;
pub mod topdown;
pub mod voxel;
pub mod voxm;

pub use config::MappingConfig;
pub use map::{LabelledCloud, MapObject, SemanticMap, StageTimes};
