//! matmap-model: ResNet backbones, the CAFN material classifier, baselines, the YOLO detector,
//! weight import and checkpoint folders.

pub mod yolo;
