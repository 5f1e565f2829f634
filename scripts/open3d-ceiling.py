#!/usr/bin/env python3
"""The geometric peer for the mapper's ceiling (not a test): fuses a matmap synthetic sequence with
Open3D's TSDF (VoxelBlockGrid, ground-truth poses, every `--every`-th frame), writes the surface it
extracts as an unlabelled matmap map folder (map.ply in its layout, no objects, the ground-truth
trajectory, a manifest; docs/formats.md) and scores it with `matmap eval map --align poses`, so the
ceiling and the geometric agreement are matmap's own (docs/evaluation.md). It prints those and the
geometric coverage (the share of ground-truth object voxels holding a point: 1 − unmapped).

Compare with a map of the same sequence made with `matmap map --poses groundtruth`, scored by
`matmap eval map` in the same way.

Open3D is a peer here, never a dependency of matmap: pip install open3d-cpu numpy scipy
(Open3D needs libusb-1.0-0).

Usage: scripts/open3d-ceiling.py SEQUENCE OUT_DIR [--matmap BIN] [--voxel 0.015]
                                 [--trunc-voxels 4] [--weight 3] [--every 1]
"""
import argparse
import json
import os
import shutil
import struct
import subprocess
import sys

import numpy as np

MAP_FORMAT = "matmap-map-folder/1"
MATERIALS = "cardboard,ceramic,cloth,glass,metal,paper,plastic,rubber,sponge,wood,other"
PROPERTIES = [
    ("float", "x"), ("float", "y"), ("float", "z"),
    ("uchar", "red"), ("uchar", "green"), ("uchar", "blue"),
    ("uchar", "material"), ("int", "instance"), ("ushort", "class"), ("float", "confidence"),
    ("uchar", "top1_material"), ("float", "top1_probability"),
    ("uchar", "top2_material"), ("float", "top2_probability"),
    ("uchar", "top3_material"), ("float", "top3_probability"),
]


def read_list(seq, name):
    with open(os.path.join(seq, name)) as f:
        return [l.split() for l in f if l.strip() and not l.startswith("#")]


def fuse(seq, voxel, trunc_voxels, weight, every):
    import open3d as o3d
    from scipy.spatial.transform import Rotation

    cam = json.load(open(os.path.join(seq, "camera.json")))
    k = o3d.core.Tensor(np.array([[cam["fx"], 0, cam["cx"]], [0, cam["fy"], cam["cy"]], [0, 0, 1]]))
    poses = {float(l[0]): np.array(list(map(float, l[1:8]))) for l in read_list(seq, "groundtruth.txt")}
    stamps = np.array(sorted(poses))
    grid = o3d.t.geometry.VoxelBlockGrid(
        attr_names=("tsdf", "weight", "color"),
        attr_dtypes=(o3d.core.float32, o3d.core.float32, o3d.core.float32),
        attr_channels=((1), (1), (3)),
        voxel_size=voxel,
        block_resolution=16,
        block_count=50000,
    )
    scale = float(cam["depth_scale"])
    for i, (r, d) in enumerate(zip(read_list(seq, "rgb.txt"), read_list(seq, "depth.txt"))):
        if i % every:
            continue
        p = poses[stamps[np.abs(stamps - float(d[0])).argmin()]]
        world_from_camera = np.eye(4)
        world_from_camera[:3, :3] = Rotation.from_quat(p[3:7]).as_matrix()
        world_from_camera[:3, 3] = p[:3]
        extrinsic = o3d.core.Tensor(np.linalg.inv(world_from_camera))
        dimg = o3d.t.io.read_image(os.path.join(seq, d[1]))
        cimg = o3d.t.io.read_image(os.path.join(seq, r[1]))
        blocks = grid.compute_unique_block_coordinates(dimg, k, extrinsic, scale, 4.0, float(trunc_voxels))
        grid.integrate(blocks, dimg, cimg, k, extrinsic, scale, 4.0, float(trunc_voxels))
    return grid.extract_point_cloud(weight_threshold=weight).point.positions.numpy()


def fnv1a64(data):
    h = 0xCBF29CE484222325
    for b in data:
        h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return f"{h:016x}"


def write_map_folder(out, points, seq):
    os.makedirs(out, exist_ok=True)
    header = "ply\nformat binary_little_endian 1.0\n"
    header += f"comment materials: {MATERIALS} (255 = unlabeled)\ncomment classes: none\n"
    header += f"element vertex {len(points)}\n"
    header += "".join(f"property {t} {n}\n" for t, n in PROPERTIES) + "end_header\n"
    record = struct.Struct("<3f3BBiHfBfBfBf")
    body = b"".join(record.pack(*p, 128, 128, 128, 255, 0, 0, 1.0, 255, 0.0, 255, 0.0, 255, 0.0) for p in points)
    files = {"map.ply": header.encode() + body, "objects.json": b"[]\n"}
    with open(os.path.join(seq, "groundtruth.txt"), "rb") as f:
        files["trajectory.txt"] = f.read()
    for name, data in files.items():
        with open(os.path.join(out, name), "wb") as f:
            f.write(data)
    manifest = {
        "format": MAP_FORMAT,
        "files": [{"name": n, "bytes": len(d), "fnv1a64": fnv1a64(d)} for n, d in files.items()],
    }
    with open(os.path.join(out, "manifest.json"), "w") as f:
        json.dump(manifest, f, indent=2)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("sequence")
    ap.add_argument("out")
    ap.add_argument("--matmap", default=shutil.which("matmap") or "target/debug/matmap")
    ap.add_argument("--voxel", type=float, default=0.015)
    ap.add_argument("--trunc-voxels", type=float, default=4.0)
    ap.add_argument("--weight", type=float, default=3.0)
    ap.add_argument("--every", type=int, default=1)
    a = ap.parse_args()
    if not os.path.exists(os.path.join(a.sequence, "ground_truth.ply")):
        sys.exit(f"{a.sequence}: no ground_truth.ply (written by `matmap synth`)")
    points = fuse(a.sequence, a.voxel, a.trunc_voxels, a.weight, a.every)
    if len(points) == 0:
        sys.exit(f"{a.sequence}: Open3D extracted no surface")
    write_map_folder(a.out, points, a.sequence)
    run = subprocess.run(
        [a.matmap, "eval", "map", a.out, "--ground-truth", a.sequence, "--align", "poses", "--json"],
        capture_output=True, text=True,
    )
    if run.returncode != 0:
        sys.exit(f"matmap eval map {a.out}: {run.stderr.strip()}")
    j = json.loads(run.stdout)
    gt = sum(m["gt_voxels"] for m in j["per_material"])
    unmapped = sum(m["errors"]["missed_unmapped"] for m in j["per_material"])
    print(
        f"Open3D TSDF voxel {a.voxel} m, truncation {a.trunc_voxels} voxels, weight >= {a.weight}, "
        f"every {a.every}: {len(points)} points, ceiling mean IoU {j['ceiling_mean_iou']:.3f}, "
        f"geometric coverage {1 - unmapped / max(gt, 1):.3f}, agreement {j['geometric_agreement']:.3f}"
    )


if __name__ == "__main__":
    main()
