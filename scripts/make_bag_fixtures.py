#!/usr/bin/env python3
"""Writes the small reference ROS1 bags the Rust bag reader is tested against.

The bags are written by `rosbags` (pip install rosbags pillow numpy), an implementation that is
not ours, so the Rust reader is checked against an independent writer and serializer. Next to
the bags it writes `manifest.json`: for every message of every bag the header stamp, the record
time and the exact pixels that went in (NaN written as null), so the Rust test can compare every
pixel. With `--evo DIR` it also writes `evo_bags.json`: what rosbags reports for evo's real
`ROS_example.bag` and `tf_example.bag` (topics, types, message counts, chunk count, compression
and time span), so the Rust test asserts the same figures.

Usage: scripts/make_bag_fixtures.py [--out crates/data/tests/fixtures/bags] [--evo DIR]
"""

import argparse
import io
import json
import math
import struct
from pathlib import Path

import numpy as np
from PIL import Image as PILImage
from rosbags.rosbag1 import Reader, Writer
from rosbags.typesys import Stores, get_typestore

TS = get_typestore(Stores.ROS1_NOETIC)
Header = TS.types["std_msgs/msg/Header"]
Time = TS.types["builtin_interfaces/msg/Time"]
Image = TS.types["sensor_msgs/msg/Image"]
CompressedImage = TS.types["sensor_msgs/msg/CompressedImage"]
CameraInfo = TS.types["sensor_msgs/msg/CameraInfo"]
RegionOfInterest = TS.types["sensor_msgs/msg/RegionOfInterest"]

W, H = 16, 12
FRAMES = 3
T0_NS = 1_311_868_164_000_000_000  # a TUM-era epoch, as in the fr1 bags
PERIOD_NS = 100_000_000  # 10 Hz
# compressed_depth_image_transport defaults (depth_max 10 m, depth_quantization 100).
DEPTH_MAX = np.float32(10.0)
DEPTH_Z0 = np.float32(100.0)


def header(stamp_ns, frame_id="camera_rgb_optical_frame", seq=0):
    return Header(seq=seq, stamp=Time(sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9), frame_id=frame_id)


def rgb_pattern(i):
    """A colour pattern distinct per pixel, channel and frame."""
    y, x = np.mgrid[0:H, 0:W]
    r = (x * 13 + y * 7 + i * 31) % 256
    g = (x * 5 + y * 17 + i * 11 + 40) % 256
    b = (x * y + i * 3 + 90) % 256
    return np.stack([r, g, b], axis=-1).astype(np.uint8)


def depth_m_pattern(i):
    """Depth in metres with NaN holes, +inf and a zero (all invalid for the reader)."""
    y, x = np.mgrid[0:H, 0:W]
    d = (0.5 + 0.01 * x + 0.1 * y + 0.05 * i).astype(np.float32)
    d[(x + y + i) % 7 == 0] = np.nan
    d[0, W - 1] = np.inf
    d[H - 1, 0] = 0.0
    return d


def depth_mm_pattern(i):
    y, x = np.mgrid[0:H, 0:W]
    d = (500 + 37 * x + 211 * y + 13 * i).astype(np.uint16)
    d[(x * y + i) % 5 == 0] = 0
    return d


def block_pattern(i):
    """Flat 8x8 colour blocks: JPEG (quality 100, 4:4:4) reproduces them exactly."""
    y, x = np.mgrid[0:H, 0:W]
    bx, by = x // 8, y // 8
    r = 40 + 80 * bx + 20 * i
    g = 60 + 60 * by
    b = 200 - 50 * bx - 30 * by
    return np.stack([r, g, b], axis=-1).astype(np.uint8)


def png_bytes(arr, mode=None):
    buf = io.BytesIO()
    PILImage.fromarray(arr, mode=mode).save(buf, format="PNG")
    return buf.getvalue()


