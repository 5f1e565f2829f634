#!/usr/bin/env bash
# Bag read throughput: evo's real ROS_example.bag and two generated image bags of ~200 MB
# (640x480 rgb8 + 32FC1 depth, uncompressed and lz4), written by `rosbags` into
# ${MATMAP_BENCH_DIR:-/tmp/matmap-bench} (not committed). Needs `pip install rosbags numpy`.
#
# Usage: scripts/bench-rosbag.sh [--decode]
# MATMAP_BENCH_PROFILE picks the cargo profile (default release).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/fetch-evo.sh
EVO="${MATMAP_EVO_DIR:-$PWD/.cache/evo/evo-1.38.1}"
DIR="${MATMAP_BENCH_DIR:-/tmp/matmap-bench}"
mkdir -p "$DIR"
python3 - "$DIR" <<'PY'
import sys
from pathlib import Path
import numpy as np
from rosbags.rosbag1 import Writer
from rosbags.typesys import Stores, get_typestore

ts = get_typestore(Stores.ROS1_NOETIC)
T = ts.types
W, H, FRAMES = 640, 480, 100
for comp in ["none", "lz4"]:
    path = Path(sys.argv[1]) / f"big_{comp}.bag"
    if path.exists():
        continue
    w = Writer(path)
    if comp == "lz4":
        w.set_compression(Writer.CompressionFormat.LZ4)
    w.open()
    rgb_c = w.add_connection("/camera/rgb/image_color", "sensor_msgs/msg/Image", typestore=ts)
    dep_c = w.add_connection("/camera/depth/image", "sensor_msgs/msg/Image", typestore=ts)
    rng = np.random.default_rng(0)
    y, x = np.mgrid[0:H, 0:W]
    for i in range(FRAMES):
        t = 1_311_868_164_000_000_000 + i * 33_333_333
        stamp = T["builtin_interfaces/msg/Time"](sec=t // 10**9, nanosec=t % 10**9)
        hdr = T["std_msgs/msg/Header"](seq=i, stamp=stamp, frame_id="cam")
        # Smooth images with some noise, so lz4 has something realistic to chew on.
        rgb = np.stack([(x + i) % 256, (y + 2 * i) % 256, (x ^ y) % 256], -1).astype(np.uint8)
        rgb = (rgb + rng.integers(0, 8, rgb.shape, dtype=np.uint8)).astype(np.uint8)
        depth = (1.0 + 0.002 * x + 0.001 * y + 0.01 * i).astype(np.float32)
        depth[rng.random(depth.shape) < 0.05] = np.nan
        img = T["sensor_msgs/msg/Image"]
        m = img(header=hdr, height=H, width=W, encoding="rgb8", is_bigendian=0, step=3 * W, data=rgb.reshape(-1))
        w.write(rgb_c, t, ts.serialize_ros1(m, "sensor_msgs/msg/Image"))
        m = img(header=hdr, height=H, width=W, encoding="32FC1", is_bigendian=0, step=4 * W, data=depth.view(np.uint8).reshape(-1))
        w.write(dep_c, t + 5_000_000, ts.serialize_ros1(m, "sensor_msgs/msg/Image"))
    w.close()
    print(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB)")
PY
cargo run --quiet --profile "${MATMAP_BENCH_PROFILE:-release}" -p matmap-data --example bag_throughput -- "$@" \
  "$EVO/test/data/ROS_example.bag" "$DIR/big_none.bag" "$DIR/big_lz4.bag"
