//! matmap-train: training loops, cross-validation, metrics, reports, TensorBoard logging and ONNX export.

pub mod error;
pub mod metrics;
pub mod report;

pub use error::{Result, TrainError};
pub mod tensorboard;