def png16_bytes(arr):
    """16-bit greyscale PNG, bit-exact (Pillow's I;16 mode)."""
    img = PILImage.frombytes("I;16", (arr.shape[1], arr.shape[0]), arr.astype("<u2").tobytes())
    buf = io.BytesIO()
    img.save(buf, format="PNG")
    out = buf.getvalue()
    back = np.array(PILImage.open(io.BytesIO(out)), dtype=np.uint16)
    assert np.array_equal(back, arr), "16-bit PNG round trip failed"
    return out


def image_msg(stamp_ns, encoding, arr, step_pad=0, bigendian=False, frame_id="camera_rgb_optical_frame"):
    h, w = arr.shape[:2]
    if arr.dtype == np.uint16:
        raw = arr.astype(">u2" if bigendian else "<u2")
    elif arr.dtype == np.float32:
        raw = arr.astype(">f4" if bigendian else "<f4")
    else:
        raw = arr
    rows = raw.reshape(h, -1).view(np.uint8)
    step = rows.shape[1] + step_pad
    data = np.zeros((h, step), dtype=np.uint8)
    data[:, : rows.shape[1]] = rows
    data[:, rows.shape[1] :] = 0xAB  # padding bytes the reader must skip
    return Image(
        header=header(stamp_ns, frame_id),
        height=h,
        width=w,
        encoding=encoding,
        is_bigendian=1 if bigendian else 0,
        step=step,
        data=data.reshape(-1),
    )


def compressed_msg(stamp_ns, fmt, data):
    return CompressedImage(header=header(stamp_ns), format=fmt, data=np.frombuffer(data, dtype=np.uint8))


def rvl_encode(px):
    """RVL (Wilson 2017), as compressed_depth_image_transport's `rvl` codec writes it:
    alternating (zero count, non-zero count, zigzag deltas of the non-zeros) as variable-length
    3-bit nibbles with a continuation bit, packed eight per little-endian 32-bit word from the
    most significant nibble down."""
    words, state = [], {"word": 0, "n": 0}

    def put(v):
        while True:
            nibble = v & 7
            v >>= 3
            if v:
                nibble |= 8
            state["word"] = ((state["word"] << 4) | nibble) & 0xFFFFFFFF
            state["n"] += 1
            if state["n"] == 8:
                words.append(state["word"])
                state["word"], state["n"] = 0, 0
            if not v:
                break

    px = [int(v) for v in px.reshape(-1)]
    i, prev = 0, 0
    while i < len(px):
        z = 0
        while i + z < len(px) and px[i + z] == 0:
            z += 1
        put(z)
        i += z
        nz = 0
        while i + nz < len(px) and px[i + nz] != 0:
            nz += 1
        put(nz)
        for v in px[i : i + nz]:
            d = v - prev
            put(((d << 1) ^ (d >> 31)) & 0xFFFFFFFF)
            prev = v
        i += nz
    if state["n"]:
        words.append((state["word"] << (4 * (8 - state["n"]))) & 0xFFFFFFFF)
    return struct.pack(f"<{len(words)}I", *words)


def rvl_payload(arr):
    """compressedDepth rvl data after the 12-byte header: u32 width, u32 height, RVL stream."""
    return struct.pack("<II", arr.shape[1], arr.shape[0]) + rvl_encode(arr)


