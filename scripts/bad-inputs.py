#!/usr/bin/env python3
"""Tries matmap on bad inputs as a new user would and tallies what happened.

    scripts/bad-inputs.py [--matmap BIN] [--markdown FILE] [--timeout SECONDS]

It renders a small synthetic sequence, maps it once, then runs one command per bad input:
every numeric key of the shipped mapping and SLAM configs set to 0, -1, NaN, infinity, 1e30 and
1e-30 (`--set`); seeded mutations (truncations, bit flips, replaced, deleted and duplicated bytes)
of the detections file, the ground-truth trajectory, the TUM lists, the camera file, a map state
and the files of a map folder; and every path argument replaced by a missing file, a folder, an
empty file and random bytes. Each outcome is one of:

  error    exit 1 with a message that names the file, key or flag (the standard)
  unnamed  exit 1 with a message that names none of them
  ok       exit 0 (the input was valid after all: a mutation in a comment, a value in range)
  panic    exit 101 or a Rust panic message
  signal   killed by a signal (an abort, an out-of-memory kill)
  timeout  still running after --timeout seconds

It prints a table per group and exits 1 if any outcome is panic, signal, unnamed or timeout.
Deterministic: the mutations are seeded, so a failing case reproduces from its label.
"""

import argparse
import os
import random
import shutil
import subprocess
import sys
import tempfile
import tomllib
import zlib
from collections import Counter, defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BAD_VALUES = ["0", "-1", "nan", "inf", "1e30", "1e-30"]
OUTCOMES = ["error", "unnamed", "ok", "panic", "signal", "timeout"]


def mutations(valid: bytes, cases: int, seed: int):
    """Truncation, a bit flip, a random byte, a deleted span, a duplicated span (1-3 of them)."""
    rng = random.Random(seed)
    out = []
    for _ in range(cases):
        b = bytearray(valid)
        for _ in range(rng.randint(1, 3)):
            at = rng.randrange(max(len(b), 1))
            kind = rng.randrange(5)
            if kind == 0:
                del b[at:]
            elif kind == 1 and b:
                b[min(at, len(b) - 1)] ^= 1 << rng.randrange(8)
            elif kind == 2 and b:
                b[min(at, len(b) - 1)] = rng.randrange(256)
            elif kind == 3:
                del b[at : at + rng.randint(1, 8)]
            else:
                span = b[at : at + rng.randint(1, 16)]
                b[at:at] = span
        out.append(bytes(b))
    return out


def numeric_keys(table, prefix=""):
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            yield from numeric_keys(v, key + ".")
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            yield key


