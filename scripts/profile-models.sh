#!/usr/bin/env bash
# Where Burn flex spends a ResNet's time: `perf record` (cpu-clock, DWARF call graphs) on the
# release bench_models binary, once for inference (`--mode fwd`) and once for a training step
# (`--mode train`), then scripts/profile_models_report.py groups the samples by flex op and by
# kernel. Optionally the same for PyTorch (oneDNN) with `perf record` without call graphs.
# Not part of the test suite. Needs `perf` (linux-perf) and, for the PyTorch side, .venv.
#   scripts/profile-models.sh [model=resnet101] [size=224] [batch=2] [iters=2]
# Env: RAYON_NUM_THREADS (default 2; also torch.set_num_threads), OUT (default
#      target/profile-models), FREQ (sampling Hz, default 499), FUSED=1 (profile the folded
#      model's inference instead), PYTHON (default .venv/bin/python), FEATURES (cargo features,
#      e.g. matmap-model/x86-v4), BIN (a prebuilt bench_models; default: build it).
set -euo pipefail
cd "$(dirname "$0")/.."
model="${1:-resnet101}"; size="${2:-224}"; batch="${3:-2}"; iters="${4:-2}"
export RAYON_NUM_THREADS="${RAYON_NUM_THREADS:-2}"
freq="${FREQ:-499}"
out="${OUT:-${CARGO_TARGET_DIR:-target}/profile-models}"
mkdir -p "$out"
features=()
[[ -n "${FEATURES:-}" ]] && features=(--features "$FEATURES")
# release keeps line tables (Cargo.toml), so DWARF unwinding and symbols work without a rebuild
bin="${BIN:-}"
if [[ -z "$bin" ]]; then
  cargo build --release --workspace --example bench_models "${features[@]}"
  bin="${CARGO_TARGET_DIR:-target}/release/examples/bench_models"
fi
fused=()
[[ "${FUSED:-0}" == 1 ]] && fused=(--fused)
for mode in fwd train; do
  data="$out/burn-$model-$mode.data"
  echo "# burn flex $model $mode: perf record -> $data"
  perf record -q -e cpu-clock -F "$freq" --call-graph dwarf,16384 -o "$data" -- \
    "$bin" --size "$size" --batch "$batch" --iters "$iters" --mode "$mode" "${fused[@]}" "$model"
  perf script -i "$data" -F tid,period,ip,sym 2>/dev/null |
    python3 scripts/profile_models_report.py --title "burn flex $model $size² batch $batch $mode, $RAYON_NUM_THREADS threads" \
    | tee "$out/burn-$model-$mode.md"
  perf report -i "$data" --no-children --sort dso,symbol --stdio --percent-limit 1 2>/dev/null \
    | grep -v '^#' | grep -v '^$' | sed -n 1,40p > "$out/burn-$model-$mode-symbols.txt"
done
python="${PYTHON:-.venv/bin/python}"
if [[ "$model" == resnet* ]] && "$python" -c "import torch, torchvision" 2>/dev/null; then
  for mode in fwd train; do
    data="$out/torch-$model-$mode.data"
    echo "# pytorch $model $mode: perf record -> $data"
    perf record -q -e cpu-clock -F "$freq" -o "$data" -- \
      "$python" scripts/bench_models_torch.py "$size" "$batch" "$iters" --mode "$mode" "$model"
    perf report -i "$data" --no-children --sort dso,symbol --stdio --percent-limit 1 2>/dev/null \
      | grep -v '^#' | grep -v '^$' | sed -n 1,40p | tee "$out/torch-$model-$mode-symbols.txt"
  done
fi
echo "# reports in $out"
