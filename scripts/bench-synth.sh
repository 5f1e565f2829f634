#!/usr/bin/env bash
# Benchmark of the synthetic world (target: a 20 s sequence at 640×480 in under ~2 minutes
# on 2 cores). Release build, sequence only, then the full default output for dataset sizes.
# Usage: scripts/bench-synth.sh [OUT_DIR] [THREADS]
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-/tmp/matmap-bench-synth}"
threads="${2:-2}"
cargo build --release -p matmap
bin="${CARGO_TARGET_DIR:-target}/release/matmap"
rm -rf "$out"
start=$(date +%s.%N)
RAYON_NUM_THREADS="$threads" "$bin" synth --out "$out/seq" --parts sequence --json > "$out.seq.json"
end=$(date +%s.%N)
python3 - "$out.seq.json" "$start" "$end" "$threads" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
wall = float(sys.argv[3]) - float(sys.argv[2])
f = s["sequence"]["frames"]
print(f"sequence: {f} frames at {s['camera']['width']}x{s['camera']['height']} on {sys.argv[4]} threads: "
      f"{wall:.1f} s total, {s['sequence_wall_s']:.1f} s rendering+writing, {s['ms_per_frame']:.0f} ms/frame")
PY
RAYON_NUM_THREADS="$threads" "$bin" synth --out "$out/full" --json > "$out.full.json"
du -sh "$out/full"/* 
