#!/usr/bin/env python3
"""Writes the small reference ROS 2 bags the Rust rosbag2 reader is tested against.

The bags are written by `rosbags` (pip install rosbags pillow numpy scipy), an implementation
that is not ours: its CDR serializer and its MCAP and SQLite writers. Four bags, the same
messages in each:

  mcap/        MCAP storage, one chunk per frame, uncompressed
  mcap_zstd/   MCAP storage, zstd-compressed chunks (rosbag2's "storage" compression)
  sqlite3/     SQLite storage (.db3)
  single.mcap  the MCAP file of mcap/ on its own, without metadata.yaml

Next to them `manifest.json` lists every message: topic, type, log time, header stamp and the
exact pixels (NaN as null, infinity as "inf"), the poses of /pose, and the camera poses of the
TF chain world -> camera_rgb_optical_frame computed here with scipy's Slerp (an independent
implementation of the interpolation), so the Rust test compares every field.

With `--evo DIR` it also writes `evo_poses.json`: what rosbags reads from evo's real bags
(ROS 2 `nav2_turtlebot.mcap` and `tf_example/`, ROS 1 `tf_example.bag` and `ROS_example.bag`):
topics, message counts, and camera poses of a TF chain or a PoseStamped topic, the TF chains
composed here by walking the tf tree up to the common ancestor and interpolating every dynamic
edge but the busiest with numpy and scipy's Slerp at the busiest edge's stamps.

Usage: scripts/make_ros2_bag_fixtures.py [--out crates/data/tests/fixtures/ros2] [--evo DIR]
"""

import argparse
import json
import shutil
import sys
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.typesys import Stores, get_typestore
from scipy.spatial.transform import Rotation, Slerp

sys.path.insert(0, str(Path(__file__).resolve().parent))
from make_bag_fixtures import (  # noqa: E402  (the ROS 1 fixtures' pixel patterns)
    H,
    PERIOD_NS,
    T0_NS,
    W,
    compressed_depth32,
    depth_m_pattern,
    depth_mm_pattern,
    flat,
    png_bytes,
    rgb_pattern,
)

TS = get_typestore(Stores.ROS2_HUMBLE)
T = TS.types
FRAMES = 3
IMG, CMP, INFO = "sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage", "sensor_msgs/msg/CameraInfo"
POSE, TF = "geometry_msgs/msg/PoseStamped", "tf2_msgs/msg/TFMessage"


def header(ns, frame_id="camera_rgb_optical_frame"):
    return T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9), frame_id=frame_id
    )


def image(ns, encoding, arr, step_pad=0, frame_id="camera_rgb_optical_frame"):
    h, w = arr.shape[:2]
    rows = arr.astype(arr.dtype.newbyteorder("<")).reshape(h, -1).view(np.uint8)
    step = rows.shape[1] + step_pad
    data = np.full((h, step), 0xAB, dtype=np.uint8)
    data[:, : rows.shape[1]] = rows
    return T[IMG](header=header(ns, frame_id), height=h, width=w, encoding=encoding, is_bigendian=0,
                  step=step, data=data.reshape(-1))


def camera_info(ns):
    fx, fy, cx, cy = 517.3, 516.5, 318.6, 255.3
    return T[INFO](
        header=header(ns), height=H, width=W, distortion_model="plumb_bob",
        d=np.array([0.2624, -0.9531, -0.0054, 0.0026, 1.1633]),
        k=np.array([fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0]),
        r=np.eye(3).reshape(-1), p=np.array([fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0]),
        binning_x=0, binning_y=0,
        roi=T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False),
    )


def quat(rot):
    x, y, z, w = rot.as_quat()
    return T["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w)


def transform(ns, parent, child, xyz, rot):
    return T["geometry_msgs/msg/TransformStamped"](
        header=header(ns, parent), child_frame_id=child,
        transform=T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=xyz[0], y=xyz[1], z=xyz[2]), rotation=quat(rot)),
    )


def world_odom(k):
    """world -> odom, one sample per frame."""
    return np.array([0.3 * k, -0.1 * k, 0.02 * k]), Rotation.from_euler("zyx", [0.2 * k, 0.05, 0.0])


