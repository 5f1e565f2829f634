//! The YOLOv5 PAN neck (yolov5*.yaml head layers 10–23): a top-down path (1×1 lateral `Conv`,
//! nearest 2× upsample, concat with the backbone level, `C3` without shortcut) followed by a
//! bottom-up path (3×3/2 `Conv`, concat with the top-down lateral, `C3`). This is the feature
//! pyramid the paper credits for detecting small and large objects in one image (§III-A).

use burn::module::Module;
use burn::nn::interpolate::{Interpolate2d, Interpolate2dConfig, InterpolateMode};
use burn::tensor::{Device, Tensor};

use super::backbone::BackboneFeatures;
use super::c3::{C3, C3Config};
use super::config::YoloConfig;
use super::conv::{BnSettings, Conv, ConvConfig};

/// Neck outputs fed to the three detection heads.
#[derive(Debug, Clone)]
pub struct NeckFeatures {
    /// Layer 17, stride 8 (small objects).
    pub n3: Tensor<4>,
    /// Layer 20, stride 16.
    pub n4: Tensor<4>,
    /// Layer 23, stride 32 (large objects).
    pub n5: Tensor<4>,
}

/// Path-aggregation neck.
#[derive(Module, Debug)]
pub struct Pan {
    /// Layer 10: 1×1 lateral on P5.
    pub lateral5: Conv,
    /// Layer 13: C3 on cat(up(lateral5), P4).
    pub td4: C3,
    /// Layer 14: 1×1 lateral on the P4 top-down feature.
    pub lateral4: Conv,
    /// Layer 17: C3 on cat(up(lateral4), P3) → stride-8 output.
    pub td3: C3,
    /// Layer 18: 3×3/2 down-sampling of the stride-8 output.
    pub down3: Conv,
    /// Layer 20: C3 on cat(down3, lateral4) → stride-16 output.
    pub bu4: C3,
    /// Layer 21: 3×3/2 down-sampling of the stride-16 output.
    pub down4: Conv,
    /// Layer 23: C3 on cat(down4, lateral5) → stride-32 output.
    pub bu5: C3,
    /// Nearest-neighbour 2× upsampling (layers 11 and 15).
    pub upsample: Interpolate2d,
}

impl Pan {
    /// Builds the neck for `config`.
    pub fn new(config: &YoloConfig, device: &Device) -> Self {
        let bn = BnSettings::new().with_eps(config.bn_eps).with_momentum(config.bn_momentum);
        let w = |c| config.width(c);
        let conv =
            |c1, c2, k, s| ConvConfig::new(c1, c2).with_kernel(k).with_stride(s).with_bn(bn).init(device);
        let c3 = |c1, c2| {
            C3Config::new(c1, c2).with_n(config.depth(3)).with_shortcut(false).with_bn(bn).init(device)
        };
        Self {
            lateral5: conv(w(1024), w(512), 1, 1),
            td4: c3(2 * w(512), w(512)),
            lateral4: conv(w(512), w(256), 1, 1),
            td3: c3(2 * w(256), w(256)),
            down3: conv(w(256), w(256), 3, 2),
            bu4: c3(2 * w(256), w(512)),
            down4: conv(w(512), w(512), 3, 2),
            bu5: c3(2 * w(512), w(1024)),
            upsample: Interpolate2dConfig::new()
                .with_scale_factor(Some([2.0, 2.0]))
                .with_mode(InterpolateMode::Nearest)
                .init(),
        }
    }

    /// Top-down then bottom-up aggregation of the backbone levels.
    pub fn forward(&self, f: BackboneFeatures) -> NeckFeatures {
        let l5 = self.lateral5.forward(f.p5);
        let t4 = self.td4.forward(Tensor::cat(vec![self.upsample.forward(l5.clone()), f.p4], 1));
        let l4 = self.lateral4.forward(t4);
        let n3 = self.td3.forward(Tensor::cat(vec![self.upsample.forward(l4.clone()), f.p3], 1));
        let n4 = self.bu4.forward(Tensor::cat(vec![self.down3.forward(n3.clone()), l4], 1));
        let n5 = self.bu5.forward(Tensor::cat(vec![self.down4.forward(n4.clone()), l5], 1));
        NeckFeatures { n3, n4, n5 }
    }
}
