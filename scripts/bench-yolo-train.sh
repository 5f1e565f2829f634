#!/usr/bin/env bash
# Detector training figures: `matmap train` with configs/train/yolo-tiny.toml (or $CONFIG) on the
# YOLO set of `matmap synth` (default world config: 98 training + 22 validation images), printing
# validation mAP@0.5, mAP@0.5:0.95, training images/s and wall time.
#
#   scripts/bench-yolo-train.sh [SYNTH_DIR] [RUN_DIR]
#
# SYNTH_DIR (default runs/synth) is generated with `--parts yolo` when it has no yolo/ folder.
# PROFILE=dev (default) uses the dev build, whose dependencies (Burn) are optimised already;
# PROFILE=release builds matmap in release mode first (synth renders much faster).
set -euo pipefail
cd "$(dirname "$0")/.."
SYNTH="${1:-runs/synth}"
RUN="${2:-runs/bench-yolo-tiny}"
CONFIG="${CONFIG:-configs/train/yolo-tiny.toml}"
PROFILE="${PROFILE:-dev}"
FLAG=$([ "$PROFILE" = release ] && echo --release || true)
cargo build -q $FLAG --workspace
BIN="${CARGO_TARGET_DIR:-target}/$([ "$PROFILE" = release ] && echo release || echo debug)/matmap"
if [ ! -d "$SYNTH/yolo" ]; then
  "$BIN" synth --out "$SYNTH" --parts yolo
fi
rm -rf "$RUN"
start=$(date +%s.%N)
"$BIN" train --config "$CONFIG" --data "$SYNTH/yolo" --out "$RUN" --json > "$RUN.json"
end=$(date +%s.%N)
python3 - "$RUN.json" "$start" "$end" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
print(f"{s['name']}: {s['epochs']} epochs, {s['train_images']} train / {s['val_images']} val images")
print(f"validation mAP@0.5 {s['map50']:.4f}  mAP@0.5:0.95 {s['map50_95']:.4f}")
print(f"training {s['images_per_second']:.2f} images/s; run {s['wall_seconds']:.1f} s; process {float(sys.argv[3]) - float(sys.argv[2]):.1f} s")
PY
