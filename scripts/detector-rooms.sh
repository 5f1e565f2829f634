#!/usr/bin/env bash
# The detector's training-room scaling: renders ROOMS training rooms of the demo's world (seed 0,
# training textures, 38 YOLO views a room) and HELD held-out rooms of another seed (seed 11,
# held-out textures only, unseen layouts, every 3rd of 75 views in the split scored), trains a
# detector config on the first and scores it on the second with `matmap eval detect`.
# docs/results.md ("The detector: input size and training rooms") has the measured rows.
#
#   scripts/detector-rooms.sh OUT [ROOMS] [HELD] [--set KEY=VALUE ...]
#
# ROOMS defaults to 16, HELD to 6 (341 scored images). DETECTOR_CONFIG picks the training config
# (default configs/train/yolo-tiny-320.toml; configs/train/yolo-tiny.toml is the demo's 160 px).
# The `--set` arguments go to `matmap train` (for example --set epochs=60). Rendered rooms are
# reused when OUT/train-ROOMS and OUT/held-out hold them, also those scripts/classifier-rooms.sh
# rendered (scripts/lib/rooms.sh); the run goes to OUT/det-NAME-ROOMS (NAME the config's file
# name), which must not exist yet. Set MATMAP to a built binary (default: target/debug/matmap via
# CARGO_TARGET_DIR). Prints one line.
set -euo pipefail
. "$(dirname "$0")/lib/rooms.sh"
rooms_setup detector-rooms 16 "$@"
CONFIG=${DETECTOR_CONFIG:-$ROOT/configs/train/yolo-tiny-320.toml}
[ -f "$CONFIG" ] || { echo "detector-rooms: $CONFIG: no such training config" >&2; exit 1; }
RUN=$OUT/det-$(basename "$CONFIG" .toml)-$ROOMS
[ ! -e "$RUN" ] || { echo "detector-rooms: $RUN exists: remove it or pick another OUT" >&2; exit 1; }
rooms_render
"$MATMAP" train --config "$CONFIG" --data "$OUT/train-$ROOMS/yolo" --out "$RUN" "${ARGS[@]}" --json \
  > "$RUN.train.json"
"$MATMAP" eval detect --checkpoint "$RUN/best" --data "$OUT/held-out/yolo" --split train --json \
  > "$RUN.held-out.json"
python3 - "$ROOMS" "$(basename "$CONFIG" .toml)" "$RUN.train.json" "$RUN.held-out.json" <<'PY'
import json, sys
rooms, name, train, held = sys.argv[1], sys.argv[2], json.load(open(sys.argv[3])), json.load(open(sys.argv[4]))
per = ", ".join(f"{c['class']} {c['ap50']:.2f}" for c in held["metrics"]["per_class"] if c["ap50"] is not None)
print(f"{name}, {rooms} rooms: {train['train_images']} training images, kept epoch {train['best_epoch']} "
      f"(validation mAP@0.5 {train['best_value']:.3f}); held-out mAP@0.5 {held['map50']:.3f}, "
      f"mAP@0.5:0.95 {held['map50_95']:.3f} on {held['images']} images ({per})")
PY
