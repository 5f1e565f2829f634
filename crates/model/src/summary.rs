//! `matmap model summary`: layers with their output shapes (from one forward pass on a single
//! zero crop) and parameter counts in total, per branch and per fusion gate.

use burn::tensor::{Device, Tensor};
use serde::Serialize;

use crate::error::Result;
use crate::material::{MaterialModel, MaterialModelConfig};
use crate::params::count_params;
use crate::resnet::ResNet;

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LayerSummary {
    pub name: String,
    pub output_shape: Vec<usize>,
    pub params: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelSummary {
    pub architecture: String,
    pub backbone: String,
    pub input_rgb: Vec<usize>,
    pub input_depth: Vec<usize>,
    pub total_params: usize,
    /// RGB branch backbone (0 for depth-only).
    pub backbone_params: usize,
    /// Depth branch backbone (0 for RGB-only).
    pub depth_backbone_params: usize,
    /// One entry per CAFN fusion gate, levels 1…5 (empty for baselines).
    pub gate_params: Vec<usize>,
    /// Cross-modal residual projections of the cascade.
    pub cascade_params: usize,
    /// Final and deep-supervision heads.
    pub head_params: usize,
    pub layers: Vec<LayerSummary>,
}

fn backbone_layers(prefix: &str, net: &ResNet, x: Tensor<4>, layers: &mut Vec<LayerSummary>) {
    let stem = count_params(&net.conv1) + count_params(&net.bn1);
    let stages = [&net.layer1, &net.layer2, &net.layer3, &net.layer4];
    let params = std::iter::once(stem).chain(stages.iter().map(|s| s.iter().map(count_params).sum()));
    let names = ["stem (F1)", "layer1 (F2)", "layer2 (F3)", "layer3 (F4)", "layer4 (F5)"];
    for ((f, p), n) in net.features(x).levels.into_iter().zip(params).zip(names) {
        layers.push(LayerSummary {
            name: format!("{prefix}.{n}"),
            output_shape: f.dims().to_vec(),
            params: p,
        });
    }
}

/// Builds the configured model on `device` and describes it.
pub fn summarize(config: &MaterialModelConfig, device: &Device) -> Result<ModelSummary> {
    let model = config.init(device)?;
    let s = config.input.crop_size;
    let rgb = Tensor::<4>::zeros([1, 3, s, s], device);
    let depth = Tensor::<4>::zeros([1, config.input.depth_channels, s, s], device);
    let mut layers = Vec::new();
    let (mut backbone_params, mut depth_backbone_params, mut cascade_params) = (0, 0, 0);
    let mut gate_params = Vec::new();
    let head_params;
    match &model {
        MaterialModel::Cafn(m) => {
            backbone_layers("rgb", &m.rgb, rgb.clone(), &mut layers);
            backbone_layers("depth", &m.depth, depth.clone(), &mut layers);
            backbone_params = count_params(&m.rgb);
            depth_backbone_params = count_params(&m.depth);
            let out = m.forward(rgb.clone(), depth.clone());
            for (i, (g, l)) in m.gates.iter().zip(&out.levels).enumerate() {
                gate_params.push(count_params(g));
                let res = i.checked_sub(1).and_then(|j| m.residuals.get(j)).map_or(0, count_params);
                layers.push(LayerSummary {
                    name: format!("fusion.gate{} (+cascade)", i + 1),
                    output_shape: l.fused.dims().to_vec(),
                    params: count_params(g) + res,
                });
            }
            cascade_params = m.residuals.iter().map(count_params).sum();
            for (i, (h, a)) in m.aux_heads.iter().zip(&out.aux_logits).enumerate() {
                layers.push(LayerSummary {
                    name: format!("aux_head{}", i + 1),
                    output_shape: a.dims().to_vec(),
                    params: count_params(h),
                });
            }
            head_params = count_params(&m.head) + m.aux_heads.iter().map(count_params).sum::<usize>();
        }
        MaterialModel::RgbOnly(m) => {
            backbone_layers("rgb", &m.backbone, rgb.clone(), &mut layers);
            backbone_params = count_params(&m.backbone);
            head_params = count_params(&m.head);
        }
        MaterialModel::DepthOnly(m) => {
            backbone_layers("depth", &m.backbone, depth.clone(), &mut layers);
            depth_backbone_params = count_params(&m.backbone);
            head_params = count_params(&m.head);
        }
        MaterialModel::LateFusion(m) => {
            backbone_layers("rgb", &m.rgb, rgb.clone(), &mut layers);
            backbone_layers("depth", &m.depth, depth.clone(), &mut layers);
            backbone_params = count_params(&m.rgb);
            depth_backbone_params = count_params(&m.depth);
            head_params = count_params(&m.head);
        }
        MaterialModel::LateFusionScores(m) => {
            backbone_layers("rgb", &m.rgb.backbone, rgb.clone(), &mut layers);
            backbone_layers("depth", &m.depth.backbone, depth.clone(), &mut layers);
            backbone_params = count_params(&m.rgb.backbone);
            depth_backbone_params = count_params(&m.depth.backbone);
            head_params = count_params(&m.rgb.head) + count_params(&m.depth.head);
        }
    }
    let final_head = match &model {
        MaterialModel::Cafn(m) => count_params(&m.head),
        _ => head_params,
    };
    let logits = model.forward(rgb, depth).logits;
    layers.push(LayerSummary {
        name: "head".into(),
        output_shape: logits.dims().to_vec(),
        params: final_head,
    });
    Ok(ModelSummary {
        architecture: config.arch.name().to_string(),
        backbone: format!(
            "{:?} x{} {}",
            config.backbone.depth,
            config.backbone.width_multiplier,
            if config.backbone.dilated { "dilated" } else { "plain" }
        )
        .to_lowercase(),
        input_rgb: vec![1, 3, s, s],
        input_depth: vec![1, config.input.depth_channels, s, s],
        total_params: count_params(&model),
        backbone_params,
        depth_backbone_params,
        gate_params,
        cascade_params,
        head_params,
        layers,
    })
}

impl ModelSummary {
    /// Human-readable table.
    pub fn to_text(&self) -> String {
        let mut out = format!(
            "{} on {} backbone, input rgb {:?} depth {:?}\n\n{:<28} {:<22} {:>12}\n",
            self.architecture,
            self.backbone,
            self.input_rgb,
            self.input_depth,
            "layer",
            "output shape",
            "params"
        );
        for l in &self.layers {
            out += &format!("{:<28} {:<22} {:>12}\n", l.name, format!("{:?}", l.output_shape), l.params);
        }
        out += &format!("\ntotal parameters        {:>12}\n", self.total_params);
        out += &format!("rgb backbone            {:>12}\n", self.backbone_params);
        out += &format!("depth backbone          {:>12}\n", self.depth_backbone_params);
        for (i, g) in self.gate_params.iter().enumerate() {
            out += &format!("fusion gate {}           {:>12}\n", i + 1, g);
        }
        if !self.gate_params.is_empty() {
            out += &format!("cascade projections     {:>12}\n", self.cascade_params);
        }
        out += &format!("heads                   {:>12}\n", self.head_params);
        out
    }
}
