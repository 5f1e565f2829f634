#!/usr/bin/env bash
# ROS 2 bags end to end: renders a short synthetic sequence, writes it as an MCAP bag (zstd
# chunks) and as an SQLite bag with the independent `rosbags` writer (scripts/tum-to-ros2-bag.py),
# then inspects, tracks and maps each bag and checks that the SLAM trajectory and the map are
# byte-identical to those of the TUM folder, that ATE against the bag's own /pose topic and TF
# chain equals ATE against groundtruth.txt, and that `data poses` gives groundtruth.txt back.
#
#   scripts/check-ros2-bags.sh [OUT]      # needs: pip install rosbags numpy pillow
#
# MATMAP (default target/release/matmap, else target/debug/matmap) and PYTHON can be set.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
OUT=${1:-/tmp/matmap-ros2-check}
PYTHON=${PYTHON:-python3}
T=${CARGO_TARGET_DIR:-$ROOT/target}
MATMAP=${MATMAP:-$( [ -x "$T/release/matmap" ] && echo "$T/release/matmap" || echo "$T/debug/matmap")}
rm -rf "$OUT" && mkdir -p "$OUT" && cd "$OUT"
"$MATMAP" synth --out world --parts sequence --set textures.use_gimp=false --set sequence.duration_s=4 >/dev/null
SEQ=world/sequence
"$PYTHON" "$ROOT/scripts/tum-to-ros2-bag.py" $SEQ bag_mcap --storage mcap --zstd
"$PYTHON" "$ROOT/scripts/tum-to-ros2-bag.py" $SEQ bag_db3 --storage sqlite3
"$MATMAP" slam --sequence $SEQ --out slam_folder.txt >/dev/null
"$MATMAP" map --sequence $SEQ --poses groundtruth --detections $SEQ/detections.jsonl --out map_folder >/dev/null
ate() { "$MATMAP" eval ate "$@" --json | "$PYTHON" -c "import json,sys; print(json.load(sys.stdin)['rmse'])"; }
want=$(ate $SEQ/groundtruth.txt slam_folder.txt)
for bag in bag_mcap bag_db3/bag_db3.db3; do
  name=$(basename "$bag")
  "$MATMAP" data inspect "$bag"
  "$MATMAP" slam --sequence "$bag" --out "slam_$name.txt" >/dev/null
  cmp slam_folder.txt "slam_$name.txt"
  [ "$(ate "$bag" "slam_$name.txt" --gt-topic /pose)" = "$want" ]
  [ "$(ate "$bag" "slam_$name.txt" --gt-tf world:camera_rgb_optical_frame)" = "$want" ]
  "$MATMAP" map --sequence "$bag" --groundtruth-tf world:camera_rgb_optical_frame --poses groundtruth \
    --detections $SEQ/detections.jsonl --out "map_$name" >/dev/null
  cmp map_folder/map.ply "map_$name/map.ply"
  "$MATMAP" data poses "$bag" --topic /pose -o "poses_$name.txt"
  "$PYTHON" -c "import sys; assert float(sys.argv[1]) < 1e-9, sys.argv[1]" "$(ate $SEQ/groundtruth.txt "poses_$name.txt")"
  echo "$name: trajectory and map identical to the folder's; ATE $want m against /pose and /tf"
done
echo "check-ros2-bags: passed ($OUT)"
