#!/usr/bin/env python3
"""Writes a TUM RGB-D folder as a ROS 2 bag with `rosbags` (pip install rosbags numpy pillow):
an independent writer, so `matmap` reading the bag is checked against a serializer that is not
its own.

Topics (the TUM bag names): /camera/rgb/image_color (rgb8), /camera/depth/image (32FC1 metres,
NaN where there is no depth), /camera/rgb/camera_info (from camera.json or the freiburg preset
given), and, from groundtruth.txt, /pose (geometry_msgs/PoseStamped in `world`) and /tf
(world -> camera_rgb_optical_frame). Log time = header stamp.

Usage: scripts/tum-to-ros2-bag.py SEQ OUT [--storage mcap|sqlite3] [--zstd]
"""

import argparse
import json
from pathlib import Path

import numpy as np
from PIL import Image as PILImage
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.typesys import Stores, get_typestore

TS = get_typestore(Stores.ROS2_HUMBLE)
T = TS.types


def listing(path):
    rows = []
    for line in path.read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            rows.append(line.split())
    return rows


def header(t, frame):
    ns = round(float(t) * 1e9)
    return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
                                    frame_id=frame), ns


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("seq", type=Path)
    ap.add_argument("out", type=Path)
    ap.add_argument("--storage", choices=["mcap", "sqlite3"], default="mcap")
    ap.add_argument("--zstd", action="store_true", help="zstd-compressed MCAP chunks")
    a = ap.parse_args()
    cam = json.loads((a.seq / "camera.json").read_text())
    plugin = StoragePlugin.MCAP if a.storage == "mcap" else StoragePlugin.SQLITE3
    w = Writer(a.out, version=9, storage_plugin=plugin)
    if a.zstd:
        w.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    w.open()
    conns = {}

    def put(topic, msgtype, ns, msg):
        if topic not in conns:
            conns[topic] = w.add_connection(topic, msgtype, typestore=TS)
        w.write(conns[topic], ns, TS.serialize_cdr(msg, msgtype))

    events = []
    for t, f in listing(a.seq / "rgb.txt"):
        events.append((float(t), "rgb", t, f))
    for t, f in listing(a.seq / "depth.txt"):
        events.append((float(t), "depth", t, f))
    gt = a.seq / "groundtruth.txt"
    for row in listing(gt) if gt.is_file() else []:
        events.append((float(row[0]), "pose", row[0], row[1:]))
    events.sort(key=lambda e: e[0])
    fx, fy, cx, cy = cam["fx"], cam["fy"], cam["cx"], cam["cy"]
    for _, kind, t, what in events:
        if kind == "rgb":
            rgb = np.array(PILImage.open(a.seq / what).convert("RGB"))
            h, ns = header(t, "camera_rgb_optical_frame")
            put("/camera/rgb/image_color", "sensor_msgs/msg/Image", ns, T["sensor_msgs/msg/Image"](
                header=h, height=rgb.shape[0], width=rgb.shape[1], encoding="rgb8", is_bigendian=0,
                step=rgb.shape[1] * 3, data=rgb.reshape(-1)))
            put("/camera/rgb/camera_info", "sensor_msgs/msg/CameraInfo", ns, T["sensor_msgs/msg/CameraInfo"](
                header=h, height=cam["height"], width=cam["width"], distortion_model="plumb_bob",
                d=np.zeros(5), k=np.array([fx, 0, cx, 0, fy, cy, 0, 0, 1.0]), r=np.eye(3).reshape(-1),
                p=np.array([fx, 0, cx, 0, 0, fy, cy, 0, 0, 0, 1.0, 0]), binning_x=0, binning_y=0,
                roi=T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0,
                                                          do_rectify=False)))
        elif kind == "depth":
            raw = np.array(PILImage.open(a.seq / what)).astype(np.float32)
            d = (raw / np.float32(cam["depth_scale"])).astype(np.float32)
            d[raw == 0] = np.nan
            h, ns = header(t, "camera_rgb_optical_frame")
            put("/camera/depth/image", "sensor_msgs/msg/Image", ns, T["sensor_msgs/msg/Image"](
                header=h, height=d.shape[0], width=d.shape[1], encoding="32FC1", is_bigendian=0,
                step=d.shape[1] * 4, data=d.reshape(-1).view(np.uint8)))
        else:
            tx, ty, tz, qx, qy, qz, qw = map(float, what[:7])
            h, ns = header(t, "world")
            q = T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw)
            put("/pose", "geometry_msgs/msg/PoseStamped", ns, T["geometry_msgs/msg/PoseStamped"](
                header=h, pose=T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=tx, y=ty, z=tz),
                                                           orientation=q)))
            tf = T["geometry_msgs/msg/TransformStamped"](header=h, child_frame_id="camera_rgb_optical_frame",
                transform=T["geometry_msgs/msg/Transform"](translation=T["geometry_msgs/msg/Vector3"](x=tx, y=ty, z=tz),
                                                           rotation=q))
            put("/tf", "tf2_msgs/msg/TFMessage", ns, T["tf2_msgs/msg/TFMessage"](transforms=[tf]))
    w.close()
    print(f"{a.out}: {len(events)} records from {a.seq} ({a.storage}{', zstd' if a.zstd else ''})")


if __name__ == "__main__":
    main()
