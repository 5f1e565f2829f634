#!/bin/bash
# One-time set-up for `matmap demo` and `matmap export --check`:
#  1. GIMP's photo textures, Debian's `gimp-data` and `gimp-data-extras` (apt-get; as root or
#     through sudo). The synthetic world reads them at run time from /usr/share/gimp/2.0/patterns,
#     so every machine that ran this renders the same world; without them it falls back to
#     procedural textures and the demo's summary says so.
#  2. ONNX Runtime's shared library from the `onnxruntime` PyPI wheel (pip download, no install,
#     no build-time download), unpacked into .cache/ort, where `matmap demo` looks for it when
#     ORT_DYLIB_PATH is not set.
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
PATTERNS=/usr/share/gimp/2.0/patterns
have_textures() {
  command -v dpkg >/dev/null && dpkg -s gimp-data gimp-data-extras >/dev/null 2>&1
}
if ! have_textures; then
  if command -v apt-get >/dev/null; then
    SUDO=""
    if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; fi
    install() { $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends gimp-data gimp-data-extras >/dev/null; }
    if ! install; then
      $SUDO apt-get update -q >/dev/null && install || {
        echo "setup: could not install gimp-data and gimp-data-extras; run, as root:" >&2
        echo "  apt-get install gimp-data gimp-data-extras" >&2
        exit 1
      }
    fi
  else
    echo "setup: no apt-get here: the synthetic world uses procedural textures unless $PATTERNS" >&2
    echo "       holds the .pat files of Debian's gimp-data and gimp-data-extras" >&2
  fi
fi
if [ -d "$PATTERNS" ]; then
  echo "GIMP textures: $PATTERNS ($(find "$PATTERNS" -name '*.pat' | wc -l) patterns)"
fi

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
