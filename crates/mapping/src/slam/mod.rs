//! ORB-SLAM2-style RGB-D SLAM (Mur-Artal & Tardós 2017), written from the papers: ORB features,
//! tracking with a constant-velocity model and the local map, local mapping with local bundle
//! adjustment, keyframe culling, and the camera trajectory in TUM format.

pub mod config;
pub mod dense;
pub mod error;
pub mod frame;
pub mod geometry;
pub mod local_ba;
pub mod local_mapping;
pub mod map;
pub mod orb;
pub mod pose_opt;
pub mod ransac;
pub mod search;
pub mod system;
pub mod tracking;

pub use config::SlamConfig;
pub use error::SlamError;
pub use system::{Slam, SlamSummary};
pub use tracking::{FrameOutcome, TrackingState};
