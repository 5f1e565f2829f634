#!/usr/bin/env bash
# YOLO forward timing on the CPU (flex): parameters and ms/image for the tiny config (160 px),
# YOLOv5n and YOLOv5s at 640. Release build of the example only (the dev profile already
# optimises dependencies; pass PROFILE=dev to skip the release build).
set -euo pipefail
cd "$(dirname "$0")/.."
PROFILE="${PROFILE:-release}"
FLAG=$([ "$PROFILE" = release ] && echo --release || true)
for cfg in yolo-tiny yolo-n yolo-s; do
  cargo run -q $FLAG -p matmap-model --example yolo_forward -- "configs/model/$cfg.toml" "${ITERS:-5}" 1
done
