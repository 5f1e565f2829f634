#!/usr/bin/env bash
# Crop loader throughput (images/s through crop_dataloader: decode, resize, augmentation, depth
# encoding, batching into flex tensors) on generated Washington-style crops, crop sizes 224 and 64.
# matmap-data itself is built at opt-level 3 inside the dev profile, so the already optimised
# dependencies are reused instead of a full release build.
# Usage: scripts/bench-crops.sh [--count 300] [--min-side 120] [--workers 2] [--batch 16] [--passes 2]
set -euo pipefail
cd "$(dirname "$0")/.."
exec cargo run -q -p matmap-data --features burn --example bench_crops \
  --config 'profile.dev.package.matmap-data.opt-level=3' -- "$@"
