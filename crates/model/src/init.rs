//! Pretrained initialisation: a fresh network takes the weights of a pretrained file where the
//! two agree and keeps its fresh weights elsewhere. The paper starts the CAFN from ImageNet
//! ResNet-101 and the detector from COCO YOLOv5 (§IV); training here starts from any such file.
//!
//! Material models take a torchvision ResNet state dict into every backbone they have (both CAFN
//! branches; the one branch of a single-modality baseline). The depth branch's stem is adapted
//! to the depth encoding's channel count ([`crate::resnet::import`]); the fusion gates, the
//! cross-modal residuals and the classifier heads have no ImageNet counterpart and stay freshly
//! initialised. The detector path is [`crate::yolo::Yolo::init_from_yolov5`].

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::error::Result;
use crate::material::MaterialModel;
use crate::resnet::ResNet;

/// What a pretrained initialisation did; a training run writes it as `init.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InitReport {
    /// The weight file.
    pub file: PathBuf,
    /// `torchvision-resnet` or `yolov5`.
    pub layout: String,
    /// Modules that took the file's weights, with the number of tensors each took.
    pub loaded: Vec<LoadedPart>,
    /// Modules that kept their fresh initialisation.
    pub reinitialised: Vec<String>,
    /// Keys of the file that were left out on purpose (an ImageNet `fc`, BN step counters,
    /// a class head of another class count, anchor buffers).
    pub ignored: Vec<String>,
    /// Adaptations made on the way, in words (e.g. the depth stem rule).
    pub notes: Vec<String>,
}

/// One module that took pretrained weights.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LoadedPart {
    pub module: String,
    pub tensors: usize,
}

impl InitReport {
    /// Tensors loaded in total.
    pub fn tensors_loaded(&self) -> usize {
        self.loaded.iter().map(|p| p.tensors).sum()
    }
}

fn load_backbone(backbone: &mut ResNet, module: &str, path: &Path, report: &mut InitReport) -> Result<()> {
    let r = backbone.load_torchvision(path)?;
    if r.stem_averaged {
        let channels = backbone.conv1.weight.val().dims()[1];
        report.notes.push(format!(
            "{module}.conv1: the RGB stem filters averaged over their 3 input channels, copied to each of \
             the {channels} input channel(s)"
        ));
    }
    for key in r.ignored {
        if !report.ignored.contains(&key) {
            report.ignored.push(key);
        }
    }
    report.loaded.push(LoadedPart { module: module.to_string(), tensors: r.applied });
    Ok(())
}

impl MaterialModel {
    /// Initialises every backbone from a torchvision ResNet state dict (`.pth`, `.pt` or
    /// `.safetensors`). The file's ResNet must be the backbone config's (depth and width); any
    /// missing, unexpected or mis-shaped tensor is an error that lists them, and the model is
    /// then to be discarded.
    pub fn init_from_torchvision(&mut self, path: &Path) -> Result<InitReport> {
        let mut report = InitReport {
            file: path.to_path_buf(),
            layout: "torchvision-resnet".into(),
            loaded: Vec::new(),
            reinitialised: Vec::new(),
            ignored: Vec::new(),
            notes: Vec::new(),
        };
        let fresh: &[&str] = match self {
            MaterialModel::Cafn(m) => {
                load_backbone(&mut m.rgb, "rgb", path, &mut report)?;
                load_backbone(&mut m.depth, "depth", path, &mut report)?;
                &["gates", "residuals", "aux_heads", "head"]
            }
            MaterialModel::RgbOnly(m) => {
                load_backbone(&mut m.backbone, "backbone", path, &mut report)?;
                &["head"]
            }
            MaterialModel::DepthOnly(m) => {
                load_backbone(&mut m.backbone, "backbone", path, &mut report)?;
                &["head"]
            }
            MaterialModel::LateFusion(m) => {
                load_backbone(&mut m.rgb, "rgb", path, &mut report)?;
                load_backbone(&mut m.depth, "depth", path, &mut report)?;
                &["head"]
            }
            MaterialModel::LateFusionScores(m) => {
                load_backbone(&mut m.rgb.backbone, "rgb.backbone", path, &mut report)?;
                load_backbone(&mut m.depth.backbone, "depth.backbone", path, &mut report)?;
                &["rgb.head", "depth.head"]
            }
        };
        report.reinitialised = fresh.iter().map(|s| s.to_string()).collect();
        Ok(report)
    }
}
