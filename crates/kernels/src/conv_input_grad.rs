//! The input gradient of a 2-D convolution as one GEMM per image and its col2im,
//! `∂L/∂X_n = col2im(Wᵀ · ∂L/∂Y_n)` (for a 1×1 stride-1 convolution the GEMM alone).

use rayon::prelude::*;

use crate::gemm::{Operand, gemm};
use crate::im2col::col2im;
use crate::scratch::with_scratch;
use crate::{ConvGeometry, split_images};

/// `∂L/∂x` (`[N, C_in, H, W]`) from the weight (`[C_out, C_in, k_h, k_w]`) and the output
/// gradient `dy` (`[N, C_out, H_o, W_o]`), both contiguous.
pub fn conv2d_input_grad(weight: &[f32], dy: &[f32], g: &ConvGeometry) -> Vec<f32> {
    let (taps, pixels, cout) = (g.taps(), g.pixels(), g.channels_out);
    let (image_in, image_out) = (g.image_in(), g.image_out());
    assert_eq!(weight.len(), cout * taps, "conv2d input gradient: weight size");
    assert_eq!(dy.len(), g.batch * image_out, "conv2d input gradient: output-gradient size");
    let mut dx = vec![0.0f32; g.batch * image_in];
    if dx.is_empty() {
        return dx;
    }
    let (_, per_worker, gemm_threads) = split_images(g.batch);
    let wt = Operand::new(weight, taps).t();
    dx.par_chunks_mut(per_worker * image_in).enumerate().for_each(|(w, out)| {
        with_scratch(if g.is_pointwise() { 0 } else { taps * pixels }, |cols| {
            for (i, dxn) in out.chunks_exact_mut(image_in).enumerate() {
                let n = w * per_worker + i;
                let dyn_ = Operand::new(&dy[n * image_out..(n + 1) * image_out], pixels);
                if g.is_pointwise() {
                    gemm(dxn, false, wt, dyn_, gemm_threads);
                } else {
                    gemm(cols, false, wt, dyn_, gemm_threads);
                    col2im(cols, g, dxn);
                }
            }
        })
    });
    dx
}