def compressed_depth32(stamp_ns, d, codec="png"):
    """`32FC1; compressedDepth` as compressed_depth_image_transport's encoder writes it.

    Quantisation (codec.cpp): A = z0 (z0 + 1), B = 1 - A / depth_max, v = A / d + B truncated to
    u16 where d < depth_max, else 0; all in float32. Header: i32 format (0 = INV_DEPTH), f32 A,
    f32 B, then the 16-bit PNG of v. The decoder gives A / (v - B), NaN where v == 0.
    """
    a = np.float32(DEPTH_Z0 * (DEPTH_Z0 + np.float32(1.0)))
    b = np.float32(np.float32(1.0) - a / DEPTH_MAX)
    v = np.zeros(d.shape, dtype=np.uint16)
    with np.errstate(divide="ignore", invalid="ignore"):
        # NaN compares false, as in C++; d == 0 would give A / 0 = inf, whose cast to u16 is
        # undefined in C++ (0 on x86), so it is written as 0 (invalid) here.
        ok = (d < DEPTH_MAX) & (d > 0)
        q = (a / d[ok] + b).astype(np.float32)
    v[ok] = np.trunc(q).astype(np.uint16)
    cfg = struct.pack("<iff", 0, a, b)
    with np.errstate(divide="ignore"):
        expect = np.where(v != 0, a / (v.astype(np.float32) - b), np.float32(np.nan)).astype(np.float32)
    return cfg + (png16_bytes(v) if codec == "png" else rvl_payload(v)), expect


def compressed_depth16(stamp_ns, d, codec="png"):
    """`16UC1; compressedDepth`: the same 12-byte header (unused), then the raw mm image."""
    cfg = struct.pack("<iff", 0, 0.0, 0.0)
    return cfg + (png16_bytes(d) if codec == "png" else rvl_payload(d))


def camera_info(stamp_ns):
    fx, fy, cx, cy = 517.3, 516.5, 318.6, 255.3  # TUM fr1 RGB
    return CameraInfo(
        header=header(stamp_ns),
        height=H,
        width=W,
        distortion_model="plumb_bob",
        D=np.array([0.2624, -0.9531, -0.0054, 0.0026, 1.1633]),
        K=np.array([fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0]),
        R=np.array([1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0]),
        P=np.array([fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0]),
        binning_x=0,
        binning_y=0,
        roi=RegionOfInterest(x_offset=0, y_offset=0, height=0, width=0, do_rectify=False),
    )


def flat(arr):
    """Pixels as a flat JSON list; NaN as null and infinity as "inf" (JSON has neither)."""
    out = []
    for v in arr.reshape(-1).tolist():
        if isinstance(v, float) and math.isnan(v):
            out.append(None)
        elif isinstance(v, float) and math.isinf(v):
            out.append("inf")
        else:
            out.append(v)
    return out


