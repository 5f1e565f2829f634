//! matmap's end-to-end jobs as library code, shared by the `matmap` commands: opening a sequence
//! ([`sequence`]), the map job that wires poses and detections into the semantic map
//! ([`map_job`]), SLAM with its dense cloud ([`slam_job`]), the demo's typed stages ([`demo`]), and with the
//! `rerun` feature the rerun recording of a map run (`rerun_log`). Progress goes to a
//! [`matmap_data::progress::ProgressSink`]; nothing here prints.

pub mod demo;
pub mod error;
pub mod map_job;
#[cfg(feature = "rerun")]
pub mod rerun_log;
pub mod sequence;
pub mod slam_job;

pub use error::{PipelineError, Result};
pub use map_job::{DetectionInput, MapJob, PoseInput};
pub use sequence::{OpenedSequence, SequenceInput, open_sequence};
