#!/usr/bin/env bash
# Regenerates docs/synth-contact-sheet.png: the default world with procedural textures only (no
# GPL GIMP tile is reproduced in the repository) and four frames spread over the 20 s sequence
# (frame rate 0.2 Hz, so frames at 0, 5, 10 and 15 s of the default path).
set -euo pipefail
cd "$(dirname "$0")/.."
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
sed -e 's/^use_gimp = true/use_gimp = false/' -e 's/^fps = 30.0/fps = 0.2/' configs/synth/default.toml > "$tmp/sheet.toml"
cargo run --quiet -p matmap -- synth --out "$tmp/out" --config "$tmp/sheet.toml" --parts sequence \
  --contact-sheet docs/synth-contact-sheet.png
