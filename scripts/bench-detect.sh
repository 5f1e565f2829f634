#!/usr/bin/env bash
# OBJ + MCN timing (not a test): `matmap detect` at 640×480 on the synthetic box room with
# randomly initialised yolo-tiny (160 px input) and cafn-tiny (64 px crops) checkpoints, every box
# of a frame classified in one batch; then `matmap map --detector --classifier` on the same
# sequence for the full per-keyframe profile (profile.json). The detector's confidence threshold
# is 0 and its cap MAX_DETECTIONS, so every frame has that many boxes (random weights give no
# meaningful scores). Dev profile: dependencies, matmap-slam and matmap-mapping at opt-level 3, matmap-model at
# 1, matmap-data at 0; BUILD_ARGS adds cargo flags, e.g. (in its own CARGO_TARGET_DIR)
# BUILD_ARGS="--config profile.dev.package.matmap-model.opt-level=3 --config profile.dev.package.matmap-data.opt-level=3"
# Usage: scripts/bench-detect.sh [FRAMES] [MAX_DETECTIONS]
set -euo pipefail
cd "$(dirname "$0")/.."
n="${1:-30}"
boxes="${2:-10}"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
# shellcheck disable=SC2086
cargo build -q --workspace --examples --bins ${BUILD_ARGS:-}
target="${CARGO_TARGET_DIR:-target}/debug"
"$target/examples/write_room_tum" "$out/room" "$n" 640 >/dev/null
"$target/examples/tiny_checkpoints" "$out/ckpt" 160 64 "$boxes" >/dev/null
"$target/matmap" detect --sequence "$out/room" --detector "$out/ckpt/detector" \
  --classifier "$out/ckpt/classifier" --conf 0 --out "$out/detections.jsonl" --json
"$target/matmap" map --poses groundtruth --sequence "$out/room" --detector "$out/ckpt/detector" \
  --classifier "$out/ckpt/classifier" --conf 0 --out "$out/map" >/dev/null 2>&1
cat "$out/map/profile.json"
