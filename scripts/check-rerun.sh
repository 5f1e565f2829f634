#!/usr/bin/env bash
# `matmap map --rerun` against the rerun viewer's own loader: maps a 3 s synthetic sequence with
# ground-truth poses and detections into a .rrd, runs `rerun rrd verify` (rerun-sdk 0.36.3, the
# crate's version) and requires every entity of docs/rerun.md in `rerun rrd print`; then streams
# the run with --rerun-connect to `rerun --save` and with --rerun-spawn to a spawned `rerun`, and
# requires the entities in what they received.
#
#   cargo build --release --features rerun && pip install rerun-sdk==0.36.3
#   scripts/check-rerun.sh [OUT]
#
# MATMAP (default target/release/matmap) and RERUN (default: rerun on PATH) can be set.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
OUT=${1:-/tmp/matmap-rerun-check}
T=${CARGO_TARGET_DIR:-$ROOT/target}
MATMAP=${MATMAP:-$T/release/matmap}
RERUN=${RERUN:-rerun}
export RERUN_ANALYTICS=0
rm -rf "$OUT" && mkdir -p "$OUT" && cd "$OUT"
"$MATMAP" synth --out world --parts sequence --set textures.use_gimp=false --set sequence.duration_s=3 >/dev/null
SEQ=world/sequence
"$MATMAP" map --sequence $SEQ --poses groundtruth --detections $SEQ/detections.jsonl --out map \
  --rerun map.rrd --rerun-every 2 >/dev/null
"$RERUN" rrd verify map.rrd
"$RERUN" rrd print map.rrd > print.txt 2>&1
for e in /world/camera /world/camera/image /world/camera/image/rgb /world/camera/image/depth \
         /world/camera/image/detections /world/map/points /world/map/objects /world/trajectory; do
  grep -q -- "- $e - " print.txt || { echo "check-rerun: no entity $e in map.rrd" >&2; exit 1; }
done
# The same run streamed over gRPC (--rerun-connect) to `rerun --save`, which writes what it
# receives, and to a `rerun` that --rerun-spawn starts (a wrapper first on PATH adds --save).
check_streamed() {
  "$RERUN" rrd print "$1" > "$1.txt" 2>&1
  for e in /world/camera/image/rgb /world/camera/image/detections /world/map/points /world/map/objects; do
    grep -q -- "- $e - " "$1.txt" || { echo "check-rerun: no entity $e in $1" >&2; exit 1; }
  done
}
PORT=${RERUN_PORT:-9877}
# `rerun` from pip is a launcher whose child receives: stop receivers by their command line.
stop() { pkill -INT -f -- "--save $1" 2>/dev/null || true; sleep 2; pkill -f -- "--save $1" 2>/dev/null || true; }
"$RERUN" --port "$PORT" --save "$PWD/streamed.rrd" >receiver.log 2>&1 &
trap 'stop "$OUT/streamed.rrd"; stop "$OUT/spawned.rrd"' EXIT
sleep 3
"$MATMAP" map --sequence $SEQ --poses groundtruth --detections $SEQ/detections.jsonl --out map2 \
  --rerun-connect "rerun+http://127.0.0.1:$PORT/proxy" --rerun-every 2 >/dev/null
sleep 3
stop "$PWD/streamed.rrd"
check_streamed streamed.rrd
mkdir -p bin
printf '#!/bin/sh\nexec "%s" --save "%s/spawned.rrd" "$@"\n' "$(command -v "$RERUN")" "$PWD" > bin/rerun
chmod +x bin/rerun
PATH="$PWD/bin:$PATH" "$MATMAP" map --sequence $SEQ --poses groundtruth --detections $SEQ/detections.jsonl \
  --out map3 --rerun-spawn --rerun-every 2 >/dev/null
sleep 3
stop "$PWD/spawned.rrd"
check_streamed spawned.rrd
echo "check-rerun: passed ($(du -h map.rrd | cut -f1) map.rrd, $(grep -c '^Chunk' print.txt) chunks)"
