#!/usr/bin/env bash
# Where a CAFN training step (or inference batch) spends its time, matmap next to PyTorch on the
# same shapes: `perf record` (cpu-clock, DWARF call graphs) of crates/train/examples/bench_step.rs
# grouped by op and by kernel (scripts/profile_models_report.py), and torch.profiler's operator
# table of scripts/bench_step_torch.py. Not part of the test suite. Needs perf (linux-perf) and,
# for the PyTorch side, torch in .venv.
#   scripts/profile-step.sh [model=cafn-tiny] [mode=train] [batch=8] [iters=10]
# Env: RAYON_NUM_THREADS (default 2; also torch's threads), OUT (default
#      ${CARGO_TARGET_DIR:-target}/profile-step), FREQ (sampling Hz, default 999), PYTHON,
#      PROFILE (cargo profile, default release), BIN (a prebuilt bench_step).
set -euo pipefail
cd "$(dirname "$0")/.."
model="${1:-cafn-tiny}"; mode="${2:-train}"; batch="${3:-8}"; iters="${4:-10}"
export RAYON_NUM_THREADS="${RAYON_NUM_THREADS:-2}"
out="${OUT:-${CARGO_TARGET_DIR:-target}/profile-step}"
mkdir -p "$out"
bin="$(scripts/bench-step-bin.sh)"
args=(--model "$model" --mode "$mode" --batch "$batch" --iters "$iters")
data="$out/matmap-$model-$mode.data"
perf record -q -e cpu-clock -F "${FREQ:-999}" --call-graph dwarf,16384 -o "$data" -- "$bin" "${args[@]}"
perf script -i "$data" -F tid,period,ip,sym 2>/dev/null |
  python3 scripts/profile_models_report.py --title "matmap $model $mode, batch $batch, $RAYON_NUM_THREADS threads" |
  tee "$out/matmap-$model-$mode.md"
python="${PYTHON:-.venv/bin/python}"
if "$python" -c "import torch" 2>/dev/null; then
  "$python" scripts/bench_step_torch.py "${args[@]}" --profile 2> >(grep -v '^USDT\|^ERROR:.*gpuGetDeviceCount' > "$out/torch-$model-$mode.txt")
  cat "$out/torch-$model-$mode.txt"
fi
echo "# reports in $out"
