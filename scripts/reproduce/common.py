"""What the table scripts share: their arguments, running matmap with a log, finding a sequence's
ground truth, and scoring a map folder (`matmap eval map --align poses --json`)."""

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def parser(doc: str, detections_default):
    """The arguments of every table script: OUT, SEQUENCE..., the binary, the pose source, the
    detections (a file in each sequence, or detector + classifier checkpoints), the ground truth."""
    ap = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out", type=Path)
    ap.add_argument("sequences", nargs="+", type=Path)
    target = os.environ.get("CARGO_TARGET_DIR", str(ROOT / "target"))
    ap.add_argument("--matmap", default=os.environ.get("MATMAP", f"{target}/debug/matmap"))
    ap.add_argument("--poses", default="slam", choices=["slam", "groundtruth"])
    ap.add_argument("--detections", default=detections_default,
                    help="detections file inside each sequence folder")
    ap.add_argument("--detector", type=Path)
    ap.add_argument("--classifier", type=Path)
    ap.add_argument("--ground-truth", dest="ground_truth",
                    help="labelled PLY inside each sequence folder (default: the sequence's own)")
    return ap


def run(cmd, log: Path):
    """Runs `cmd`, its stderr into `log`; returns the completed process (stdout captured)."""
    with open(log, "w") as f:
        return subprocess.run([str(c) for c in cmd], stdout=subprocess.PIPE, stderr=f, text=True)


def sequence_tag(seq: Path) -> str:
    return seq.resolve().parent.name + "-" + seq.resolve().name


def ground_truth(seq: Path, name):
    """(what to pass to `eval map --ground-truth`, whether it exists): `seq/name` when a name is
    given, else the sequence itself, which has ground truth when it holds a synthetic sequence's
    `ground_truth.ply` or label images."""
    if name:
        return seq / name, (seq / name).is_file()
    return seq, (seq / "ground_truth.ply").is_file() or (seq / "labels").is_dir()


def score(matmap, map_dir: Path, gt: Path, log: Path, script: str) -> dict:
    """`eval map --align poses --json` of `map_dir`; exits naming the log when it fails."""
    p = run([matmap, "eval", "map", map_dir, "--ground-truth", gt, "--align", "poses", "--json"], log)
    if p.returncode != 0:
        sys.exit(f"{script}: scoring {map_dir} failed; see {log}")
    return json.loads(p.stdout)
