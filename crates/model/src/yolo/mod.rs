//! A YOLOv5-style object detector in Burn (paper §III-A, the OBJ stage): YOLOv5 v6 structure
//! (Conv/C3/SPPF CSP-Darknet backbone, PAN neck, three-scale Detect head with three anchors per
//! scale), YOLOv5 box decoding, class-aware NMS, the YOLOv5 training loss (anchor matching with
//! neighbour cells, CIoU, IoU-weighted objectness, BCE classes) and a YOLO text-layout dataset
//! reader.
//!
//! ```text
//! images [N,3,S,S] ─► CspDarknet ─► P3/8, P4/16, P5/32 ─► Pan ─► Detect ─► [N,3,S/s,S/s,5+C] ×3
//!                                                                         ├─► decode + nms ─► boxes
//!                                                                         └─► YoloLoss (training)
//! ```

pub mod anchors;
pub mod backbone;
pub mod batch;
pub mod bottleneck;
pub mod c3;
pub mod checkpoint;
pub mod ciou;
pub mod config;
pub mod conv;
pub mod dataset;
pub mod decode;
pub mod error;
pub mod head;
mod infer;
pub mod loss;
pub mod model;
pub mod neck;
pub mod nms;
pub mod sppf;
mod sync;
pub mod targets;
pub mod weights;

#[cfg(test)]
mod tests;

pub use anchors::AnchorSet;
pub use batch::{DetectionBatch, DetectionBatcher, DetectionItem, LabelBox, Letterbox, TargetBox};
pub use checkpoint::{DetectorMeta, detect_image, detect_images, is_detector_checkpoint};
pub use config::{STRIDES, YoloConfig};
pub use dataset::YoloDataset;
pub use decode::{DetectedBox, decode};
pub use error::YoloError;
pub use loss::{YoloLoss, YoloLossConfig, YoloLossOutput};
pub use model::Yolo;
pub use nms::{NmsConfig, box_iou, nms};
pub use weights::ImportReport;
