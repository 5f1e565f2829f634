#!/bin/bash
# One-time set-up for `matmap demo` and `matmap export --check`: ONNX Runtime's shared library
# from the `onnxruntime` PyPI wheel (pip download, no install, no build-time download), unpacked
# into .cache/ort, where `matmap demo` looks for it when ORT_DYLIB_PATH is not set.
#
#   scripts/setup.sh            # then, for `matmap export --check` as well:
#   export ORT_DYLIB_PATH=...   # the line it prints
#
# $PYTHON is the interpreter whose pip is used (default python3). Linux x86_64/aarch64 and macOS
# wheels carry libonnxruntime.so.* / libonnxruntime.*.dylib.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
PYTHON=${PYTHON:-python3}
VERSION=1.32.0
CACHE="$ROOT/.cache/ort"
find_lib() {
  find "$CACHE/wheel" \( -name 'libonnxruntime.so.*' -o -name 'libonnxruntime.*.dylib' \) 2>/dev/null \
    | grep -v providers | sort | head -1
}
mkdir -p "$CACHE"
if [ -z "$(find_lib)" ]; then
  "$PYTHON" -m pip download "onnxruntime==$VERSION" --no-deps -d "$CACHE" -q
  "$PYTHON" -c "import zipfile,glob,sys; zipfile.ZipFile(sorted(glob.glob(sys.argv[1]+'/onnxruntime-*.whl'))[-1]).extractall(sys.argv[1]+'/wheel')" "$CACHE"
fi
LIB=$(find_lib)
if [ -z "$LIB" ]; then
  echo "setup: no ONNX Runtime library found in the wheel under $CACHE/wheel" >&2
  exit 1
fi
echo "ONNX Runtime: $LIB"
echo "export ORT_DYLIB_PATH=$LIB"
