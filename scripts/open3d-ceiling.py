#!/usr/bin/env python3
"""The geometric peer for the mapper's ceiling (not a test): fuses a matmap synthetic sequence with
Open3D's TSDF (VoxelBlockGrid, ground-truth poses, every frame) and scores the surface it extracts
the way `matmap eval map` scores a map's ceiling (docs/evaluation.md): every map voxel labelled
perfectly from the ground truth (its own voxel, else the nearest of its 26 neighbours), then the
mean per-material voxel IoU, the geometric coverage of object voxels and the geometric agreement.
Given `--cloud PLY` instead, it scores that cloud (a matmap map.ply in the ground truth's frame,
for example one mapped with `--poses groundtruth`), so both sides use this one implementation.

Open3D is a peer here, never a dependency of matmap: pip install open3d-cpu numpy scipy plyfile
(Open3D needs libusb-1.0-0).

Usage: scripts/open3d-ceiling.py SEQUENCE [--voxel 0.015] [--trunc-voxels 4] [--weight 3]
                                 [--every 1] [--cloud PLY]
"""
import argparse
import json
import os
import sys
from collections import Counter, defaultdict

import numpy as np
from plyfile import PlyData

VOXEL = 0.05


def read_list(seq, name):
    with open(os.path.join(seq, name)) as f:
        return [l.split() for l in f if l.strip() and not l.startswith("#")]


def ceiling(gt_xyz, gt_material, cloud_xyz):
    counts = defaultdict(Counter)
    for key, m in zip(map(tuple, np.floor(gt_xyz / VOXEL).astype(np.int64)), gt_material):
        counts[key][int(m)] += 1
    label = {}
    for key, c in counts.items():
        objects = {m: n for m, n in c.items() if m != 255}
        label[key] = max(objects.items(), key=lambda x: (x[1], -x[0]))[0] if objects else 255
    mapped = {}
    for key in map(tuple, np.unique(np.floor(cloud_xyz / VOXEL).astype(np.int64), axis=0)):
        if key in label:
            mapped[key] = label[key]
            continue
        best = None
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                for dz in (-1, 0, 1):
                    n = (key[0] + dx, key[1] + dy, key[2] + dz)
                    d = dx * dx + dy * dy + dz * dz
                    if n in label and (best is None or d < best[0]):
                        best = (d, label[n])
        mapped[key] = best[1] if best else 255
    ious = []
    for m in sorted({m for m in label.values() if m != 255}):
        g = {k for k, v in label.items() if v == m}
        p = {k for k, v in mapped.items() if v == m}
        ious.append(len(g & p) / len(g | p))
    objects = {k for k, v in label.items() if v != 255}
    coverage = len(objects & set(mapped)) / max(len(objects), 1)
    agreement = sum(1 for k in mapped if k in label) / max(len(mapped), 1)
    return float(np.mean(ious)), coverage, agreement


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
    rgb, depth = read_list(seq, "rgb.txt"), read_list(seq, "depth.txt")
    for i, (r, d) in enumerate(zip(rgb, depth)):
        if i % every:
            continue
        p = poses[stamps[np.abs(stamps - float(d[0])).argmin()]]
        world_from_camera = np.eye(4)
        world_from_camera[:3, :3] = Rotation.from_quat(p[3:7]).as_matrix()
        world_from_camera[:3, 3] = p[:3]
        extrinsic = o3d.core.Tensor(np.linalg.inv(world_from_camera))
        dimg = o3d.t.io.read_image(os.path.join(seq, d[1]))
        cimg = o3d.t.io.read_image(os.path.join(seq, r[1]))
        scale = float(cam["depth_scale"])
        blocks = grid.compute_unique_block_coordinates(dimg, k, extrinsic, scale, 4.0, float(trunc_voxels))
        grid.integrate(blocks, dimg, cimg, k, extrinsic, scale, 4.0, float(trunc_voxels))
    return grid.extract_point_cloud(weight_threshold=weight).point.positions.numpy()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("sequence")
    ap.add_argument("--voxel", type=float, default=0.015)
    ap.add_argument("--trunc-voxels", type=float, default=4.0)
    ap.add_argument("--weight", type=float, default=3.0)
    ap.add_argument("--every", type=int, default=1)
    ap.add_argument("--cloud", help="score this PLY instead of fusing with Open3D")
    a = ap.parse_args()
    gt_path = os.path.join(a.sequence, "ground_truth.ply")
    if not os.path.exists(gt_path):
        sys.exit(f"{gt_path}: missing (written by `matmap synth`)")
    g = PlyData.read(gt_path)["vertex"].data
    gt_xyz = np.stack([g["x"], g["y"], g["z"]], 1).astype(np.float64)
    if a.cloud:
        v = PlyData.read(a.cloud)["vertex"].data
        cloud, what = np.stack([v["x"], v["y"], v["z"]], 1).astype(np.float64), a.cloud
    else:
        cloud = fuse(a.sequence, a.voxel, a.trunc_voxels, a.weight, a.every)
        what = f"Open3D TSDF voxel {a.voxel} m, truncation {a.trunc_voxels} voxels, weight >= {a.weight}, every {a.every}"
    c, cov, agree = ceiling(gt_xyz, g["material"], cloud)
    print(f"{what}: {len(cloud)} points, ceiling mean IoU {c:.3f}, coverage {cov:.3f}, agreement {agree:.3f}")


if __name__ == "__main__":
    main()
