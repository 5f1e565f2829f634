#!/usr/bin/env bash
# Semantic mapper benchmark (not a test): VOXM + propagation ms per keyframe, incremental vs a full
# recompute at every keyframe, wall and CPU time (all threads), on a synthetic sequence with ground-truth
# poses and detections (e.g. `matmap synth --parts sequence` with `duration_s = 4` or 20). The
# target is VOXM + propagation <= 30 ms per keyframe at 640×480.
# matmap-mapping is built at opt-level 3 inside the dev profile (root Cargo.toml).
# Usage: scripts/bench-mapper.sh SEQUENCE [CONFIG.toml]
set -euo pipefail
cd "$(dirname "$0")/.."
# Built with --workspace like every other build, so feature unification (and the Burn build) is shared.
cargo build -q --workspace --examples
exec "${CARGO_TARGET_DIR:-target}/debug/examples/bench_mapper" "$@"
