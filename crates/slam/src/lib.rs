//! ORB-SLAM2-style RGB-D SLAM (Mur-Artal & Tardós 2017), written from the papers: ORB features,
//! tracking with a constant-velocity model and the local map, local mapping with local bundle
//! adjustment, keyframe culling, bag-of-words place recognition for relocalisation and loop
//! closing with essential-graph optimisation, and the camera trajectory in TUM format.

pub mod bow;
pub mod config;
pub mod error;
pub mod frame;
pub mod geometry;
pub mod local_ba;
pub mod local_mapping;
pub mod loop_closing;
pub mod map;
pub mod map_file;
pub mod mapping_thread;
pub mod orb;
pub mod pose_graph;
pub mod pose_opt;
pub mod ransac;
pub mod search;
pub mod system;
pub mod tracking;

pub use config::SlamConfig;
pub use error::SlamError;
pub use system::{Slam, SlamSummary};
pub use tracking::{FrameOutcome, TrackingState};
