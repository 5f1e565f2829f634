//! A per-thread scratch buffer for the im2col matrices: they are the largest temporaries of a
//! convolution (k_h·k_w times its input), and allocating them afresh on every call costs page
//! faults and zeroing on every step. Every kernel overwrites the part it uses (im2col writes
//! every element, the GEMMs that fill it do not read it), so stale contents never leak.

use std::cell::RefCell;

thread_local! {
    static SCRATCH: RefCell<Vec<f32>> = const { RefCell::new(Vec::new()) };
}

/// Runs `f` with this thread's scratch buffer resized to `len` elements.
pub(crate) fn with_scratch<R>(len: usize, f: impl FnOnce(&mut [f32]) -> R) -> R {
    SCRATCH.with(|cell| match cell.try_borrow_mut() {
        Ok(mut buf) => {
            if buf.len() < len {
                buf.resize(len, 0.0);
            }
            f(&mut buf[..len])
        }
        // re-entered on this thread (a kernel called from inside another's scratch scope, e.g.
        // rayon work-stealing inside a parallel GEMM): a private buffer
        Err(_) => f(&mut vec![0.0f32; len]),
    })
}
