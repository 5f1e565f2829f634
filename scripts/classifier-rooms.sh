#!/usr/bin/env bash
# The classifier's training-room scaling: renders ROOMS training rooms of the demo's world
# (seed 0, training textures) and a held-out set of HELD rooms of another seed (seed 11,
# held-out textures only, unseen layouts), trains the demo's classifier on the first and scores it
# on the second. docs/results.md ("What the classifier learns from") has the measured curve:
# 4 rooms 51.6 %, 16 rooms 67.7 %, 64 rooms 81.8 %, 128 rooms 80.4 % on six held-out rooms.
#
#   scripts/classifier-rooms.sh OUT [ROOMS] [HELD] [--set KEY=VALUE ...]
#
# ROOMS defaults to 64 (about 20 minutes of training on 2 cores), HELD to 6 (1 349 crops). The
# `--set` arguments go to `matmap train` (for example --set seed=2). The held-out set is rendered
# once and reused when OUT/held-out holds it, the training rooms likewise in OUT/train-ROOMS, both
# with their YOLO sets, which scripts/detector-rooms.sh reuses (scripts/lib/rooms.sh); the
# run goes to OUT/run-ROOMS, which must not exist yet. Set MATMAP to a built binary (default:
# target/debug/matmap via CARGO_TARGET_DIR). Prints one line.
set -euo pipefail
. "$(dirname "$0")/lib/rooms.sh"
rooms_setup classifier-rooms 64 "$@"
[ ! -e "$OUT/run-$ROOMS" ] || { echo "classifier-rooms: $OUT/run-$ROOMS exists: remove it or pick another OUT" >&2; exit 1; }
rooms_render
"$MATMAP" train --config "$ROOT/configs/train/cafn-tiny-boxes.toml" \
  --data "$OUT/train-$ROOMS/washington" --out "$OUT/run-$ROOMS" "${ARGS[@]}" --json > "$OUT/run-$ROOMS.train.json"
"$MATMAP" eval classify --checkpoint "$OUT/run-$ROOMS" --data "$OUT/held-out/washington" --json \
  > "$OUT/run-$ROOMS.held-out.json"
python3 - "$ROOMS" "$OUT/run-$ROOMS.train.json" "$OUT/run-$ROOMS.held-out.json" <<'PY'
import json, sys
rooms, train, held = sys.argv[1], json.load(open(sys.argv[2])), json.load(open(sys.argv[3]))
per = ", ".join(f"{k} {100 * v:.0f}" for k, v in sorted(held["per_class"].items()))
print(f"{rooms} rooms: {train['train_samples']} training crops, kept epoch {train['best_epoch']}; "
      f"held-out accuracy {100 * held['accuracy']:.1f} % on {held['samples']} crops, "
      f"macro F1 {held['macro_f1']:.3f} ({per})")
PY
