//! Single-thread GEMM throughput of `matmap_kernels::gemm` (the `gemm` crate's kernels) on the
//! shapes the tiny and the ResNet-101 CAFN convolutions produce; run by `scripts/bench-gemm.sh`
//! beside PyTorch's matmul on the same shapes. One line per shape, GFLOP/s.

use std::time::Instant;

use matmap_kernels::gemm::{Operand, gemm};

/// (m, n, k): output channels, output pixels, input channels × kernel taps.
const SHAPES: [(usize, usize, usize); 7] = [
    (16, 1024, 144),
    (32, 256, 288),
    (64, 64, 576),
    (128, 64, 1152),
    (64, 3136, 576),
    (256, 784, 2304),
    (128, 1152, 64),
];

fn main() {
    for (m, n, k) in SHAPES {
        let (a, b) = (vec![0.5f32; m * k], vec![0.25f32; k * n]);
        let mut c = vec![0.0f32; m * n];
        let reps = (200_000_000 / (m * n * k)).max(3);
        let mut run = || gemm(&mut c, false, Operand::new(&a, k), Operand::new(&b, n), 1);
        run();
        run();
        let start = Instant::now();
        for _ in 0..reps {
            run();
        }
        let secs = start.elapsed().as_secs_f64() / reps as f64;
        println!("m {m} n {n} k {k}: {:.1} GFLOP/s", 2.0 * (m * n * k) as f64 / secs / 1e9);
    }
}
