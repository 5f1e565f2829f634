#!/usr/bin/env bash
# The layering check of ARCHITECTURE.md, run by .ci/run: every workspace crate may depend (normal
# or build dependencies) only on crates of a lower layer, and the crates that must stay free of
# neural-network code pull in no `burn*` crate at all (`cargo tree -e normal` of each, features
# resolved as when that crate is built alone).
set -euo pipefail
cd "$(dirname "$0")/.."

# layer  crate — a crate may use crates of strictly lower layers only.
LAYERS='
0 matmap-data
0 matmap-kernels
1 matmap-synth
1 matmap-model
2 matmap-slam
2 matmap-train
2 matmap-perception
3 matmap-mapping
4 matmap-eval
5 matmap-pipeline
6 matmap
'
BURN_FREE="matmap-data matmap-kernels matmap-synth matmap-slam matmap-mapping matmap-eval"

cargo metadata --format-version 1 --no-deps --offline 2>/dev/null > /tmp/matmap-metadata.$$ \
  || cargo metadata --format-version 1 --no-deps > /tmp/matmap-metadata.$$
trap 'rm -f /tmp/matmap-metadata.$$' EXIT
LAYERS="$LAYERS" python3 - /tmp/matmap-metadata.$$ <<'PY'
import json, os, sys
layer = {}
for line in os.environ["LAYERS"].strip().splitlines():
    n, name = line.split()
    layer[name] = int(n)
meta = json.load(open(sys.argv[1]))
members = {p["name"]: p for p in meta["packages"] if p["id"] in meta["workspace_members"]}
bad = []
for name in sorted(members):
    if name not in layer:
        bad.append(f"{name}: not in the layer table of scripts/check-layers.sh (add it with its layer)")
for name, p in sorted(members.items()):
    for d in p["dependencies"]:
        if d["name"] not in layer or d.get("kind") == "dev":
            continue
        if layer[d["name"]] >= layer.get(name, -1):
            bad.append(f"{name} (layer {layer.get(name)}) depends on {d['name']} (layer {layer[d['name']]})")
if bad:
    print("layering check failed:", *bad, sep="\n  ")
    sys.exit(1)
print(f"layers: {len(members)} crates, every dependency points down")
PY
for c in $BURN_FREE; do
  if cargo tree -e normal -p "$c" --prefix none --format '{p}' | grep -E '^burn' | sort -u | head -5 | grep .; then
    echo "layering check failed: $c pulls in the burn crates above" >&2
    exit 1
  fi
done
echo "burn-free: $BURN_FREE"
