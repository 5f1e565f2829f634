//! 2-D convolution for every model here. On the flex CPU backend its forward, input gradient and
//! weight gradient are matmap's im2col + one-GEMM-per-image kernels (`matmap_kernels`) instead of
//! flex's convolution and Burn's generic gradient rules; elsewhere it is
//! `burn::nn::conv::Conv2d::forward`. Same outputs, same gradients (docs/performance.md).

mod autodiff;
mod extension;

use burn::backend::ops::ConvOptions;
use burn::backend::{Dispatch, DispatchDevice};
use burn::nn::PaddingConfig2d;
use burn::nn::conv::Conv2d;
use burn::tensor::{Device, Tensor};

pub use extension::Conv2dBackend;

/// Whether `device` (with or without autodiff) runs on flex, the backend the extension serves.
fn on_flex(device: &Device) -> bool {
    matches!(device.clone().without_autodiff().as_dispatch(), DispatchDevice::Flex(_))
}

/// `conv.forward(x)`, on matmap's kernels where the device is flex.
pub fn conv2d(conv: &Conv2d, x: Tensor<4>) -> Tensor<4> {
    let padding = match conv.padding {
        PaddingConfig2d::Valid => [(0, 0), (0, 0)],
        PaddingConfig2d::Explicit(top, left, bottom, right) => [(top, bottom), (left, right)],
        // "same" depends on the input size; none of our models uses it
        PaddingConfig2d::Same => return conv.forward(x),
    };
    if !on_flex(&x.device()) || conv.groups != 1 {
        return conv.forward(x);
    }
    let options = ConvOptions::new_with_padding(conv.stride, padding, conv.dilation, conv.groups);
    let (x, weight) = (x.into_dispatch(), conv.weight.val().into_dispatch());
    let out = match &conv.bias {
        Some(b) => {
            <Dispatch as Conv2dBackend>::conv2d_bias_own_grad(x, weight, b.val().into_dispatch(), options)
        }
        None => <Dispatch as Conv2dBackend>::conv2d_own_grad(x, weight, options),
    };
    Tensor::from_dispatch(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::module::Module;
    use burn::nn::conv::Conv2dConfig;
    use burn::tensor::{Distribution, Tensor};

    fn max_rel(a: Tensor<4>, b: Tensor<4>) -> f32 {
        let scale = b.clone().abs().max().into_scalar::<f32>().max(1e-6);
        (a - b).abs().max().into_scalar::<f32>() / scale
    }

    /// Forward output and the gradients of input, weight and bias agree with Burn's `Conv2d`
    /// on the autodiff flex device, across stride, dilation, padding and bias.
    #[test]
    fn same_output_and_gradients_as_burn_conv2d() {
        let device = Device::flex().autodiff();
        assert!(on_flex(&device), "the extension serves the autodiff flex device");
        for (k, stride, dilation, pad, bias) in [
            (3, 1, 1, 1, true),
            (3, 2, 1, 1, false),
            (3, 1, 2, 2, false),
            (1, 1, 1, 0, true),
            (1, 2, 1, 0, false),
            (7, 2, 1, 3, false),
        ] {
            let conv = Conv2dConfig::new([5, 6], [k, k])
                .with_stride([stride, stride])
                .with_dilation([dilation, dilation])
                .with_padding(PaddingConfig2d::Explicit(pad, pad, pad, pad))
                .with_bias(bias)
                .init(&device);
            let x =
                Tensor::<4>::random([3, 5, 13, 11], Distribution::Normal(0.0, 1.0), &device).require_grad();
            let target =
                Tensor::<4>::random(conv.forward(x.clone()).dims(), Distribution::Normal(0.0, 1.0), &device);
            let run = |ours: bool| {
                let y = if ours { conv2d(&conv, x.clone()) } else { conv.forward(x.clone()) };
                let grads = (y.clone() * target.clone()).sum().backward();
                let dx = x.grad(&grads).expect("input gradient");
                let dw = conv.weight.val().grad(&grads).expect("weight gradient");
                let db = conv.bias.as_ref().map(|b| b.val().grad(&grads).expect("bias gradient"));
                (y.inner(), dx, dw, db)
            };
            let (y0, dx0, dw0, db0) = run(false);
            let (y1, dx1, dw1, db1) = run(true);
            let case = format!("k {k} stride {stride} dilation {dilation} pad {pad} bias {bias}");
            assert!(max_rel(y1, y0) < 1e-5, "{case}: output");
            assert!(max_rel(dx1, dx0) < 1e-5, "{case}: input gradient");
            assert!(max_rel(dw1, dw0) < 1e-4, "{case}: weight gradient");
            if let (Some(a), Some(b)) = (db1, db0) {
                assert!(max_rel(a.unsqueeze::<4>(), b.unsqueeze::<4>()) < 1e-5, "{case}: bias gradient");
            }
            // inference: the plain flex device takes the same kernels without the autodiff node
            let plain = conv.valid();
            let xp = x.clone().inner();
            assert!(
                max_rel(conv2d(&plain, xp.clone()), plain.forward(xp)) < 1e-5,
                "{case}: inference output"
            );
        }
    }
}
