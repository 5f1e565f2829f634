#!/usr/bin/env bash
# The test command of the README: fetches the real public test data (evo's TUM trajectories and
# ROS bags, sha256-checked) and runs every test of the workspace.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/fetch-evo.sh
export MATMAP_EVO_DIR="${MATMAP_EVO_DIR:-$PWD/.cache/evo/evo-1.38.1}"
cargo test --workspace --all-targets "$@"
