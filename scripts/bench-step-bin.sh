#!/usr/bin/env bash
# Builds crates/train/examples/bench_step.rs and prints its path (cargo's output goes to stderr),
# for scripts/bench-train.sh, bench-infer.sh and profile-step.sh.
# Env: BIN (a prebuilt bench_step: printed as is, nothing built), PROFILE (cargo profile,
#      default release; `dev` is the test profile).
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ -n "${BIN:-}" ]]; then
  echo "$BIN"
  exit 0
fi
profile="${PROFILE:-release}"
cargo build --profile "$profile" -p matmap-train --example bench_step >&2
dir="$profile"; [[ "$profile" == dev ]] && dir=debug
echo "${CARGO_TARGET_DIR:-$PWD/target}/$dir/examples/bench_step"
