#!/bin/bash
# ONNX export parity: `matmap export --check` (Rust ort + ONNX Runtime) and scripts/check-onnx.py
# (Python onnxruntime + onnx.checker) on one checkpoint.
#
#   scripts/check-onnx.sh CHECKPOINT_DIR [OUT.onnx]
#
# ONNX Runtime comes from the `onnxruntime` PyPI wheel: if ORT_DYLIB_PATH is not set, the wheel is
# downloaded with pip into .cache/ort (the one set-up step; no build-time download) and its
# libonnxruntime.so.* is used. $MATMAP is the binary (default target/debug/matmap), $PYTHON an
# interpreter with onnxruntime (and optionally onnx) installed (default python3).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
CKPT=${1:?usage: scripts/check-onnx.sh CHECKPOINT_DIR [OUT.onnx]}
OUT=${2:-$CKPT/model.onnx}
MATMAP=${MATMAP:-$ROOT/target/debug/matmap}
PYTHON=${PYTHON:-python3}
if [ -z "${ORT_DYLIB_PATH:-}" ]; then
  mkdir -p "$ROOT/.cache/ort"
  if ! ls "$ROOT"/.cache/ort/wheel/onnxruntime/capi/libonnxruntime.so.* >/dev/null 2>&1; then
    "$PYTHON" -m pip download onnxruntime==1.32.0 --no-deps -d "$ROOT/.cache/ort" -q
    "$PYTHON" -c "import zipfile,glob,sys; zipfile.ZipFile(sorted(glob.glob(sys.argv[1]+'/onnxruntime-*.whl'))[-1]).extractall(sys.argv[1]+'/wheel')" "$ROOT/.cache/ort"
  fi
  ORT_DYLIB_PATH=$(ls "$ROOT"/.cache/ort/wheel/onnxruntime/capi/libonnxruntime.so.* | head -1)
  export ORT_DYLIB_PATH
fi
"$MATMAP" export --checkpoint "$CKPT" --onnx "$OUT" --check --json > "$OUT.json"
"$PYTHON" - "$OUT.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
for c in d['check']:
    print(f"matmap export --check at batch {c['batch']}: max abs diff {c['max_abs_diff']:.3e} (tolerance {c['tolerance']})")
PY
"$PYTHON" "$ROOT/scripts/check-onnx.py" "$OUT" "$OUT.json"
