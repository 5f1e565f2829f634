#!/usr/bin/env bash
# CAFN inference throughput, matmap (flex, release build of
# crates/train/examples/bench_step.rs) against the same network in PyTorch on the same CPU
# (scripts/bench_step_torch.py), measured in one run: alternating runs, medians, the ratio and
# the machine's load (scripts/bench_step_compare.py). Not part of the test suite.
#   scripts/bench-infer.sh [MODEL...]        MODEL: cafn-tiny (64²) cafn18 cafn101 (224²); default all
# Env: RAYON_NUM_THREADS (both sides; default 2), ROUNDS (default 3), ITERS (default 5),
#      BATCH (default 8 at 64², 4 at 224²), PYTHON (a python with torch; default .venv/bin/python),
#      PROFILE (cargo profile, default release), BIN (a prebuilt bench_step; skips the build).
set -euo pipefail
cd "$(dirname "$0")/.."
bin="$(scripts/bench-step-bin.sh)"
exec python3 scripts/bench_step_compare.py --mode infer --bin "$bin" --python "${PYTHON:-.venv/bin/python}" "$@"
