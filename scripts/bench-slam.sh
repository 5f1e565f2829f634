#!/usr/bin/env bash
# SLAM benchmark with peers (not a test). For each TUM-layout sequence folder given
# (e.g. `matmap synth --parts sequence` output, or one replaying fr2_desk with --trajectory):
#   - ours: `matmap slam` with loop closing on and off, local mapping in its thread and
#     synchronous (configs/slam.toml, or configs/slam-160x120.toml for 160×120 frames), then
#     `matmap eval ate/rpe --json`;
#   - Open3D RGB-D odometry (frame to frame, chained; scripts/bench_slam_peers.py), same metrics;
#   - ORB extraction ms/frame: OpenCV ORB (1000 features, 8 levels, 1.2, one thread) against
#     ours (the `ORB` figure of the `matmap slam` summary: grey conversion, pyramid, FAST,
#     quadtree, orientation, descriptors, depth lookup); OpenCV's CPU ms/frame is given too, as on a
#     shared box wall time also measures the other jobs (crates/slam/examples/bench_slam.rs
#     gives ours in CPU time on the synthetic room).
# Prints one markdown table (docs/slam.md keeps the recorded one).
#
# Usage: scripts/bench-slam.sh SEQ_DIR [SEQ_DIR...]
# Peers come from PyPI into .cache/slam-peers (open3d, opencv-python-headless); set
# MATMAP_PEERS=0 to run ours only. Built in the dev profile, where matmap-slam is opt-level 3.
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -ge 1 ] || { echo "usage: $0 SEQ_DIR [SEQ_DIR...]" >&2; exit 2; }
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-target}"
cargo build -q --workspace
bin="$CARGO_TARGET_DIR/debug/matmap"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

peers="${MATMAP_PEERS:-1}"
py=.cache/slam-peers/bin/python
if [ "$peers" = 1 ] && [ ! -x "$py" ]; then
    python3 -m venv .cache/slam-peers
    .cache/slam-peers/bin/pip install -q open3d opencv-python-headless
fi

metrics() { # GT EST -> "ate_rmse rpe_t_rmse rpe_r_rmse pairs"
    local ate rpe
    ate="$("$bin" eval ate "$1" "$2" --json)"
    rpe="$("$bin" eval rpe "$1" "$2" --json)"
    python3 - "$ate" "$rpe" <<'PY'
import json, sys
a, r = json.loads(sys.argv[1]), json.loads(sys.argv[2])
def find(d, *names):
    for n in names:
        if n in d:
            return d[n]
    for v in d.values():
        if isinstance(v, dict):
            x = find(v, *names)
            if x is not None:
                return x
    return None
t = r.get("translation", {}).get("rmse") if isinstance(r.get("translation"), dict) else find(r, "translation_rmse", "trans_rmse")
rot = r.get("rotation", {}).get("rmse") if isinstance(r.get("rotation"), dict) else find(r, "rotation_rmse_deg", "rot_rmse")
print(f"{a['rmse']:.4f} {t:.4f} {rot:.3f} {a['pairs']}")
PY
}

echo "| sequence | method | tracked/frames | loops | ATE RMSE (m) | RPE trans (m/s) | RPE rot (°/s) | ms/frame | ORB ms/frame |"
echo "|---|---|---|---|---|---|---|---|---|"
for seq in "$@"; do
    [ -f "$seq/rgb.txt" ] || seq="$seq/sequence"
    name="$(basename "$(dirname "$seq")")"
    gt="$seq/groundtruth.txt"
    width="$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['width'])" "$seq/camera.json")"
    cfg=configs/slam.toml
    [ "$width" -le 320 ] && cfg=configs/slam-160x120.toml
    for th in true false; do for lc in true false; do
        sed -e "/^\[loop_closing\]/,/^\[/ s/^enabled = .*/enabled = $lc/" \
            -e "/^\[local_mapping\]/,/^\[/ s/^threaded = .*/threaded = $th/" "$cfg" > "$work/slam.toml"
        sum="$("$bin" slam --sequence "$seq" --config "$work/slam.toml" --out "$work/est-$lc.txt" --json 2>/dev/null)"
        read -r ate rpet rper _ <<<"$(metrics "$gt" "$work/est-$lc.txt")"
        python3 - "$sum" "$name" "$lc" "$th" "$ate" "$rpet" "$rper" <<'PY'
import json, sys
s = json.loads(sys.argv[1])
name, lc, th, ate, rpet, rper = sys.argv[2:]
label = "matmap slam" + (" (thread" if th == "true" else " (sync") + (", loop closing)" if lc == "true" else ", no loop closing)")
print(f"| {name} | {label} | {s['tracked_frames']}/{s['frames']} | {s['loops']} | {ate} | {rpet} | {rper} | {s['ms_per_frame']:.1f} | {s['ms_orb_per_frame']:.1f} |")
PY
    done; done
    if [ "$peers" = 1 ]; then
        o3d="$("$py" scripts/bench_slam_peers.py odometry "$seq" "$work/o3d.txt")"
        read -r ate rpet rper _ <<<"$(metrics "$gt" "$work/o3d.txt")"
        orb="$("$py" scripts/bench_slam_peers.py orb "$seq" --max 120)"
        python3 - "$o3d" "$orb" "$name" "$ate" "$rpet" "$rper" <<'PY'
import json, sys
o, c = json.loads(sys.argv[1]), json.loads(sys.argv[2])
name, ate, rpet, rper = sys.argv[3:]
print(f"| {name} | Open3D {o['open3d']} RGB-D odometry | {o['frames'] - o['failed']}/{o['frames']} | – | {ate} | {rpet} | {rper} | {o['ms_per_frame']:.1f} | – |")
print(f"| {name} | OpenCV {c['opencv']} ORB (1 thread; CPU {c['cpu_ms_per_frame']:.1f}) | – | – | – | – | – | – | {c['ms_per_frame']:.1f} |")
PY
    fi
done
