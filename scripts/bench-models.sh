#!/usr/bin/env bash
# Throughput of the material models on the CPU: matmap (burn flex, release) and PyTorch CPU in
# the same run, so the ratios compare like with like. Not part of the test suite.
#   scripts/bench-models.sh [size=224] [batch=2] [iters=3]
# Env: RAYON_NUM_THREADS (threads of both: flex's rayon pool and torch.set_num_threads; default
#      all CPUs), MODELS (default "resnet18 resnet50 resnet101 cafn101"; cafn-tiny runs too unless
#      MODELS is set), FLEX_FEATURES="matmap-model/x86-v4" (AVX-512 gemm kernels; the older
#      spelling burn/x86-v4 is mapped to it), FUSED=1 (also time inference of the
#      BatchNorm-folded model, same process), PYTHON (a python with torch + torchvision; default
#      .venv/bin/python).
set -euo pipefail
cd "$(dirname "$0")/.."
size="${1:-224}"; batch="${2:-2}"; iters="${3:-3}"
features=()
[[ -n "${FLEX_FEATURES:-}" ]] && features=(--features "${FLEX_FEATURES//burn\/x86-v4/matmap-model/x86-v4}")
fused=()
[[ "${FUSED:-0}" == 1 ]] && fused=(--fused)
models="${MODELS:-resnet18 resnet50 resnet101 cafn101}"
export RAYON_NUM_THREADS="${RAYON_NUM_THREADS:-$(nproc)}"
cargo build --release --workspace --example bench_models "${features[@]}"
bin="${CARGO_TARGET_DIR:-target}/release/examples/bench_models"
echo "# burn flex, $RAYON_NUM_THREADS threads, features: ${FLEX_FEATURES:-default}"
# shellcheck disable=SC2086 # word splitting of the model list is intended
"$bin" --size "$size" --batch "$batch" --iters "$iters" "${fused[@]}" $models
[[ -z "${MODELS:-}" ]] && "$bin" --batch "$batch" --iters "$iters" "${fused[@]}" cafn-tiny
python="${PYTHON:-.venv/bin/python}"
if "$python" -c "import torch, torchvision" 2>/dev/null; then
  echo "# pytorch cpu, $RAYON_NUM_THREADS threads"
  # shellcheck disable=SC2086
  "$python" scripts/bench_models_torch.py "$size" "$batch" "$iters" $models
else
  echo "# pytorch: not installed (pip install torch torchvision into .venv for the comparison)"
fi
