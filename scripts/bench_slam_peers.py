#!/usr/bin/env python3
"""Peer runs for scripts/bench-slam.sh on a TUM-layout RGB-D folder (e.g. `matmap synth` output).

  bench_slam_peers.py odometry SEQ OUT.txt   Open3D RGB-D odometry, frame to frame, chained,
                                             written as a TUM trajectory (camera-to-world).
  bench_slam_peers.py orb SEQ [--max N]      OpenCV ORB (1000 features, 8 levels, 1.2) on the
                                             sequence's colour images; prints ms/frame as JSON.

Only a benchmark oracle: never a runtime dependency. Needs `open3d` and/or
`opencv-python-headless` (bench-slam.sh installs them into .cache/slam-peers).
"""
import json
import os
import sys
import time

import numpy as np


def read_list(path):
    rows = []
    with open(path) as f:
        for line in f:
            if line.strip() and not line.startswith("#"):
                t, name = line.split()[:2]
                rows.append((float(t), name))
    return rows


def frames(seq):
    """(timestamp, rgb path, depth path) pairs, depth associated to the nearest rgb stamp."""
    rgb = read_list(os.path.join(seq, "rgb.txt"))
    depth = read_list(os.path.join(seq, "depth.txt"))
    dts = np.array([t for t, _ in depth])
    out = []
    for t, name in rgb:
        k = int(np.argmin(np.abs(dts - t)))
        if abs(dts[k] - t) <= 0.02:
            out.append((t, os.path.join(seq, name), os.path.join(seq, depth[k][1])))
    return out


def camera(seq):
    with open(os.path.join(seq, "camera.json")) as f:
        return json.load(f)


def quat_from_matrix(r):
    """Unit quaternion (x, y, z, w) of a rotation matrix (Shepperd's method)."""
    tr = np.trace(r)
    if tr > 0:
        s = np.sqrt(tr + 1.0) * 2
        w, x, y, z = 0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = np.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2]) * 2
        w, x, y, z = (r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s
    elif r[1, 1] > r[2, 2]:
        s = np.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2]) * 2
        w, x, y, z = (r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s
    else:
        s = np.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1]) * 2
        w, x, y, z = (r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s
    q = np.array([x, y, z, w])
    return q / np.linalg.norm(q)


def run_odometry(seq, out_path):
    import open3d as o3d

    cam = camera(seq)
    intr = o3d.camera.PinholeCameraIntrinsic(cam["width"], cam["height"], cam["fx"], cam["fy"], cam["cx"], cam["cy"])
    option = o3d.pipelines.odometry.OdometryOption()
    jac = o3d.pipelines.odometry.RGBDOdometryJacobianFromHybridTerm()

    def load(rgb_path, depth_path):
        color = o3d.io.read_image(rgb_path)
        depth = o3d.io.read_image(depth_path)
        return o3d.geometry.RGBDImage.create_from_color_and_depth(
            color, depth, depth_scale=cam["depth_scale"], depth_trunc=4.0, convert_rgb_to_intensity=True
        )

    fr = frames(seq)
    pose = np.eye(4)  # camera-to-world of the current frame (world = first camera)
    rows = [(fr[0][0], pose.copy())]
    prev = load(fr[0][1], fr[0][2])
    failed = 0
    t0 = time.perf_counter()
    for t, rgb_path, depth_path in fr[1:]:
        cur = load(rgb_path, depth_path)
        # Source = current, target = previous: the result maps current-camera points into the
        # previous camera, i.e. T_prev,cur.
        ok, trans, _ = o3d.pipelines.odometry.compute_rgbd_odometry(cur, prev, intr, np.eye(4), jac, option)
        if not ok:
            failed += 1
            trans = np.eye(4)
        pose = pose @ trans
        rows.append((t, pose.copy()))
        prev = cur
    ms = (time.perf_counter() - t0) * 1e3 / max(1, len(fr) - 1)
    with open(out_path, "w") as f:
        f.write("# Open3D RGB-D odometry (hybrid term), frame to frame, chained\n")
        for t, p in rows:
            q = quat_from_matrix(p[:3, :3])
            x, y, z = p[:3, 3]
            f.write(f"{t:.6f} {x:.6f} {y:.6f} {z:.6f} {q[0]:.6f} {q[1]:.6f} {q[2]:.6f} {q[3]:.6f}\n")
    print(json.dumps({"frames": len(fr), "failed": failed, "ms_per_frame": ms, "open3d": o3d.__version__}))


def run_orb(seq, max_frames):
    import cv2

    cv2.setNumThreads(1)
    orb = cv2.ORB_create(nfeatures=1000, scaleFactor=1.2, nlevels=8, edgeThreshold=19, fastThreshold=20)
    fr = frames(seq)[:max_frames]
    images = [cv2.imread(p, cv2.IMREAD_COLOR) for _, p, _ in fr]
    n_kp = 0
    t0 = time.perf_counter()
    c0 = time.process_time()
    for img in images:
        gray = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
        kps, _ = orb.detectAndCompute(gray, None)
        n_kp += len(kps)
    ms = (time.perf_counter() - t0) * 1e3 / max(1, len(images))
    # CPU time of the process as well: on a shared box wall time measures the other jobs too.
    cpu_ms = (time.process_time() - c0) * 1e3 / max(1, len(images))
    print(json.dumps({"frames": len(images), "ms_per_frame": ms, "cpu_ms_per_frame": cpu_ms,
                      "mean_keypoints": n_kp / max(1, len(images)),
                      "threads": 1, "opencv": cv2.__version__}))


def main():
    if len(sys.argv) >= 4 and sys.argv[1] == "odometry":
        run_odometry(sys.argv[2], sys.argv[3])
    elif len(sys.argv) >= 3 and sys.argv[1] == "orb":
        n = int(sys.argv[4]) if len(sys.argv) >= 5 and sys.argv[3] == "--max" else 10**9
        run_orb(sys.argv[2], n)
    else:
        sys.exit(__doc__)


if __name__ == "__main__":
    main()
