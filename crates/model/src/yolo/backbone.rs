//! The YOLOv5 v6 CSP-Darknet backbone (yolov5*.yaml layers 0–9): a 6×6/2 stem, four stride-2
//! `Conv` + `C3` stages and `SPPF`. It returns P3/8, P4/16 and P5/32 for the PAN neck.

use burn::module::Module;
use burn::tensor::{Device, Tensor};

use super::c3::{C3, C3Config};
use super::config::YoloConfig;
use super::conv::{BnSettings, Conv, ConvConfig};
use super::sppf::{Sppf, SppfConfig};

/// Backbone features at strides 8, 16 and 32.
#[derive(Debug, Clone)]
pub struct BackboneFeatures {
    /// Stride 8 (layer 4).
    pub p3: Tensor<4>,
    /// Stride 16 (layer 6).
    pub p4: Tensor<4>,
    /// Stride 32 (layer 9, after SPPF).
    pub p5: Tensor<4>,
}

/// CSP-Darknet53 as in YOLOv5 v6; channel and repeat counts follow the config's multiples.
#[derive(Module, Debug)]
pub struct CspDarknet {
    /// Layer 0: Conv 6×6, stride 2, padding 2 (replaces v5's Focus).
    pub stem: Conv,
    /// Layer 1: Conv 3×3/2 → P2/4.
    pub down2: Conv,
    /// Layer 2: C3 ×3.
    pub c3_2: C3,
    /// Layer 3: Conv 3×3/2 → P3/8.
    pub down3: Conv,
    /// Layer 4: C3 ×6.
    pub c3_3: C3,
    /// Layer 5: Conv 3×3/2 → P4/16.
    pub down4: Conv,
    /// Layer 6: C3 ×9.
    pub c3_4: C3,
    /// Layer 7: Conv 3×3/2 → P5/32.
    pub down5: Conv,
    /// Layer 8: C3 ×3.
    pub c3_5: C3,
    /// Layer 9: SPPF, kernel 5.
    pub sppf: Sppf,
}

impl CspDarknet {
    /// Builds the backbone for `config` (3-channel RGB input).
    pub fn new(config: &YoloConfig, device: &Device) -> Self {
        let bn = BnSettings::new().with_eps(config.bn_eps).with_momentum(config.bn_momentum);
        let w = |c| config.width(c);
        let down = |c1, c2| ConvConfig::new(c1, c2).with_kernel(3).with_stride(2).with_bn(bn).init(device);
        let c3 = |c: usize, n| C3Config::new(c, c).with_n(config.depth(n)).with_bn(bn).init(device);
        Self {
            stem: ConvConfig::new(3, w(64))
                .with_kernel(6)
                .with_stride(2)
                .with_padding(Some(2))
                .with_bn(bn)
                .init(device),
            down2: down(w(64), w(128)),
            c3_2: c3(w(128), 3),
            down3: down(w(128), w(256)),
            c3_3: c3(w(256), 6),
            down4: down(w(256), w(512)),
            c3_4: c3(w(512), 9),
            down5: down(w(512), w(1024)),
            c3_5: c3(w(1024), 3),
            sppf: SppfConfig::new(w(1024), w(1024)).with_bn(bn).init(device),
        }
    }

    /// `[N, 3, S, S]` → P3 `[N, w(256), S/8, S/8]`, P4 `[.., w(512), S/16, ..]`,
    /// P5 `[.., w(1024), S/32, ..]`.
    pub fn forward(&self, x: Tensor<4>) -> BackboneFeatures {
        let x = self.c3_2.forward(self.down2.forward(self.stem.forward(x)));
        let p3 = self.c3_3.forward(self.down3.forward(x));
        let p4 = self.c3_4.forward(self.down4.forward(p3.clone()));
        let p5 = self.sppf.forward(self.c3_5.forward(self.down5.forward(p4.clone())));
        BackboneFeatures { p3, p4, p5 }
    }
}
