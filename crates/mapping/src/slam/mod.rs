//! ORB-SLAM2-style RGB-D SLAM (Mur-Artal & Tardós 2017), written from the papers: ORB features,
//! tracking with a constant-velocity model and the local map, local mapping with local bundle
//! adjustment, keyframe culling, and the camera trajectory in TUM format.

pub mod config;
pub mod error;
pub mod orb;

pub use config::SlamConfig;
pub use error::SlamError;