def odom_base(j):
    """odom -> base, three samples per frame (the busiest edge, whose stamps the chain keeps)."""
    return np.array([0.5 + 0.05 * j, 0.1 * j, 0.0]), Rotation.from_euler("zyx", [-0.1 * j, 0.0, 0.03 * j])


BASE_CAMERA = (np.array([0.1, 0.0, 1.2]), Rotation.from_euler("zyx", [-np.pi / 2, 0.0, -np.pi / 2]))


def chain_expected(odom_stamps):
    """world -> camera at each odom -> base stamp inside the world -> odom span."""
    wo_t = np.array([T0_NS + k * PERIOD_NS for k in range(FRAMES)], dtype=np.float64) * 1e-9
    wo = [world_odom(k) for k in range(FRAMES)]
    slerp = Slerp(wo_t, Rotation.concatenate([r for _, r in wo]))
    out = []
    for j, ns in enumerate(odom_stamps):
        t = ns * 1e-9
        if t < wo_t[0] or t > wo_t[-1]:
            continue
        a = np.interp(t, wo_t, [x[0][0] for x in wo]), np.interp(t, wo_t, [x[0][1] for x in wo]), \
            np.interp(t, wo_t, [x[0][2] for x in wo])
        r_wo = slerp([t])[0]
        t_ob, r_ob = odom_base(j)
        t_bc, r_bc = BASE_CAMERA
        r = r_wo * r_ob * r_bc
        p = np.array(a) + r_wo.apply(t_ob + r_ob.apply(t_bc))
        out.append({"stamp_ns": int(ns), "xyz": p.tolist(), "xyzw": r.as_quat().tolist()})
    return out


def write_bag(path, storage, compressed=False, chunk_per_frame=False):
    if path.exists():
        shutil.rmtree(path)
    w = Writer(path, version=9, storage_plugin=storage)
    if compressed:
        w.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    w.open()
    conns = {}
    messages = []

    def put(topic, msgtype, log_ns, msg, expect, little=True):
        if topic not in conns:
            conns[topic] = w.add_connection(topic, msgtype, typestore=TS)
        w.write(conns[topic], log_ns, TS.serialize_cdr(msg, msgtype, little_endian=little))
        expect.update(topic=topic, type=msgtype.replace("/msg/", "/"), log_time_ns=log_ns)
        messages.append(expect)

    tf_static = transform(T0_NS, "base", "camera_rgb_optical_frame", *BASE_CAMERA)
    put("/tf_static", TF, T0_NS, T[TF](transforms=[tf_static]), dict(kind="tf"))
    odom_stamps = []
    for i in range(FRAMES):
        t = T0_NS + i * PERIOD_NS
        rec = t + 3_000_000
        rgb = rgb_pattern(i)
        put("/camera/rgb/camera_info", INFO, rec, camera_info(t),
            dict(stamp_ns=t, kind="camera_info", fx=517.3, fy=516.5, cx=318.6, cy=255.3, width=W, height=H))
        put("/camera/rgb/image_color", IMG, rec, image(t, "rgb8", rgb),
            dict(stamp_ns=t, encoding="rgb8", width=W, height=H, channels=3, pixels=flat(rgb)))
        td = t + 7_000_000
        dm = depth_m_pattern(i)
        put("/camera/depth/image", IMG, td + 1_000_000, image(td, "32FC1", dm, frame_id="camera_depth_optical_frame"),
            dict(stamp_ns=td, encoding="32FC1", width=W, height=H, channels=1, pixels=flat(dm)))
        dmm = depth_mm_pattern(i)
        put("/depth_mm_padded", IMG, rec, image(t, "16UC1", dmm, step_pad=6),
            dict(stamp_ns=t, encoding="16UC1", width=W, height=H, channels=1, pixels=flat(dmm)))
        put("/bgr8_padded", IMG, rec, image(t, "bgr8", rgb[:, :, ::-1].copy(), step_pad=3),
            dict(stamp_ns=t, encoding="bgr8", width=W, height=H, channels=3, pixels=flat(rgb)))
        put("/rgb8_big_endian_cdr", IMG, rec, image(t, "rgb8", rgb),
            dict(stamp_ns=t, encoding="rgb8", width=W, height=H, channels=3, pixels=flat(rgb)), little=False)
        put("/compressed/png", CMP, rec, T[CMP](header=header(t), format="png",
                                               data=np.frombuffer(png_bytes(rgb), dtype=np.uint8)),
            dict(stamp_ns=t, encoding="png", width=W, height=H, channels=3, pixels=flat(rgb)))
        data32, expect32 = compressed_depth32(t, dm)
        put("/compressed_depth_m", CMP, rec, T[CMP](header=header(t), format="32FC1; compressedDepth png",
                                                   data=np.frombuffer(data32, dtype=np.uint8)),
            dict(stamp_ns=t, encoding="32FC1", width=W, height=H, channels=1, pixels=flat(expect32)))
        xyz, rot = world_odom(i)
        pose = T[POSE](header=header(t, "world"), pose=T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=xyz[0], y=xyz[1], z=xyz[2]), orientation=quat(rot)))
        put("/pose", POSE, rec, pose, dict(kind="pose", stamp_ns=t, xyz=xyz.tolist(), xyzw=rot.as_quat().tolist()))
        tfs = [transform(t, "world", "odom", xyz, rot)]
        for s in range(3):
            j = 3 * i + s
            ts = t + s * PERIOD_NS // 3
            odom_stamps.append(ts)
            tfs.append(transform(ts, "odom", "base", *odom_base(j)))
        put("/tf", TF, rec, T[TF](transforms=tfs), dict(kind="tf"))
        if chunk_per_frame:
            w.storage.close_chunk()  # several chunks even in a small bag
    w.close()
    return messages, chain_expected(odom_stamps)


