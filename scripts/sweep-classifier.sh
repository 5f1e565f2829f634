#!/usr/bin/env bash
# A small sweep of the demo classifier's recipe: each variant trains on a demo's training crops
# and is scored on its held-out world's crops (other layouts and, with held-out textures, other
# surfaces). Prints a Markdown table; every run folder stays under OUT.
#
#   scripts/sweep-classifier.sh DEMO_OUT OUT [CONFIG]
#
# DEMO_OUT is a finished `matmap demo --out` folder (world/train/washington, world/test/washington).
# CONFIG defaults to configs/train/cafn-tiny-boxes.toml. The variants are `--set` overrides of it;
# edit VARIANTS to sweep others. Set MATMAP to a built binary (default: target/debug/matmap via
# CARGO_TARGET_DIR).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
DEMO=${1:?usage: sweep-classifier.sh DEMO_OUT OUT [CONFIG]}
OUT=${2:?usage: sweep-classifier.sh DEMO_OUT OUT [CONFIG]}
CONFIG=${3:-$ROOT/configs/train/cafn-tiny-boxes.toml}
MATMAP=${MATMAP:-${CARGO_TARGET_DIR:-$ROOT/target}/debug/matmap}
TRAIN=$DEMO/world/train/washington
TEST=$DEMO/world/test/washington
for d in "$TRAIN" "$TEST"; do
  [ -d "$d" ] || { echo "sweep-classifier: $d: no such folder (run matmap demo first)" >&2; exit 1; }
done
[ -x "$MATMAP" ] || { echo "sweep-classifier: $MATMAP: no matmap binary (cargo build)" >&2; exit 1; }

# name | overrides (space-separated --set values)
VARIANTS=(
  "recipe|"
  "no class balance|class_balance=none"
  "no crop jitter|crops.augment.crop_jitter=0.0"
  "12 epochs|epochs=12"
  "96 px crops|crops.crop_size=96"
  "RGB blur|crops.augment.blur_prob=0.5"
)
mkdir -p "$OUT"
echo "| variant | overrides | kept epoch | validation accuracy | held-out accuracy | held-out macro F1 | worst material (held-out) | train s |"
echo "|---|---|---|---|---|---|---|---|"
for v in "${VARIANTS[@]}"; do
  name=${v%%|*}
  sets=${v#*|}
  dir=$OUT/$(echo "$name" | tr ' ' '-')
  args=()
  for s in $sets; do args+=(--set "$s"); done
  rm -rf "$dir"
  start=$(date +%s)
  "$MATMAP" train --config "$CONFIG" --data "$TRAIN" --out "$dir" "${args[@]}" --json > "$dir.train.json"
  secs=$(( $(date +%s) - start ))
  "$MATMAP" eval classify --checkpoint "$dir" --data "$TEST" --json > "$dir.held-out.json"
  python3 - "$name" "$sets" "$dir.train.json" "$dir.held-out.json" "$secs" <<'EOF'
import json, sys
name, sets, train, held, secs = sys.argv[1:]
t = json.load(open(train)); h = json.load(open(held))
worst = min(h["per_class"].items(), key=lambda kv: kv[1])
print(f"| {name} | `{sets or '-'}` | {t['best_epoch']} of {t['epochs_completed']} | {100*t['valid_accuracy']:.1f} % "
      f"| {100*h['accuracy']:.1f} % | {h['macro_f1']:.3f} | {worst[0]} {100*worst[1]:.0f} % | {secs} |")
EOF
done
