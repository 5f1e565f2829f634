#!/usr/bin/env python3
"""matmap's fused geometry against Open3D's TSDF on the same frames and poses (not a test).

Usage: scripts/tsdf-peer.py SEQUENCE MAP_DIR [--voxel 0.02] [--every 1] [--max-depth 4.0]

SEQUENCE is a synthetic sequence folder (camera.json, rgb.txt, depth.txt, ground_truth.ply);
MAP_DIR a folder written by `matmap map --poses groundtruth` on it (its trajectory.txt gives the
poses, its map.ply the geometry to compare). Open3D's VoxelBlockGrid TSDF integrates every
`--every`-th frame at `--voxel` (truncation 3 voxels, its default) and its extracted point cloud
(Open3D's default weight threshold 3) is scored like ours against the exact-geometry ground truth:

* accuracy: mean and median distance (m) from the reconstruction's points to the nearest
  ground-truth vertex;
* completeness: share of ground-truth vertices within 2 cm of the reconstruction;
* geometric agreement: share of the reconstruction's 5 cm voxels that hold ground truth (the
  figure `matmap eval map` reports).

Open3D (pip install open3d-cpu; needs libusb-1.0-0) is a test oracle here, never a dependency.
"""
import argparse
import json
import os
import sys

import numpy as np

try:
    import open3d as o3d
except ImportError:
    sys.exit("tsdf-peer: needs open3d (pip install open3d-cpu)")

TYPES = {"float": "<f4", "uchar": "u1", "ushort": "<u2", "int": "<i4"}


def read_labelled_ply(path):
    """Positions of a binary little-endian PLY of scalar vertex properties (map.ply's layout)."""
    with open(path, "rb") as f:
        data = f.read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode()
    n = int(next(l.split()[2] for l in header.splitlines() if l.startswith("element vertex")))
    props = [l.split()[1:3] for l in header.splitlines() if l.startswith("property")]
    dtype = np.dtype([(name, TYPES[t]) for t, name in props])
    v = np.frombuffer(data[end:], dtype=dtype, count=n)
    return np.stack([v["x"], v["y"], v["z"]], axis=1).astype(np.float64)


def read_list(path):
    rows = []
    for line in open(path):
        if line.startswith("#") or not line.strip():
            continue
        t, f = line.split()[:2]
        rows.append((float(t), f))
    return rows


def read_trajectory(path):
    poses = {}
    for line in open(path):
        if line.startswith("#") or not line.strip():
            continue
        t, tx, ty, tz, qx, qy, qz, qw = map(float, line.split()[:8])
        r = o3d.geometry.get_rotation_matrix_from_quaternion([qw, qx, qy, qz])
        m = np.eye(4)
        m[:3, :3] = r
        m[:3, 3] = [tx, ty, tz]
        poses[round(t, 6)] = m
    return poses


def scores(points, gt, label):
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    gt_pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(gt))
    to_gt = np.asarray(pc.compute_point_cloud_distance(gt_pc))
    to_rec = np.asarray(gt_pc.compute_point_cloud_distance(pc))
    gt_vox = {tuple(k) for k in np.floor(gt / 0.05).astype(np.int64)}
    rec_vox = {tuple(k) for k in np.floor(points / 0.05).astype(np.int64)}
    agreement = sum(1 for k in rec_vox if k in gt_vox) / max(len(rec_vox), 1)
    return {
        "method": label,
        "points": len(points),
        "accuracy_mean_m": float(to_gt.mean()),
        "accuracy_median_m": float(np.median(to_gt)),
        "completeness_2cm": float((to_rec < 0.02).mean()),
        "geometric_agreement_5cm": agreement,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sequence")
    ap.add_argument("map_dir")
    ap.add_argument("--voxel", type=float, default=0.02)
    ap.add_argument("--every", type=int, default=1)
    ap.add_argument("--max-depth", type=float, default=4.0)
    a = ap.parse_args()
    cam = json.load(open(os.path.join(a.sequence, "camera.json")))
    import open3d.core as o3c
    K = o3c.Tensor([[cam["fx"], 0, cam["cx"]], [0, cam["fy"], cam["cy"]], [0, 0, 1]], o3c.float64)
    poses = read_trajectory(os.path.join(a.map_dir, "trajectory.txt"))
    rgb = read_list(os.path.join(a.sequence, "rgb.txt"))
    depth = dict((round(t, 6), f) for t, f in read_list(os.path.join(a.sequence, "depth.txt")))
    vbg = o3d.t.geometry.VoxelBlockGrid(
        attr_names=("tsdf", "weight", "color"), attr_dtypes=(o3c.float32, o3c.float32, o3c.float32),
        attr_channels=((1), (1), (3)), voxel_size=a.voxel, block_resolution=16, block_count=100000,
        device=o3c.Device("CPU:0"))
    used = 0
    for i, (t, f) in enumerate(rgb):
        key = round(t, 6)
        if i % a.every or key not in poses or key not in depth:
            continue
        color = o3d.t.io.read_image(os.path.join(a.sequence, f))
        d = o3d.t.io.read_image(os.path.join(a.sequence, depth[key]))
        ext = o3c.Tensor(np.linalg.inv(poses[key]))
        blocks = vbg.compute_unique_block_coordinates(d, K, ext, cam["depth_scale"], a.max_depth)
        vbg.integrate(blocks, d, color, K, K, ext, cam["depth_scale"], a.max_depth)
        used += 1
    if used == 0:
        sys.exit("tsdf-peer: no frame has a pose in the map's trajectory.txt")
    gt = read_labelled_ply(os.path.join(a.sequence, "ground_truth.ply"))
    ours = read_labelled_ply(os.path.join(a.map_dir, "map.ply"))
    theirs = vbg.extract_point_cloud().point.positions.numpy().astype(np.float64)
    rows = [scores(ours, gt, "matmap map.ply"), scores(theirs, gt, f"Open3D VoxelBlockGrid ({used} frames)")]
    print(f"voxel {a.voxel} m, ground truth {len(gt)} vertices\n")
    print("| method | points | accuracy mean (m) | accuracy median (m) | completeness (< 2 cm) | geometric agreement (5 cm) |")
    print("|---|---:|---:|---:|---:|---:|")
    for r in rows:
        print(f"| {r['method']} | {r['points']} | {r['accuracy_mean_m']:.4f} | {r['accuracy_median_m']:.4f} | "
              f"{r['completeness_2cm']:.3f} | {r['geometric_agreement_5cm']:.3f} |")


if __name__ == "__main__":
    main()
