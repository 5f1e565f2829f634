//! matmap-train: training loops, cross-validation, metrics, reports, TensorBoard logging and ONNX export.

pub mod checkpointer;
pub mod config;
pub mod cv;
pub mod data;
pub mod detection_metrics;
pub mod detector;
pub mod dry_run;
pub mod early_stopping;
pub mod epoch_table;
pub mod error;
pub mod evaluate;
pub mod export;
pub mod learner;
pub mod metrics;
pub mod onnx_batch;
pub mod onnx_names;
pub mod progress;
mod protowire;
pub mod report;
pub mod run_identity;
pub mod tensorboard;
pub mod train;

pub use config::TrainConfig;
pub use error::{Result, TrainError};
pub use train::{TrainOptions, TrainSummary, train, train_on};
