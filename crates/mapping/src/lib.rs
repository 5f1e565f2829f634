//! The object-oriented semantic material map (paper §III-D): 3D boxes lifted from each keyframe's
//! detections, VOXM voxel matching, MSCC clustering, label propagation and fusion across
//! keyframes, the resumable map state, and `map.ply` I/O. Poses come from `matmap-slam` or ground
//! truth, detections from a file or from `matmap-perception`, both through small traits.

pub mod aabb;
pub mod cloud;
pub mod config;
pub mod error;
pub mod fusion;
pub mod lift;
pub mod map;
pub mod mscc;
pub mod pipeline;
pub mod planes;
pub mod ply;
pub mod room_planes;
pub mod segment;
pub mod state;
pub mod topdown;
pub mod tsdf;
pub mod up;
pub mod voxel;
pub mod voxm;

pub use config::MappingConfig;
pub use error::{MappingError, Result};
pub use map::{LabelledCloud, MapObject, SemanticMap, StageTimes};
