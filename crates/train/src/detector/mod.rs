//! Training the YOLO detector (paper §III-A's OBJ stage) on a YOLO text-layout dataset,
//! e.g. the one `matmap synth --parts yolo` writes.
//!
//! Why a hand-written loop and not burn-train's `SupervisedTraining` + `Learner` (which the
//! material models use): burn-train's validation pass only sees per-batch outputs and averages
//! per-batch metric values, while mAP needs every detection of the whole split ranked together
//! after NMS; and its epoch loop has no hook to run such a pass between epochs. Wrapping mAP as a
//! burn-train metric would mean a metric that hoards all detections in its state and reports a
//! fake per-batch value. The loop here is short, and it reuses the project's pieces: the
//! TensorBoard logger, burn-train's atomic checkpointer for the model and optimiser records,
//! the progress renderer (driven through burn-train's `TrainingProgressLogger` trait) and
//! burn-optim's Adam/AdamW with gradient clipping. The LR schedule is a pure function of the
//! iteration, so resuming needs no scheduler record.
//!
//! ```text
//! YOLO folder ─► letterbox (cached) ─► shuffle(seed, epoch) ─► flip + HSV(seed, epoch, image)
//!   ─► Yolo::forward ─► YoloLoss ─► backward ─► Adam(W) step at lr(iteration)
//!   ─► per epoch: validation mAP, TensorBoard, checkpoint/{model,optim}-e.bpk + state-e.json
//!   ─► model/ (detector checkpoint), report.md, summary.json
//! ```

pub mod augment;
pub mod config;
pub mod data;
pub mod evaluate;
pub mod export;
pub mod report;
pub mod schedule;
pub mod train;

pub use config::{DETECTION_TASK, DetectorTrainConfig, task_of};
pub use train::{DetectorTrainOptions, DetectorTrainSummary, train_detector};
