//! The three convolution kernels against the definition, summed tap by tap in f64, over strides,
//! padding, dilation, rectangular inputs, batches smaller and larger than the thread pool, and
//! 1×1 (no im2col) layers.

use crate::{ConvGeometry, conv2d_forward, conv2d_input_grad, conv2d_weight_grad};

/// Calls `f(n, co, ci, i, j, oh, ow, x index)` for every tap that lands inside the image.
fn for_each_tap(g: &ConvGeometry, mut f: impl FnMut(usize, usize, usize, usize, usize, usize, usize, usize)) {
    let [h, w] = g.input;
    let [ho, wo] = g.output;
    let [kh, kw] = g.kernel;
    for n in 0..g.batch {
        for co in 0..g.channels_out {
            for ci in 0..g.channels_in {
                for i in 0..kh {
                    for j in 0..kw {
                        for oh in 0..ho {
                            for ow in 0..wo {
                                let ih =
                                    (oh * g.stride[0] + i * g.dilation[0]) as isize - g.padding[0] as isize;
                                let iw =
                                    (ow * g.stride[1] + j * g.dilation[1]) as isize - g.padding[1] as isize;
                                if ih < 0 || iw < 0 || ih >= h as isize || iw >= w as isize {
                                    continue;
                                }
                                let xi = ((n * g.channels_in + ci) * h + ih as usize) * w + iw as usize;
                                f(n, co, ci, i, j, oh, ow, xi);
                            }
                        }
                    }
                }
            }
        }
    }
}

fn values(len: usize, seed: u32) -> Vec<f32> {
    (0..len).map(|i| (((i as u32).wrapping_mul(2654435761) ^ seed) % 1000) as f32 / 500.0 - 1.0).collect()
}

fn assert_close(ours: &[f32], want: &[f64], what: &str, g: &ConvGeometry) {
    assert_eq!(ours.len(), want.len(), "{what} {g:?}: length");
    let scale = want.iter().fold(1.0f64, |m, v| m.max(v.abs()));
    let err = ours.iter().zip(want).fold(0.0f64, |m, (a, b)| m.max((*a as f64 - b).abs()));
    assert!(err <= 1e-5 * scale, "{what} {g:?}: max error {err} (scale {scale})");
}

fn check(g: ConvGeometry, with_bias: bool) {
    let [kh, kw] = g.kernel;
    let x = values(g.batch * g.image_in(), 7);
    let weight = values(g.channels_out * g.taps(), 3);
    let bias = values(g.channels_out, 5);
    let dy = values(g.batch * g.image_out(), 11);
    let (ho, wo) = (g.output[0], g.output[1]);
    let yi = |n: usize, co: usize, oh: usize, ow: usize| ((n * g.channels_out + co) * ho + oh) * wo + ow;
    let wi = |co: usize, ci: usize, i: usize, j: usize| ((co * g.channels_in + ci) * kh + i) * kw + j;

    let mut y = vec![0.0f64; g.batch * g.image_out()];
    if with_bias {
        for (k, v) in y.iter_mut().enumerate() {
            *v = bias[(k / g.pixels()) % g.channels_out] as f64;
        }
    }
    let (mut dx, mut dw) = (vec![0.0f64; x.len()], vec![0.0f64; weight.len()]);
    for_each_tap(&g, |n, co, ci, i, j, oh, ow, xi| {
        y[yi(n, co, oh, ow)] += x[xi] as f64 * weight[wi(co, ci, i, j)] as f64;
        dx[xi] += dy[yi(n, co, oh, ow)] as f64 * weight[wi(co, ci, i, j)] as f64;
        dw[wi(co, ci, i, j)] += dy[yi(n, co, oh, ow)] as f64 * x[xi] as f64;
    });
    assert_close(&conv2d_forward(&x, &weight, with_bias.then_some(&bias[..]), &g), &y, "forward", &g);
    assert_close(&conv2d_input_grad(&weight, &dy, &g), &dx, "input gradient", &g);
    assert_close(&conv2d_weight_grad(&x, &dy, &g), &dw, "weight gradient", &g);
}

fn out(input: usize, k: usize, s: usize, p: usize, d: usize) -> usize {
    (input + 2 * p - d * (k - 1) - 1) / s + 1
}

#[test]
fn kernels_match_the_definition() {
    for (batch, k, s, p, d, cin, cout, size, bias) in [
        (3, 3, 1, 1, 1, 4, 5, 9, true),
        (2, 3, 2, 1, 1, 3, 2, 10, false),
        (1, 3, 1, 2, 2, 2, 3, 8, false),
        (4, 1, 1, 0, 1, 6, 4, 7, true),
        (2, 1, 2, 0, 1, 3, 3, 9, false),
        (2, 7, 2, 3, 1, 3, 4, 15, false),
        (5, 3, 1, 4, 4, 2, 2, 11, true),
        (1, 1, 1, 0, 1, 5, 3, 6, false),
    ] {
        let g = ConvGeometry {
            batch,
            channels_in: cin,
            channels_out: cout,
            input: [size, size + 1],
            output: [out(size, k, s, p, d), out(size + 1, k, s, p, d)],
            kernel: [k, k],
            stride: [s, s],
            padding: [p, p],
            dilation: [d, d],
        };
        check(g, bias);
    }
}

/// The pool sizes the kernels split by: one thread (one worker, serial GEMM) and three threads
/// with fewer and more images than threads.
#[test]
fn kernels_agree_across_thread_counts() {
    for threads in [1, 3] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
        pool.install(|| {
            for batch in [1, 2, 5] {
                let g = ConvGeometry {
                    batch,
                    channels_in: 3,
                    channels_out: 4,
                    input: [8, 8],
                    output: [8, 8],
                    kernel: [3, 3],
                    stride: [1, 1],
                    padding: [1, 1],
                    dilation: [1, 1],
                };
                check(g, true);
            }
        });
    }
}
