"""What the table scripts share: their arguments, running matmap with a log, finding a sequence's
ground truth, and scoring a map folder (`matmap eval map --align poses --json`)."""

import argparse
import csv
import json
import os
import subprocess
import sys
import time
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
    ap.add_argument("--dry-run", action="store_true",
                    help="the whole protocol on the first --frames frames of each sequence, into "
                         "OUT/dry-run; prints the full protocol's commands and expected time")
    ap.add_argument("--frames", type=int, default=30, help="frames per sequence of a dry run (default 30)")
    return ap


class Stages:
    """A sequence script's matmap runs: each command as the full protocol runs it, and in a dry run
    with `--max-frames` added and its wall time kept for the estimate."""

    def __init__(self, a):
        self.a, self.full, self.seconds = a, [], {}

    def run(self, seq: Path, cmd, log: Path):
        # The full protocol writes under OUT itself, the dry run under OUT/dry-run.
        dry = str(self.a.out / "dry-run")
        self.full.append([str(c).replace(dry, str(self.a.out)) for c in cmd])
        if self.a.dry_run:
            cmd = list(cmd) + ["--max-frames", self.a.frames]
        t0 = time.monotonic()
        p = run(cmd, log)
        self.seconds[seq] = self.seconds.get(seq, 0.0) + time.monotonic() - t0
        return p

    def plan(self, title: str, sequences) -> list:
        """The full protocol's commands and, per sequence, the dry run's time scaled by its frame
        count (processing time is close to linear in frames: every frame is tracked and mapped)."""
        lines = [f"## {title}: the full protocol", "", "```sh"] + [" ".join(c) for c in self.full] + ["```", "",
                 "| sequence | frames | dry run (frames, time) | expected time (this machine) |",
                 "|---|---:|---|---:|"]
        for seq in sequences:
            n = sequence_frames(self.a.matmap, seq)
            t = self.seconds.get(seq, 0.0)
            est = hours(t * n / min(self.a.frames, n)) if n else "unknown (frame count unknown)"
            lines.append(f"| {sequence_tag(seq)} | {n if n else '?'} | {min(self.a.frames, n or self.a.frames)}, "
                         f"{hours(t)} | {est} |")
        lines += ["", "The dry run's time (mapping, SLAM and detection included) scaled by the number of "
                  "frames; scoring is not included.", ""]
        return lines


def sequence_frames(matmap, seq: Path):
    """The number of frames of a sequence (`matmap data inspect --json`), None if unknown."""
    p = subprocess.run([str(matmap), "data", "inspect", str(seq), "--json"], stdout=subprocess.PIPE,
                       stderr=subprocess.DEVNULL, text=True)
    if p.returncode != 0:
        return None
    j = json.loads(p.stdout)
    if isinstance(j.get("associated"), int):
        return j["associated"]
    # A bag: the colour topic's messages (TUM's name, else the busiest image topic).
    images = [t for t in j.get("topics") or [] if t["msg_type"].endswith("Image")]
    rgb = [t for t in images if t["topic"] == "/camera/rgb/image_color"] or sorted(
        images, key=lambda t: -t["messages"])
    return rgb[0]["messages"] if rgb else None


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


def matmap_default() -> str:
    """The binary `cargo build` leaves (or $MATMAP)."""
    target = os.environ.get("CARGO_TARGET_DIR", str(ROOT / "target"))
    return os.environ.get("MATMAP", f"{target}/debug/matmap")


def classifier_parser(doc: str):
    """The arguments of the classification tables (I and II): OUT, the binary, the dry run, the
    pretrained weights, the backend."""
    ap = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, required=True, help="output folder")
    ap.add_argument("--matmap", default=matmap_default())
    ap.add_argument("--dry-run", action="store_true",
                    help="every fold on a few samples per class for one step, the paper-size model; "
                         "prints the full protocol's commands and its time per fold")
    ap.add_argument("--init", type=Path,
                    help="torchvision ResNet-101 ImageNet weights (.pth/.pt/.safetensors) for the backbones")
    ap.add_argument("--backend", default="flex", help="matmap --backend (flex, wgpu, cuda)")
    ap.add_argument("--fold", type=int,
                    help="only fold K of each protocol (a quicker dry run; or one task of a cluster job)")
    return ap


