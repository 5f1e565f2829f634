#!/usr/bin/env python3
"""Checks that TensorBoard itself, not only matmap's own reader, loads matmap's event files.

Usage: scripts/check-tensorboard.py RUN_DIR [--tag TAG ...] [--min-points N]

Loads RUN_DIR (the folder holding events.out.tfevents.*) with the `tensorboard` pip package's
EventAccumulator, prints every scalar tag with its point count and last value, and fails when a
tag given with --tag is missing, has fewer than --min-points points, has a non-finite value, or
has steps that go backwards. Needs `pip install tensorboard` (a test oracle only; matmap never
imports Python at run time).
"""
import argparse
import math
import sys

try:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
except ImportError:
    sys.exit("check-tensorboard: the `tensorboard` Python package is missing: pip install tensorboard")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run_dir")
    ap.add_argument("--tag", action="append", default=[], help="scalar tag that must be present")
    ap.add_argument("--min-points", type=int, default=1)
    args = ap.parse_args()

    acc = EventAccumulator(args.run_dir, size_guidance={"scalars": 0})
    acc.Reload()
    tags = sorted(acc.Tags().get("scalars", []))
    if not tags:
        print(f"check-tensorboard: no scalar tags under {args.run_dir}", file=sys.stderr)
        return 1
    failures = []
    for tag in tags:
        events = acc.Scalars(tag)
        print(f"{tag}\t{len(events)} points\tlast step {events[-1].step}\tlast value {events[-1].value:.6g}")
    for tag in args.tag:
        if tag not in tags:
            failures.append(f"missing tag {tag}")
            continue
        events = acc.Scalars(tag)
        if len(events) < args.min_points:
            failures.append(f"{tag}: {len(events)} points < {args.min_points}")
        if any(not math.isfinite(e.value) for e in events):
            failures.append(f"{tag}: non-finite value")
        steps = [e.step for e in events]
        if any(b < a for a, b in zip(steps, steps[1:])):
            failures.append(f"{tag}: steps go backwards: {steps}")
    for f in failures:
        print(f"check-tensorboard: FAIL {f}", file=sys.stderr)
    if not failures:
        print(f"check-tensorboard: OK ({len(tags)} scalar tags)")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