class Runner:
    def __init__(self, matmap, timeout):
        self.matmap = matmap
        self.timeout = timeout
        self.tally = defaultdict(Counter)
        self.bad = []
        self.accepted = []

    def run(self, group, label, args, names, cwd=None):
        """Runs `matmap ARGS`; `names` are the strings one of which a clear error must contain."""
        try:
            p = subprocess.run(
                [self.matmap, *map(str, args)],
                capture_output=True,
                text=True,
                errors="replace",
                timeout=self.timeout,
                cwd=cwd,
            )
        except subprocess.TimeoutExpired:
            outcome, stderr = "timeout", ""
        else:
            stderr = p.stderr
            if p.returncode < 0:
                outcome = "signal"
            elif p.returncode == 101 or "panicked at" in stderr:
                outcome = "panic"
            elif p.returncode == 0:
                outcome = "ok"
            elif any(str(n) in stderr for n in names):
                outcome = "error"
            else:
                outcome = "unnamed"
        self.tally[group][outcome] += 1
        if outcome == "ok":
            self.accepted.append((group, label))
        if outcome in ("panic", "signal", "unnamed", "timeout"):
            self.bad.append((group, label, outcome, " ".join(map(str, args)), stderr.strip()[-600:]))
        return outcome


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    target = os.environ.get("CARGO_TARGET_DIR", str(ROOT / "target"))
    ap.add_argument("--matmap", default=os.environ.get("MATMAP", f"{target}/debug/matmap"))
    ap.add_argument("--markdown", type=Path, help="also write the tally as a Markdown table here")
    ap.add_argument("--timeout", type=float, default=120.0)
    ap.add_argument("--cases", type=int, default=40, help="mutations per file (default 40)")
    ap.add_argument("--list-accepted", action="store_true", help="also list the inputs that ran to exit 0")
    a = ap.parse_args()
    r = Runner(a.matmap, a.timeout)
    tmp = Path(tempfile.mkdtemp(prefix="matmap-bad-inputs-"))
    try:
        world = tmp / "world"
        synth = [
            "synth", "--config", ROOT / "configs/synth/small.toml", "--out", world, "--parts", "sequence",
            "--set", "camera.width=160", "--set", "camera.height=120", "--set", "camera.fx=130",
            "--set", "camera.fy=130", "--set", "camera.cx=79.5", "--set", "camera.cy=59.5",
            "--set", "sequence.duration_s=1.0", "--set", "textures.use_gimp=false",
        ]
        subprocess.run([a.matmap, *map(str, synth)], check=True, capture_output=True)
        seq = world / "sequence"
        slam_cfg = ROOT / "configs/slam-160x120.toml"
        base_map = ["map", "--sequence", seq, "--poses", "groundtruth", "--detections", seq / "detections.jsonl"]
        good_map = tmp / "map-good"
        subprocess.run([a.matmap, *map(str, base_map), "--out", good_map, "--checkpoint-every", "1"], check=True, capture_output=True)
        est = tmp / "est.txt"
        shutil.copy(seq / "groundtruth.txt", est)

        # 1. Config values out of range.
        mapping = tomllib.loads((ROOT / "configs/mapping/default.toml").read_text())
        for key in numeric_keys(mapping):
            for v in BAD_VALUES:
                r.run("mapping config values", f"{key}={v}", [*base_map, "--out", tmp / "m", "--set", f"{key}={v}"], [key])
        slam = tomllib.loads((ROOT / "configs/slam.toml").read_text())
        for key in numeric_keys(slam):
            for v in BAD_VALUES:
                r.run("SLAM config values", f"{key}={v}",
                      ["slam", "--sequence", seq, "--config", slam_cfg, "--out", tmp / "s.txt", "--set", f"{key}={v}"], [key])

        # 2. Mutated files, each in a fresh copy of the sequence or map folder that holds it.
        def mutated(folder, name, cmd, group):
            valid = (folder / name).read_bytes()
            for k, bytes_ in enumerate(mutations(valid, a.cases, zlib.crc32(name.encode()))):
                copy = tmp / "mutated"
                shutil.rmtree(copy, ignore_errors=True)
                shutil.copytree(folder, copy)
                (copy / name).write_bytes(bytes_)
                r.run(group, f"{name} #{k}", cmd(copy), [name])

        mutated(seq, "detections.jsonl",
                lambda s: ["map", "--sequence", s, "--poses", "groundtruth", "--detections",
                           s / "detections.jsonl", "--out", tmp / "m"], "mutated detections")
        mutated(seq, "groundtruth.txt", lambda s: ["eval", "ate", s / "groundtruth.txt", est], "mutated trajectories")
        for name in ["rgb.txt", "depth.txt", "camera.json"]:
            if (seq / name).exists():
                mutated(seq, name, lambda s: ["slam", "--sequence", s, "--config", slam_cfg, "--out", tmp / "s.txt"],
                        "mutated sequence files")
        mutated(good_map, "map.state", lambda m: [*base_map, "--out", m, "--resume"], "mutated map states")
        for name in ["map.ply", "objects.json", "manifest.json"]:
            mutated(good_map, name, lambda m: ["eval", "map", m, "--ground-truth", seq / "ground_truth.ply"],
                    "mutated map folders")

        # ROS 2 bag storage files (the rosbags-written fixtures) and a saved SLAM map.
        ros2 = ROOT / "crates/data/tests/fixtures/ros2"
        for sub, name in [("mcap_zstd", "mcap_zstd.mcap"), ("sqlite3", "sqlite3.db3")]:
            mutated(ros2 / sub, name, lambda b, n=name: ["data", "poses", b / n, "--tf", "world:camera_rgb_optical_frame",
                                                        "-o", tmp / "p.txt"], "mutated ROS 2 bags")
            mutated(ros2 / sub, name, lambda b, n=name: ["data", "inspect", b / n], "mutated ROS 2 bags")
        slam_map = tmp / "slam-map"
        slam_map.mkdir()
        subprocess.run([a.matmap, "slam", "--sequence", seq, "--config", slam_cfg, "--out", tmp / "s.txt",
                        "--save-map", slam_map / "room.slammap"], check=True, capture_output=True)
        mutated(slam_map, "room.slammap", lambda m: ["slam", "--sequence", seq, "--config", slam_cfg, "--out",
                                                    tmp / "s.txt", "--load-map", m / "room.slammap", "--localize"],
                "mutated SLAM maps")

        # 3. Path arguments that are missing, a folder, empty, or random bytes.
        folder = tmp / "a-folder"
        folder.mkdir()
        empty = tmp / "empty.txt"
        empty.write_bytes(b"")
        noise = tmp / "noise.bin"
        noise.write_bytes(random.Random(7).randbytes(4096))
        wrong = {"missing": tmp / "no-such-file", "folder": folder, "empty": empty, "noise": noise}
        commands = {
            "map --detections": lambda p: [*base_map[:-2], "--detections", p, "--out", tmp / "m"],
            "map --config": lambda p: [*base_map, "--config", p, "--out", tmp / "m"],
            "map --sequence": lambda p: ["map", "--sequence", p, "--poses", "groundtruth", "--detections",
                                         seq / "detections.jsonl", "--out", tmp / "m"],
            "slam --sequence": lambda p: ["slam", "--sequence", p, "--out", tmp / "s.txt"],
            "slam --config": lambda p: ["slam", "--sequence", seq, "--config", p, "--out", tmp / "s.txt"],
            "slam --load-map": lambda p: ["slam", "--sequence", seq, "--config", slam_cfg, "--load-map", p, "--out", tmp / "s.txt"],
            "data poses": lambda p: ["data", "poses", p, "--topic", "/pose", "-o", tmp / "p.txt"],
            "slam --vocabulary": lambda p: ["slam", "--sequence", seq, "--config", slam_cfg, "--vocabulary", p, "--out", tmp / "s.txt"],
            "eval ate GT": lambda p: ["eval", "ate", p, est],
            "eval ate EST": lambda p: ["eval", "ate", seq / "groundtruth.txt", p],
            "eval map DIR": lambda p: ["eval", "map", p, "--ground-truth", seq / "ground_truth.ply"],
            "eval map --ground-truth": lambda p: ["eval", "map", good_map, "--ground-truth", p],
            "predict --checkpoint": lambda p: ["predict", "--checkpoint", p, "--rgb", noise],
            "export --checkpoint": lambda p: ["export", "--checkpoint", p, "--onnx", tmp / "x.onnx"],
            "train --config": lambda p: ["train", "--config", p, "--out", tmp / "run"],
            "synth --config": lambda p: ["synth", "--config", p, "--out", tmp / "w2", "--parts", "sequence"],
            "data inspect": lambda p: ["data", "inspect", p],
        }
        for flag, cmd in commands.items():
            for kind, path in wrong.items():
                r.run("wrong path arguments", f"{flag} {kind}", cmd(path), [path.name, str(path)])
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    lines = ["| inputs | tried | " + " | ".join(OUTCOMES) + " |", "|---|---|" + "---|" * len(OUTCOMES)]
    total = Counter()
    for group, c in r.tally.items():
        total.update(c)
        lines.append(f"| {group} | {sum(c.values())} | " + " | ".join(str(c[o]) for o in OUTCOMES) + " |")
    lines.append(f"| **all** | **{sum(total.values())}** | " + " | ".join(f"**{total[o]}**" for o in OUTCOMES) + " |")
    table = "\n".join(lines)
    print(table)
    for group, label, outcome, cmd, stderr in r.bad:
        print(f"\n{outcome}: {group}: {label}\n  matmap {cmd}\n  {stderr}")
    if a.list_accepted:
        print("\naccepted (exit 0):")
        for group, label in r.accepted:
            print(f"  {group}: {label}")
    if a.markdown:
        a.markdown.write_text(table + "\n")
    return 1 if r.bad else 0


if __name__ == "__main__":
    sys.exit(main())