def iso(t):
    """(translation, Rotation) of a geometry_msgs Transform or Pose."""
    p = getattr(t, "translation", None) or getattr(t, "position")
    q = getattr(t, "rotation", None) or getattr(t, "orientation")
    return np.array([p.x, p.y, p.z]), Rotation.from_quat([q.x, q.y, q.z, q.w])


def compose(a, b):
    return a[0] + a[1].apply(b[0]), a[1] * b[1]


def inverse(a):
    r = a[1].inv()
    return -r.apply(a[0]), r


def evo_chain(reader, parent, child):
    """Camera poses of the chain parent -> child, as matmap defines them (docs/datasets.md)."""
    from rosbags.highlevel import AnyReader  # noqa: F401  (reader is an AnyReader)
    edges = {}  # child -> (parent, static, {stamp: iso})
    conns = [c for c in reader.connections if c.topic in ("/tf", "/tf_static")]
    for con, _, raw in reader.messages(connections=conns):
        for tf in reader.deserialize(raw, con.msgtype).transforms:
            p, c = tf.header.frame_id.lstrip("/"), tf.child_frame_id.lstrip("/")
            stamp = tf.header.stamp.sec + tf.header.stamp.nanosec * 1e-9
            e = edges.setdefault(c, (p, con.topic == "/tf_static", {}))
            e[2].setdefault(stamp, iso(tf.transform))

    def up(f):
        path = [f]
        while path[-1] in edges:
            path.append(edges[path[-1]][0])
        return path

    a, b = up(parent), up(child)
    common = next(f for f in a if f in b)
    down = b[: b.index(common)]  # child ... below common: edges traversed forward (reversed)
    rise = a[: a.index(common)]  # parent ... below common: edges traversed backward
    steps = [(f, False) for f in rise] + [(f, True) for f in reversed(down)]
    dynamic = [f for f, _ in steps if not edges[f][1]]
    busiest = max(dynamic, key=lambda f: len(edges[f][2]))
    out = []

    def at(f, t):
        _, static, samples = edges[f]
        ts = sorted(samples)
        if static:
            return samples[ts[-1]]
        if t in samples:
            return samples[t]
        if t < ts[0] or t > ts[-1]:
            return None
        k = int(np.searchsorted(ts, t))
        t0, t1 = ts[k - 1], ts[k]
        (p0, r0), (p1, r1) = samples[t0], samples[t1]
        u = (t - t0) / (t1 - t0)
        rot = Slerp([t0, t1], Rotation.concatenate([r0, r1]))([t])[0]
        return p0 + u * (p1 - p0), rot

    for t in sorted(edges[busiest][2]):
        pose = (np.zeros(3), Rotation.identity())
        ok = True
        for f, forward in steps:
            s = at(f, t)
            if s is None:
                ok = False
                break
            pose = compose(pose, s if forward else inverse(s))
        if ok:
            out.append((t, pose))
    return out


