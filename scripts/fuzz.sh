#!/usr/bin/env bash
# Runs every cargo-fuzz target (or those in $ONLY) for SECONDS (default 600) each, seeded from the
# committed fixtures, and prints one summary line per target (runs, seconds, crash or not); exits
# 1 when any target crashed, with the panic and the artifact that reproduces it.
# Needs `cargo install cargo-fuzz`; the stable toolchain is enough with RUSTC_BOOTSTRAP=1.
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_EACH="${1:-600}"
export RUSTC_BOOTSTRAP=1
TARGETS="tum_lists image_decoders bag_records configs detections map_states orb_images"
for t in $TARGETS; do mkdir -p "fuzz/corpus/$t"; done
cp -n tests/fixtures/tum_mini/*.txt fuzz/corpus/tum_lists/ 2>/dev/null || true
cp -n tests/fixtures/tum_mini/rgb/*.png tests/fixtures/tum_mini/depth/*.png fuzz/corpus/image_decoders/ 2>/dev/null || true
cp -n crates/data/tests/fixtures/bags/*.bag fuzz/corpus/bag_records/ 2>/dev/null || true
cp -n configs/mapping/*.toml configs/slam*.toml fuzz/corpus/configs/ 2>/dev/null || true
find tests/fixtures crates -name 'detections*.jsonl' -exec cp -n {} fuzz/corpus/detections/ \; 2>/dev/null || true
# A map state's payload (after the 8-byte magic and the checksum) seeds map_states; the
# orb_images seeds are the fixture's RGB frames as (width, height, pixels) of their top-left 64×48.
python3 - <<'PY'
import glob, os, struct, zlib
for i, p in enumerate(sorted(glob.glob("tests/fixtures/tum_mini/rgb/*.png"))[:4]):
    try:
        from PIL import Image
    except ImportError:
        break
    im = Image.open(p).convert("L").crop((0, 0, 64, 48))
    open(f"fuzz/corpus/orb_images/seed{i}", "wb").write(bytes([64, 48]) + im.tobytes())
PY
cd fuzz
failed=0
for t in ${ONLY:-$TARGETS}; do
  cargo fuzz build -O "$t" >/dev/null
  log="$(mktemp)"
  status=ok
  cargo fuzz run -O "$t" "corpus/$t" -- -max_total_time="$SECONDS_EACH" -rss_limit_mb=2048 -timeout=10 >"$log" 2>&1 || status=CRASH
  runs=$(grep -oE '#[0-9]+' "$log" | tail -1 | tr -d '#')
  echo "$t: ${status}, ${runs:-0} runs in ${SECONDS_EACH} s ($(date -u +%F))"
  if [ "$status" != ok ]; then
    failed=1
    grep -E "panicked at|ERROR: libFuzzer|SUMMARY|^assertion|left:|right:" "$log" | head -20
    grep -A2 "Reproduce with" "$log"
  fi
done
exit $failed
