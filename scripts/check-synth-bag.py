#!/usr/bin/env python3
"""Oracle check of `matmap synth --bag`: reads DIR/sequence.bag with the independent `rosbags`
library (pip install rosbags) and compares every message with the TUM folder DIR/sequence.

Usage: scripts/check-synth-bag.py DIR
"""
import sys
from pathlib import Path

import numpy as np
from PIL import Image
from rosbags.highlevel import AnyReader

root = Path(sys.argv[1])
seq = root / "sequence"
def tum_list(name):
    rows = []
    for line in (seq / name).read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            t, f = line.split()[:2]
            rows.append((t, f))
    return rows
rgb, depth = tum_list("rgb.txt"), tum_list("depth.txt")
import json
cam = json.loads((seq / "camera.json").read_text())
counts = {}
with AnyReader([root / "sequence.bag"]) as reader:
    k = {"/camera/rgb/image_color": 0, "/camera/depth/image": 0, "/camera/rgb/camera_info": 0}
    for conn, t, raw in reader.messages():
        msg = reader.deserialize(raw, conn.msgtype)
        i = k[conn.topic]
        k[conn.topic] += 1
        stamp = f"{msg.header.stamp.sec}.{msg.header.stamp.nanosec // 1000:06d}"
        if conn.topic == "/camera/rgb/image_color":
            assert stamp == rgb[i][0], (stamp, rgb[i][0])
            ref = np.asarray(Image.open(seq / rgb[i][1]))
            got = np.frombuffer(msg.data, np.uint8).reshape(msg.height, msg.width, 3)
            assert msg.encoding == "rgb8" and (got == ref).all()
        elif conn.topic == "/camera/depth/image":
            assert stamp == depth[i][0]
            ref = np.asarray(Image.open(seq / depth[i][1])).astype(np.float64) / cam["depth_scale"]
            got = np.frombuffer(msg.data, np.float32).reshape(msg.height, msg.width)
            assert msg.encoding == "32FC1"
            assert (np.isnan(got) == (ref == 0)).all()
            ok = ref > 0
            assert np.abs(got[ok] - ref[ok]).max() < 1e-6
        else:
            assert abs(msg.K[0] - cam["fx"]) < 1e-9 and abs(msg.K[2] - cam["cx"]) < 1e-9 and msg.width == cam["width"]
    counts = k
assert all(v == len(rgb) for v in counts.values()), counts
print(f"sequence.bag OK: {counts} match the TUM folder ({len(rgb)} frames)")
