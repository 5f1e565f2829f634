//! The forward 2-D convolution as one GEMM per image, `Y_n = W · X̂_n (+ b)`, with `W` viewed as
//! `[C_out, C_in·k_h·k_w]` and `X̂_n` the im2col matrix of image `n` (the image itself for a 1×1
//! stride-1 convolution). Images are split over the rayon pool, each worker with its own im2col
//! buffer; with fewer images than workers the GEMM itself is parallel.

use rayon::prelude::*;

use crate::gemm::{Operand, gemm};
use crate::im2col::im2col;
use crate::scratch::with_scratch;
use crate::{ConvGeometry, split_images};

/// `conv2d(x, weight) + bias` (`x`: `[N, C_in, H, W]`, `weight`: `[C_out, C_in, k_h, k_w]`,
/// `bias`: `[C_out]`, all contiguous); returns `[N, C_out, H_o, W_o]`.
pub fn conv2d_forward(x: &[f32], weight: &[f32], bias: Option<&[f32]>, g: &ConvGeometry) -> Vec<f32> {
    let (taps, pixels, cout) = (g.taps(), g.pixels(), g.channels_out);
    let (image_in, image_out) = (g.image_in(), g.image_out());
    assert_eq!(x.len(), g.batch * image_in, "conv2d: input size");
    assert_eq!(weight.len(), cout * taps, "conv2d: weight size");
    if let Some(b) = bias {
        assert_eq!(b.len(), cout, "conv2d: bias size");
    }
    let mut y = vec![0.0f32; g.batch * image_out];
    if y.is_empty() {
        return y;
    }
    let (_, per_worker, gemm_threads) = split_images(g.batch);
    y.par_chunks_mut(per_worker * image_out).enumerate().for_each(|(w, out)| {
        with_scratch(if g.is_pointwise() { 0 } else { taps * pixels }, |cols| {
            for (i, yn) in out.chunks_exact_mut(image_out).enumerate() {
                let n = w * per_worker + i;
                let xn = &x[n * image_in..(n + 1) * image_in];
                let rhs = if g.is_pointwise() {
                    xn
                } else {
                    im2col(xn, g, cols);
                    &*cols
                };
                if let Some(b) = bias {
                    yn.chunks_exact_mut(pixels).zip(b).for_each(|(row, v)| row.fill(*v));
                }
                gemm(yn, bias.is_some(), Operand::new(weight, taps), Operand::new(rhs, pixels), gemm_threads);
            }
        })
    });
    y
}
