#!/usr/bin/env bash
# SLAM benchmark (not a test): ORB extraction and tracking ms/frame at 640×480 in release, and an
# end-to-end `matmap slam` run on the synthetic box room written as a TUM folder, with ATE RMSE
# after a rigid Horn alignment (numpy; `matmap eval ate` gives the TUM-exact figure once merged).
# Usage: scripts/bench-slam.sh [FRAMES]
set -euo pipefail
cd "$(dirname "$0")/.."
n="${1:-90}"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
cargo run -q --release -p matmap-mapping --example bench_slam -- "$n"
cargo run -q --release -p matmap-mapping --example write_room_tum -- "$out/room" "$n" 640
# The CLI in the dev profile (matmap-mapping is built at opt-level 3 there; a release build of
# the root package would also build the training crates in release).
cargo run -q -- slam --sequence "$out/room" --out "$out/est.txt" --cloud "$out/cloud.ply"
python3 - "$out/room/groundtruth.txt" "$out/est.txt" <<'PY'
import sys, numpy as np
def load(p):
    rows = [l.split() for l in open(p) if l.strip() and not l.startswith('#')]
    return {round(float(r[0]), 6): np.array([float(v) for v in r[1:4]]) for r in rows}
gt, est = load(sys.argv[1]), load(sys.argv[2])
ts = sorted(set(gt) & set(est))
a = np.array([est[t] for t in ts]).T; b = np.array([gt[t] for t in ts]).T
ca, cb = a.mean(1, keepdims=True), b.mean(1, keepdims=True)
u, _, vt = np.linalg.svd((b - cb) @ (a - ca).T)
d = np.diag([1, 1, np.sign(np.linalg.det(u @ vt))])
r = u @ d @ vt
err = np.linalg.norm(r @ (a - ca) + cb - b, axis=0)
print(f"ate pairs {len(ts)} rmse {np.sqrt((err**2).mean()):.4f} m max {err.max():.4f} m")
PY