def cv_command(a, config: Path, data: Path, out: Path, sets=()):
    """`matmap cv` of one method on one dataset, as the full protocol runs it."""
    cmd = [a.matmap, "--backend", a.backend, "cv", "--config", config, "--data", data, "--out", out]
    for s in sets:
        cmd += ["--set", s]
    if a.init:
        cmd += ["--init", a.init]
    return [str(c) for c in cmd]


def run_cv(a, cmd, script: str):
    """Runs a full or dry-run `matmap cv` (dry run: `--dry-run` added, then `--merge`), its output
    passed through; exits naming the command when it fails."""
    cmd = list(cmd)
    if a.dry_run:
        cmd.append("--dry-run")
    if a.fold:
        cmd += ["--fold", str(a.fold)]
    print("+ " + " ".join(cmd), flush=True)
    if subprocess.run(cmd).returncode != 0:
        sys.exit(f"{script}: failed: {' '.join(cmd)}")
    if a.dry_run:
        out = Path(cmd[cmd.index("--out") + 1])
        merge = [a.matmap, "cv", "--merge", "--out", out]
        if subprocess.run([str(c) for c in merge], stdout=subprocess.DEVNULL).returncode != 0:
            sys.exit(f"{script}: merging the dry run's folds under {out} failed")


def read_report(out: Path) -> dict:
    """`report.csv` of a cross-validation folder: (method, metric) -> (mean, std, folds)."""
    table = {}
    path = out / "report.csv"
    if not path.is_file():
        sys.exit(f"no {path}: the cross-validation did not finish")
    with open(path) as fh:
        for row in csv.DictReader(fh):
            if row["mean"]:
                table[(row["method"], row["metric"])] = (float(row["mean"]), float(row["std"]), int(row["folds"]))
    return table


def estimates(out: Path, method: str):
    """The dry run's `dry-run.json` of `method` under `out`."""
    return json.loads((out / method / "dry-run.json").read_text())


def hours(s: float) -> str:
    if s < 10:
        return f"{s:.1f} s"
    if s < 120:
        return f"{s:.0f} s"
    if s < 3 * 3600:
        return f"{s / 60:.0f} min"
    if s < 72 * 3600:
        return f"{s / 3600:.1f} h"
    return f"{s / 86400:.1f} days"


def plan_lines(title: str, commands, dry_outs) -> list:
    """The full protocol's commands with each one's estimated time per fold (from the dry run)."""
    lines = [f"## {title}: the full protocol", "", "```sh"]
    lines += [" ".join(c) for c in commands]
    lines += ["```", "", "| command | folds | train / validation / test samples per fold | steps per fold | "
              "time per fold (this machine) | total |", "|---|---:|---|---:|---:|---:|"]
    for i, (out, method) in enumerate(dry_outs, 1):
        e = estimates(out, method)
        f0 = e["folds"][0]
        per = sum(f["estimated_seconds"] for f in e["folds"]) / len(e["folds"])
        lines.append(f"| {i}: {e['dataset']} {method} | {e['protocol_folds']} | {f0['train_samples']} / "
                     f"{f0['valid_samples']} / {f0['test_samples']} | {f0['steps']} | {hours(per)} | "
                     f"{hours(e['estimated_seconds'])} |")
    lines += ["", "Times are the dry run's measured step and image times on this machine and backend "
              "scaled to the full protocol (docs/reproduce.md; the first step's warm-up included, so "
              "an upper bound); run the dry run on the GPU machine (`--backend cuda` or `wgpu`) for "
              "its figure.", ""]
    return lines


def write_table(a, name: str, text: str, header, rows):
    """OUT/<name>.md and OUT/<name>.csv (`<name>-dry-run` for a dry run), and the Markdown printed."""
    a.out.mkdir(parents=True, exist_ok=True)
    stem = f"{name}-dry-run" if a.dry_run else name
    (a.out / f"{stem}.md").write_text(text)
    with open(a.out / f"{stem}.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)
    print(text)
