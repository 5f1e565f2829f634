//! matmap-kernels: CPU compute kernels that Burn's CPU backend lacks, on plain `f32` slices, so
//! they build without the network stack and are optimised even in test builds
//! (docs/performance.md). `matmap-model` wires them into Burn as a backend extension.

pub mod conv_forward;
pub mod conv_input_grad;
pub mod conv_weight_grad;
pub mod gemm;
pub mod geometry;
pub mod im2col;
mod scratch;

#[cfg(test)]
mod tests;

pub use conv_forward::conv2d_forward;
pub use conv_input_grad::conv2d_input_grad;
pub use conv_weight_grad::conv2d_weight_grad;
pub use geometry::ConvGeometry;

/// How a batch of `batch` images is split over the rayon pool: (workers, images per worker,
/// threads for each GEMM). Whole images per worker when there are at least as many images as
/// threads (no synchronisation inside a GEMM); otherwise one worker with a parallel GEMM.
pub(crate) fn split_images(batch: usize) -> (usize, usize, usize) {
    let threads = rayon::current_num_threads().max(1);
    let workers = threads.min(batch).max(1);
    let per_worker = batch.div_ceil(workers).max(1);
    (workers, per_worker, if workers == 1 { threads } else { 1 })
}
