//! The weight gradient of a 2-D convolution as one GEMM per image:
//! `∂L/∂W[co, (ci, i, j)] = Σ_n Σ_p ∂L/∂Y[n, co, p] · X̂_n[(ci, i, j), p]`, where `X̂_n` is the
//! im2col matrix of image `n`. Burn's generic rule instead runs a second convolution with batch
//! and channels swapped, which on the CPU backend costs about half of a ResNet training step
//! (docs/performance.md).

use rayon::prelude::*;

use crate::gemm::{Operand, gemm};
use crate::im2col::im2col;
use crate::scratch::with_scratch;
use crate::{ConvGeometry, split_images};

/// `∂L/∂W` (`[C_out, C_in, k_h, k_w]`, row-major) from the input `x` (`[N, C_in, H, W]`) and the
/// output gradient `dy` (`[N, C_out, H_o, W_o]`), both contiguous. Images are split over the rayon
/// pool, each worker accumulating its own partial gradient; with fewer images than workers the
/// GEMM itself is parallel.
pub fn conv2d_weight_grad(x: &[f32], dy: &[f32], g: &ConvGeometry) -> Vec<f32> {
    let (taps, pixels, cout) = (g.taps(), g.pixels(), g.channels_out);
    let (image_in, image_out) = (g.image_in(), g.image_out());
    assert_eq!(x.len(), g.batch * image_in, "conv2d weight gradient: input size");
    assert_eq!(dy.len(), g.batch * image_out, "conv2d weight gradient: output-gradient size");
    let (workers, per_worker, gemm_threads) = split_images(g.batch);
    let partial = |images: std::ops::Range<usize>| {
        let mut dw = vec![0.0f32; cout * taps];
        with_scratch(if g.is_pointwise() { 0 } else { taps * pixels }, |cols| {
            for n in images {
                let xn = &x[n * image_in..(n + 1) * image_in];
                let dyn_ = &dy[n * image_out..(n + 1) * image_out];
                let rhs = if g.is_pointwise() {
                    xn
                } else {
                    im2col(xn, g, cols);
                    &*cols
                };
                let (lhs, rhs) = (Operand::new(dyn_, pixels), Operand::new(rhs, pixels).t());
                gemm(&mut dw, true, lhs, rhs, gemm_threads);
            }
        });
        dw
    };
    let mut parts: Vec<Vec<f32>> = (0..workers)
        .into_par_iter()
        .map(|w| partial(w * per_worker..((w + 1) * per_worker).min(g.batch)))
        .collect();
    let mut total = parts.swap_remove(0);
    for p in parts {
        total.iter_mut().zip(p).for_each(|(t, v)| *t += v);
    }
    total
}
