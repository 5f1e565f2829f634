#!/usr/bin/env bash
# The speed levers of the material models, each against PyTorch CPU in the same run: threads x batch, with
# BatchNorm folding (bench_models --fused: unfused and folded inference in one process), Burn
# and PyTorch alternating per setting so that both see the same load. Prints JSON lines and a
# Markdown table of ratios (Burn / PyTorch, images/s of the fastest step). Not part of the test suite.
#   scripts/bench-models-levers.sh [size=224] [iters=2]
# Env: MODELS (default "resnet18 resnet101"), THREADS (default "1 2"), BATCHES (default
#      "1 2 8"), BIN (a prebuilt bench_models; default: build it), FEATURES (cargo features for
#      the build, e.g. matmap-model/x86-v4), PYTHON (default .venv/bin/python), OUT (JSON lines
#      file, default target/bench-models-levers.jsonl).
set -euo pipefail
cd "$(dirname "$0")/.."
size="${1:-224}"; iters="${2:-2}"
models="${MODELS:-resnet18 resnet101}"
python="${PYTHON:-.venv/bin/python}"
out="${OUT:-${CARGO_TARGET_DIR:-target}/bench-models-levers.jsonl}"
if [[ -z "${BIN:-}" ]]; then
  features=()
  [[ -n "${FEATURES:-}" ]] && features=(--features "$FEATURES")
  cargo build --release --workspace --example bench_models "${features[@]}"
  BIN="${CARGO_TARGET_DIR:-target}/release/examples/bench_models"
fi
: > "$out"
for t in ${THREADS:-1 2}; do
  for b in ${BATCHES:-1 2 8}; do
    for m in $models; do
      echo "# $m threads=$t batch=$b load: $(cut -d' ' -f1-3 /proc/loadavg)" >&2
      RAYON_NUM_THREADS=$t "$BIN" --size "$size" --batch "$b" --iters "$iters" --fused "$m" | tee -a "$out"
      RAYON_NUM_THREADS=$t "$python" scripts/bench_models_torch.py "$size" "$b" "$iters" "$m" | tee -a "$out"
    done
  done
done
python3 - "$out" <<'PY'
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.startswith("{")]
burn = {(r["model"], str(r["threads"]), r["batch"]): r for r in rows if r["impl"] == "burn-flex"}
torch = {(r["model"], str(r["threads"]), r["batch"]): r for r in rows if r["impl"].startswith("torch")}
# fastest step of each (mean in the JSON lines): on a shared box it is the least disturbed
print("\n| model | threads | batch | Burn fwd | Burn fwd folded | folded gain | PyTorch fwd | fwd ratio | folded ratio | Burn train | PyTorch train | train ratio |")
print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
for key, b in burn.items():
    t = torch.get(key)
    if not t:
        continue
    f, ff, tr = b["forward_best_img_s"], b["forward_fused_best_img_s"], b["train_best_img_s"]
    tf, tt = t["forward_best_img_s"], t["train_best_img_s"]
    print(f"| {key[0]} | {key[1]} | {key[2]} | {f:.2f} | {ff:.2f} | {ff / f:.2f}× | {tf:.2f} | "
          f"{f / tf:.2f} | {ff / tf:.2f} | {tr:.3f} | {tt:.3f} | {tr / tt:.2f} |")
PY