def evo_poses(data):
    from rosbags.highlevel import AnyReader
    cases = [
        ("nav2_turtlebot.mcap", ("map", "oakd_rgb_camera_optical_frame")),
        ("tf_example", ("odom", "base_link")),
        ("tf_example.bag", None),
        ("ROS_example.bag", "groundtruth"),
    ]
    out = {}
    for name, what in cases:
        with AnyReader([data / name]) as r:
            entry = {
                "topics": sorted([{"topic": c.topic, "type": c.msgtype.replace("/msg/", "/"), "messages": c.msgcount}
                                  for c in r.connections], key=lambda t: t["topic"]),
                "messages": r.message_count,
            }
            if what is None:  # the ROS 1 tf bag: its first parent -> child chain with a dynamic edge
                conns = [c for c in r.connections if c.topic == "/tf"]
                con, _, raw = next(r.messages(connections=conns))
                tf = r.deserialize(raw, con.msgtype).transforms[0]
                what = (tf.header.frame_id.lstrip("/"), tf.child_frame_id.lstrip("/"))
            if isinstance(what, tuple):
                poses = evo_chain(r, *what)
                entry["tf"] = {"parent": what[0], "child": what[1]}
            else:
                conns = [c for c in r.connections if c.topic == what]
                poses = []
                for con, _, raw in r.messages(connections=conns):
                    m = r.deserialize(raw, con.msgtype)
                    poses.append((m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, iso(m.pose)))
                poses.sort(key=lambda p: p[0])
                entry["pose_topic"] = what
            entry["pose_count"] = len(poses)
            step = max(1, len(poses) // 40)
            entry["samples"] = [{"index": k, "t": poses[k][0], "xyz": poses[k][1][0].tolist(),
                                 "xyzw": poses[k][1][1].as_quat().tolist()} for k in range(0, len(poses), step)]
            out[name] = entry
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent.parent / "crates/data/tests/fixtures/ros2"))
    ap.add_argument("--evo", help="evo-1.38.1 folder (with test/data/)")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    manifest = {"width": W, "height": H, "bags": {}}
    for name, storage, compressed, per_frame in [
        ("mcap", StoragePlugin.MCAP, False, True),
        ("mcap_zstd", StoragePlugin.MCAP, True, False),
        ("sqlite3", StoragePlugin.SQLITE3, False, False),
    ]:
        msgs, chain = write_bag(out / name, storage, compressed, per_frame)
        manifest["bags"][name] = {"storage": "mcap" if storage == StoragePlugin.MCAP else "sqlite3",
                                  "chunks": FRAMES if per_frame else (1 if storage == StoragePlugin.MCAP else None),
                                  "compression": "zstd" if compressed else "none"}
        manifest["messages"] = msgs
        manifest["tf_chain"] = chain
    shutil.copy(next((out / "mcap").glob("*.mcap")), out / "single.mcap")
    manifest["bags"]["single.mcap"] = dict(manifest["bags"]["mcap"])
    (out / "manifest.json").write_text(json.dumps(manifest, separators=(",", ":")) + "\n")
    if args.evo:
        (out / "evo_poses.json").write_text(json.dumps(evo_poses(Path(args.evo) / "test/data"), indent=1) + "\n")
    for f in sorted(out.rglob("*")):
        if f.is_file():
            print(f"{f.stat().st_size:8d}  {f}")


if __name__ == "__main__":
    main()
