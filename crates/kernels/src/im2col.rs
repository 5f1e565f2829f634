//! im2col and its adjoint col2im: the matrix view of a convolution's input that turns it into a
//! GEMM (one row per input channel and kernel tap, one column per output pixel).

use crate::ConvGeometry;

/// im2col of one image `x` (`[C, H, W]`, contiguous) into `cols` (`[C·k_h·k_w, H_o·W_o]`);
/// taps that fall in the padding are zero.
pub fn im2col(x: &[f32], g: &ConvGeometry, cols: &mut [f32]) {
    let [h, w] = g.input;
    let [ho, wo] = g.output;
    let [kh, kw] = g.kernel;
    let [sh, sw] = g.stride;
    let [ph, pw] = g.padding;
    let [dh, dw] = g.dilation;
    for (row, out) in cols.chunks_exact_mut(ho * wo).enumerate() {
        let c = row / (kh * kw);
        let i = (row / kw) % kh;
        let j = row % kw;
        let plane = &x[c * h * w..(c + 1) * h * w];
        for (oh, out_row) in out.chunks_exact_mut(wo).enumerate() {
            let ih = (oh * sh + i * dh) as isize - ph as isize;
            if ih < 0 || ih >= h as isize {
                out_row.fill(0.0);
                continue;
            }
            let src = &plane[ih as usize * w..(ih as usize + 1) * w];
            let offset = (j * dw) as isize - pw as isize;
            if sw == 1 {
                // contiguous run of the input row, zero where it leaves the image
                let first = (-offset).clamp(0, wo as isize) as usize;
                let last = (w as isize - offset).clamp(first as isize, wo as isize) as usize;
                out_row[..first].fill(0.0);
                let start = (first as isize + offset) as usize;
                out_row[first..last].copy_from_slice(&src[start..start + (last - first)]);
                out_row[last..].fill(0.0);
            } else {
                for (ow, v) in out_row.iter_mut().enumerate() {
                    let iw = (ow * sw) as isize + offset;
                    *v = if iw < 0 || iw >= w as isize { 0.0 } else { src[iw as usize] };
                }
            }
        }
    }
}

/// The adjoint of [`im2col`]: adds every column entry back onto the input pixel it was read
/// from (`x` is `[C, H, W]` and is accumulated into, not overwritten); padding taps are dropped.
pub fn col2im(cols: &[f32], g: &ConvGeometry, x: &mut [f32]) {
    let [h, w] = g.input;
    let [ho, wo] = g.output;
    let [kh, kw] = g.kernel;
    let [sh, sw] = g.stride;
    let [ph, pw] = g.padding;
    let [dh, dw] = g.dilation;
    for (row, col) in cols.chunks_exact(ho * wo).enumerate() {
        let c = row / (kh * kw);
        let i = (row / kw) % kh;
        let j = row % kw;
        let plane = &mut x[c * h * w..(c + 1) * h * w];
        for (oh, col_row) in col.chunks_exact(wo).enumerate() {
            let ih = (oh * sh + i * dh) as isize - ph as isize;
            if ih < 0 || ih >= h as isize {
                continue;
            }
            let dst = &mut plane[ih as usize * w..(ih as usize + 1) * w];
            let offset = (j * dw) as isize - pw as isize;
            if sw == 1 {
                let first = (-offset).clamp(0, wo as isize) as usize;
                let last = (w as isize - offset).clamp(first as isize, wo as isize) as usize;
                let start = (first as isize + offset) as usize;
                dst[start..start + (last - first)]
                    .iter_mut()
                    .zip(&col_row[first..last])
                    .for_each(|(d, v)| *d += v);
            } else {
                for (ow, v) in col_row.iter().enumerate() {
                    let iw = (ow * sw) as isize + offset;
                    if iw >= 0 && iw < w as isize {
                        dst[iw as usize] += v;
                    }
                }
            }
        }
    }
}
