//! matmap-model: ResNet backbones, the CAFN material classifier, baselines, the YOLO detector,
//! weight import and checkpoint folders (docs/model.md).

pub mod backend;
pub mod baselines;
pub mod cafn;
pub mod checkpoint;
pub mod conv2d;
pub mod error;
pub mod head;
pub mod init;
pub mod material;
pub mod params;
pub mod resnet;
pub mod summary;
pub mod yolo;

pub use backend::BackendKind;
pub use error::{ModelError, Result};
pub use init::{InitReport, LoadedPart};
pub use material::{Architecture, MaterialModel, MaterialModelConfig, MaterialOutput, Prediction};