def write_bag(path, compression):
    """One bag: TUM-topic RGB-D frames plus one topic per encoding under test."""
    if path.exists():
        path.unlink()
    w = Writer(path)
    if compression != "none":
        w.set_compression({"bz2": Writer.CompressionFormat.BZ2, "lz4": Writer.CompressionFormat.LZ4}[compression])
    w.chunk_threshold = 8 * 1024  # several chunks even in a small bag
    w.open()
    topics = {}
    messages = []

    def conn(topic, msgtype):
        if topic not in topics:
            topics[topic] = w.add_connection(topic, msgtype, typestore=TS)
        return topics[topic]

    def put(topic, msgtype, record_ns, msg, expect):
        c = conn(topic, msgtype)
        w.write(c, record_ns, TS.serialize_ros1(msg, msgtype))
        expect.update(topic=topic, type=msgtype.replace("/msg/", "/"), record_time_ns=record_ns)
        messages.append(expect)

    img_t = "sensor_msgs/msg/Image"
    cmp_t = "sensor_msgs/msg/CompressedImage"
    info_t = "sensor_msgs/msg/CameraInfo"
    for i in range(FRAMES):
        t = T0_NS + i * PERIOD_NS
        rec = t + 3_000_000  # record time lags the header stamp, as in real bags
        rgb = rgb_pattern(i)
        put("/camera/rgb/camera_info", info_t, rec, camera_info(t),
            dict(stamp_ns=t, kind="camera_info", fx=517.3, fy=516.5, cx=318.6, cy=255.3, width=W, height=H))
        put("/camera/rgb/image_color", img_t, rec, image_msg(t, "rgb8", rgb),
            dict(stamp_ns=t, encoding="rgb8", width=W, height=H, channels=3, pixels=flat(rgb)))
        td = t + 7_000_000  # depth 7 ms after RGB: associated within 0.02 s
        dm = depth_m_pattern(i)
        put("/camera/depth/image", img_t, td + 1_000_000, image_msg(td, "32FC1", dm, frame_id="camera_depth_optical_frame"),
            dict(stamp_ns=td, encoding="32FC1", width=W, height=H, channels=1, pixels=flat(dm)))
        dmm = depth_mm_pattern(i)
        put("/depth_mm_padded", img_t, rec, image_msg(t, "16UC1", dmm, step_pad=6),
            dict(stamp_ns=t, encoding="16UC1", width=W, height=H, channels=1, pixels=flat(dmm)))
        put("/depth_mm_bigendian", img_t, rec, image_msg(t, "16UC1", dmm, bigendian=True),
            dict(stamp_ns=t, encoding="16UC1", width=W, height=H, channels=1, pixels=flat(dmm)))
        put("/depth_m_bigendian", img_t, rec, image_msg(t, "32FC1", dm, bigendian=True),
            dict(stamp_ns=t, encoding="32FC1", width=W, height=H, channels=1, pixels=flat(dm)))
        put("/bgr8_padded", img_t, rec, image_msg(t, "bgr8", rgb[:, :, ::-1].copy(), step_pad=3),
            dict(stamp_ns=t, encoding="bgr8", width=W, height=H, channels=3, pixels=flat(rgb)))
        rgba = np.concatenate([rgb, np.full((H, W, 1), 200 + i, np.uint8)], axis=-1)
        put("/rgba8", img_t, rec, image_msg(t, "rgba8", rgba),
            dict(stamp_ns=t, encoding="rgba8", width=W, height=H, channels=4, pixels=flat(rgba)))
        put("/bgra8", img_t, rec, image_msg(t, "bgra8", rgba[:, :, [2, 1, 0, 3]].copy()),
            dict(stamp_ns=t, encoding="bgra8", width=W, height=H, channels=4, pixels=flat(rgba)))
        mono = rgb[:, :, 0].copy()
        put("/mono8", img_t, rec, image_msg(t, "mono8", mono),
            dict(stamp_ns=t, encoding="mono8", width=W, height=H, channels=1, pixels=flat(mono)))
        put("/mono16", img_t, rec, image_msg(t, "mono16", dmm),
            dict(stamp_ns=t, encoding="mono16", width=W, height=H, channels=1, pixels=flat(dmm)))
        put("/compressed/png", cmp_t, rec, compressed_msg(t, "png", png_bytes(rgb)),
            dict(stamp_ns=t, encoding="png", width=W, height=H, channels=3, pixels=flat(rgb)))
        blocks = block_pattern(i)
        buf = io.BytesIO()
        PILImage.fromarray(blocks).save(buf, format="JPEG", quality=100, subsampling=0)
        put("/compressed/jpeg", cmp_t, rec, compressed_msg(t, "rgb8; jpeg compressed bgr8", buf.getvalue()),
            dict(stamp_ns=t, encoding="jpeg", width=W, height=H, channels=3, pixels=flat(blocks)))
        put("/compressed_depth_mm", cmp_t, rec, compressed_msg(t, "16UC1; compressedDepth", compressed_depth16(t, dmm)),
            dict(stamp_ns=t, encoding="16UC1", width=W, height=H, channels=1, pixels=flat(dmm)))
        data32, expect32 = compressed_depth32(t, dm)
        put("/compressed_depth_m", cmp_t, rec, compressed_msg(t, "32FC1; compressedDepth png", data32),
            dict(stamp_ns=t, encoding="32FC1", width=W, height=H, channels=1, pixels=flat(expect32)))
        put("/compressed_depth_rvl_mm", cmp_t, rec,
            compressed_msg(t, "16UC1; compressedDepth rvl", compressed_depth16(t, dmm, "rvl")),
            dict(stamp_ns=t, encoding="16UC1", width=W, height=H, channels=1, pixels=flat(dmm)))
        data32, expect32 = compressed_depth32(t, dm, "rvl")
        put("/compressed_depth_rvl_m", cmp_t, rec, compressed_msg(t, "32FC1; compressedDepth rvl", data32),
            dict(stamp_ns=t, encoding="32FC1", width=W, height=H, channels=1, pixels=flat(expect32)))
    w.close()
    return messages


