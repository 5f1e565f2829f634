#!/usr/bin/env bash
# Load throughput of Washington RGB-D crops (RGB + 16-bit depth + mask + loc.txt per frame group)
# on a generated set in the exact release layout. Not part of CI.
#
#   scripts/bench-washington-load.sh [DIR] [GROUPS] [W] [H]     (default /tmp/matmap-wash 3000 96 80)
#
# Our crate is built at opt-level 3 on top of the dev profile, whose dependencies are already
# opt-level 3 (root Cargo.toml), so no release build of Burn is needed.
set -euo pipefail
cd "$(dirname "$0")/.."
dir="${1:-/tmp/matmap-wash}"
cargo run -q -p matmap-data --example washington_load \
    --config 'profile.dev.package.matmap-data.opt-level=3' \
    --config 'profile.dev.package.matmap-data.debug-assertions=false' \
    --config 'profile.dev.package.matmap-data.overflow-checks=false' \
    -- "$dir" "${2:-3000}" "${3:-96}" "${4:-80}"
