#!/usr/bin/env bash
# Runs every cargo-fuzz target for SECONDS (default 600) each, seeded from the committed fixtures,
# and prints one summary line per target (runs, seconds, crash or not).
# Needs `cargo install cargo-fuzz`; the stable toolchain is enough with RUSTC_BOOTSTRAP=1.
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_EACH="${1:-600}"
export RUSTC_BOOTSTRAP=1
mkdir -p fuzz/corpus/{tum_lists,image_decoders,bag_records}
cp -n tests/fixtures/tum_mini/*.txt fuzz/corpus/tum_lists/ 2>/dev/null || true
cp -n tests/fixtures/tum_mini/rgb/*.png tests/fixtures/tum_mini/depth/*.png fuzz/corpus/image_decoders/ 2>/dev/null || true
cp -n crates/data/tests/fixtures/bags/*.bag fuzz/corpus/bag_records/ 2>/dev/null || true
cd fuzz
for t in tum_lists image_decoders bag_records; do
  cargo fuzz build -O "$t" >/dev/null
  log="$(mktemp)"
  status=ok
  cargo fuzz run -O "$t" "corpus/$t" -- -max_total_time="$SECONDS_EACH" -rss_limit_mb=2048 -timeout=10 >"$log" 2>&1 || status=CRASH
  runs=$(grep -oE '#[0-9]+' "$log" | tail -1 | tr -d '#')
  echo "$t: ${status}, ${runs:-0} runs in ${SECONDS_EACH} s ($(date -u +%F))"
  [ "$status" = ok ] || tail -30 "$log"
done