def strip_index(src, dst):
    """Copy of `src` with the index (connections + chunk infos after the last chunk) cut off
    and `index_pos` zeroed, as a recording that was interrupted leaves it."""
    data = bytearray(src.read_bytes())
    pos = 13
    hlen = struct.unpack_from("<I", data, pos)[0]
    p = pos + 4
    index_pos = None
    while p < pos + 4 + hlen:
        flen = struct.unpack_from("<I", data, p)[0]
        field = data[p + 4 : p + 4 + flen]
        if field.startswith(b"index_pos="):
            index_pos = struct.unpack_from("<Q", field, len(b"index_pos="))[0]
            struct.pack_into("<Q", data, p + 4 + len(b"index_pos="), 0)
        p += 4 + flen
    assert index_pos, "no index_pos in bag header"
    dst.write_bytes(bytes(data[:index_pos]))


def chunk_compression(path, pos):
    """The `compression` field of the CHUNK record at `pos` (rosbags does not expose it)."""
    with open(path, "rb") as f:
        f.seek(pos)
        hlen = struct.unpack("<I", f.read(4))[0]
        head = f.read(hlen)
    p = 0
    while p < len(head):
        flen = struct.unpack_from("<I", head, p)[0]
        name, _, value = head[p + 4 : p + 4 + flen].partition(b"=")
        if name == b"compression":
            return value.decode()
        p += 4 + flen
    raise ValueError(f"{path}: chunk at {pos} has no compression field")


def reader_summary(path):
    """What rosbags reports for a bag."""
    with Reader(path) as r:
        compression = {}
        for info in r.chunk_infos:
            kind = chunk_compression(path, info.pos)
            compression[kind] = compression.get(kind, 0) + 1
        topics = [
            {"topic": t, "type": info.msgtype.replace("/msg/", "/"), "messages": info.msgcount}
            for t, info in sorted(r.topics.items())
        ]
        return {
            "topics": topics,
            "compression": compression,
            "messages": r.message_count,
            "chunks": len(r.chunk_infos),
            "connections": len(r.connections),
            # rosbags reports end_time as the last message time + 1 ns.
            "start_ns": r.start_time,
            "end_ns": r.end_time - 1,
        }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent.parent / "crates/data/tests/fixtures/bags"))
    ap.add_argument("--evo", help="evo-1.38.1 folder (with test/data/*.bag)")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    manifest = {"width": W, "height": H, "bags": {}}
    for comp in ["none", "bz2", "lz4"]:
        path = out / f"images_{comp}.bag"
        msgs = write_bag(path, comp)
        manifest["bags"][path.name] = {"compression": comp, "indexed": True, "summary": reader_summary(path)}
        manifest["messages"] = msgs  # identical content in every bag
    for comp in ["none", "lz4"]:
        src = out / f"images_{comp}.bag"
        dst = out / f"images_{comp}_unindexed.bag"
        strip_index(src, dst)
        manifest["bags"][dst.name] = {"compression": comp, "indexed": False,
                                      "summary": manifest["bags"][src.name]["summary"]}
    (out / "manifest.json").write_text(json.dumps(manifest, separators=(",", ":")) + "\n")
    if args.evo:
        data = Path(args.evo) / "test/data"
        evo = {name: reader_summary(data / name) for name in ["ROS_example.bag", "tf_example.bag"]}
        (out / "evo_bags.json").write_text(json.dumps(evo, indent=1) + "\n")
    for f in sorted(out.iterdir()):
        print(f"{f.stat().st_size:8d}  {f}")


if __name__ == "__main__":
    main()
