#!/usr/bin/env python3
"""Driver of scripts/bench-train.sh and scripts/bench-infer.sh: runs matmap's bench_step and
scripts/bench_step_torch.py in turn (ours, PyTorch, then PyTorch, ours, ...) ROUNDS times per
model, so both see the same background load, and prints a Markdown table: each side's median
images/s over its rounds (each round is itself the median of ITERS steps after a warm-up), the
median of the pairwise ratios ours / PyTorch, and the load average before and after.

  bench_step_compare.py --mode train|infer --bin BENCH_STEP --python PYTHON [MODEL...]
Env: ROUNDS (default 3), ITERS (default 5), BATCH (default 8 at 64², 4 at 224²),
     RAYON_NUM_THREADS (both sides; default 2)."""
import argparse
import json
import os
import statistics
import subprocess
import sys

p = argparse.ArgumentParser()
p.add_argument("--mode", required=True, choices=["train", "infer"])
p.add_argument("--bin", required=True)
p.add_argument("--python", required=True)
p.add_argument("models", nargs="*", default=["cafn-tiny", "cafn18", "cafn101"])
a = p.parse_args()
if subprocess.run([a.python, "-c", "import torch"], capture_output=True).returncode != 0:
    sys.exit(f"{a.python} has no torch (python3 -m venv .venv && .venv/bin/pip install torch)")
rounds = int(os.environ.get("ROUNDS", "3"))
iters = os.environ.get("ITERS", "5")
threads = os.environ.setdefault("RAYON_NUM_THREADS", "2")
here = os.path.dirname(os.path.abspath(__file__))


def run(cmd):
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"benchmark failed ({' '.join(cmd)}):\n{out.stderr[-2000:]}")
    line = [l for l in out.stdout.splitlines() if l.startswith("{")][-1]
    return json.loads(line)


def load():
    return open("/proc/loadavg").read().split()[0]


rows = []
print(f"# {a.mode}, {threads} threads, {rounds} alternating rounds of {iters} steps; load before {load()}", flush=True)
for model in a.models:
    batch = os.environ.get("BATCH", "8" if model == "cafn-tiny" else "4")
    common = ["--model", model, "--mode", a.mode, "--batch", batch, "--iters", iters]
    ours_cmd = [a.bin] + common
    torch_cmd = [a.python, os.path.join(here, "bench_step_torch.py")] + common
    ours, peer, impl, size = [], [], None, None
    for r in range(rounds):
        order = [(ours_cmd, ours), (torch_cmd, peer)]
        for cmd, sink in order if r % 2 == 0 else order[::-1]:
            res = run(cmd)
            sink.append(res["img_s"])
            if cmd is torch_cmd:
                impl = res["impl"]
            size = res["size"]
        print(f"  {model} round {r + 1}: ours {ours[-1]:.2f}, {impl} {peer[-1]:.2f} img/s", flush=True)
    ratios = [o / t for o, t in zip(ours, peer)]
    rows.append((model, size, batch, statistics.median(ours), min(ours), max(ours),
                 statistics.median(peer), min(peer), max(peer), statistics.median(ratios), impl))
print(f"\nload after {load()}\n")
print(f"| model | {a.mode} | size | batch | matmap img/s (median, min–max) | PyTorch img/s (median, min–max) | ratio matmap / PyTorch |")
print("|---|---|---:|---:|---:|---:|---:|")
for m, s, b, om, olo, ohi, tm, tlo, thi, ratio, impl in rows:
    print(f"| {m} | {a.mode} | {s}² | {b} | {om:.2f} ({olo:.2f}–{ohi:.2f}) | {tm:.2f} ({tlo:.2f}–{thi:.2f}) | **{ratio:.2f}×** |")
print(f"\nPyTorch: {rows[-1][-1] if rows else '?'}, same threads (torch.set_num_threads).")
