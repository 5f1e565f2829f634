#!/usr/bin/env bash
# The GEMM under every matmap convolution (the `gemm` crate, as Burn's flex uses it) against
# PyTorch's matmul on the same shapes, one thread each, in one run. Not part of the test suite.
#   scripts/bench-gemm.sh        Env: PYTHON (a python with torch; default .venv/bin/python)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -p matmap-kernels --example bench_gemm
echo "# matmap-kernels (gemm crate), 1 thread; load $(cut -d' ' -f1 /proc/loadavg)"
"${CARGO_TARGET_DIR:-target}/release/examples/bench_gemm"
python="${PYTHON:-.venv/bin/python}"
"$python" - <<'PY'
import time, torch
torch.set_num_threads(1)
print(f"# torch {torch.__version__} matmul, 1 thread")
for m, n, k in [(16, 1024, 144), (32, 256, 288), (64, 64, 576), (128, 64, 1152), (64, 3136, 576), (256, 784, 2304), (128, 1152, 64)]:
    a, b = torch.full((m, k), 0.5), torch.full((k, n), 0.25)
    reps = max(3, 200_000_000 // (m * n * k))
    a @ b; a @ b
    t = time.perf_counter()
    for _ in range(reps):
        a @ b
    s = (time.perf_counter() - t) / reps
    print(f"m {m} n {n} k {k}: {2 * m * n * k / s / 1e9:.1f} GFLOP/s")
PY
