#!/usr/bin/env bash
# The Table IV ablation (not a test): maps one synthetic sequence from its ground-truth detections
# and ground-truth poses (or the detections and poses the env below names) three times and scores each map with `matmap eval map`:
#   mscc      [fusion] mode = voting,   [propagation] mode = mscc     (the paper: VOXM + MSCC + voting)
#   bayesian  [fusion] mode = bayesian, [propagation] mode = mscc     (VOXM + MSCC + log-odds fusion)
#   per-box   [fusion] mode = voting,   [propagation] mode = per-box  (points inside a 3D box take its label)
# Every other value comes from the base config. Prints a markdown table in the paper's Table IV
# layout (per material class: #objects, IoU, AP at 3D IoU 0.25 and 0.5; an average row) and also
# writes it to OUT.md when given.
#
# Usage: scripts/table-iv.sh SEQUENCE [OUT.md]
# Env: MATMAP (binary; default: `cargo build` and the dev-profile binary, matmap-slam and matmap-mapping are built
#      at opt-level 3 there), MATMAP_MAP_CONFIG (base config; default configs/mapping/default.toml),
#      MATMAP_TABLE_KEEP (folder to keep the maps and the eval JSON in),
#      MATMAP_TABLE_DETECTIONS (detections file; default SEQUENCE/detections.jsonl, the ground truth;
#      `matmap detect --detector D --classifier C` writes one from trained checkpoints),
#      MATMAP_TABLE_POSES (groundtruth, the default, or slam).
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ $# -lt 1 || ! -d "$1" ]]; then
  echo "usage: scripts/table-iv.sh SEQUENCE [OUT.md]  (SEQUENCE: a synthetic sequence folder with detections.jsonl)" >&2
  exit 2
fi
seq="$1"
out="${2:-}"
detections="${MATMAP_TABLE_DETECTIONS:-$seq/detections.jsonl}"
poses="${MATMAP_TABLE_POSES:-groundtruth}"
base="${MATMAP_MAP_CONFIG:-configs/mapping/default.toml}"
if [[ -n "${MATMAP_TABLE_KEEP:-}" ]]; then
  work="$MATMAP_TABLE_KEEP"
  mkdir -p "$work"
else
  work="$(mktemp -d)"
  trap 'rm -rf "$work"' EXIT
fi
bin="${MATMAP:-}"
if [[ -z "$bin" ]]; then
  cargo build -q --workspace
  bin="${CARGO_TARGET_DIR:-target}/debug/matmap"
fi
settings=("mscc voting mscc" "bayesian bayesian mscc" "per-box voting per-box")
files=()
for s in "${settings[@]}"; do
  read -r name fusion propagation <<<"$s"
  cfg="$work/$name.toml"
  sed -e "/^\[fusion\]/,/^\[/ s/^mode = .*/mode = \"$fusion\"/" \
      -e "/^\[propagation\]/,/^\[/ s/^mode = .*/mode = \"$propagation\"/" "$base" >"$cfg"
  "$bin" map --sequence "$seq" --detections "$detections" --poses "$poses" \
    --config "$cfg" --out "$work/$name" >/dev/null 2>"$work/$name.log" || { cat "$work/$name.log" >&2; exit 1; }
  "$bin" eval map "$work/$name" --ground-truth "$seq" --json >"$work/$name.json"
  files+=("$work/$name.json")
done
table="$(jq -rs --arg names "mscc bayesian per-box" '
  def f: if . == null then "-" else (. * 1000 | round / 1000 | tostring) end;
  ($names | split(" ")) as $n
  | . as $runs
  | [$runs[0].per_material[] | select(.gt_voxels > 0 or .gt_objects > 0) | .material] as $mats
  | "| Material class | " + ([$n[] | "\(.) #Objects | \(.) IoU | \(.) AP@0.25 | \(.) AP@0.5"] | join(" | ")) + " |",
    "|---|" + ([range(0; ($n | length) * 4)] | map("---:") | join("|")) + "|",
    ($mats[] as $m
      | "| \($m) | " + ([$runs[] | (.per_material[] | select(.material == $m)) as $r
          | "\($r.gt_objects) | \($r.iou | f) | \($r.ap25 | f) | \($r.ap50 | f)"] | join(" | ")) + " |"),
    "| Average | " + ([$runs[] | "\(.gt_objects) (total) | \(.mean_iou | f) | \(.map25_material | f) | \(.map50_material | f)"] | join(" | ")) + " |",
    "",
    "Coverage: " + ([range(0; $n | length) as $i | "\($n[$i]) \($runs[$i].coverage | f)"] | join(", "))
      + "; mapped objects: " + ([range(0; $n | length) as $i | "\($n[$i]) \($runs[$i].detected_objects)"] | join(", ")) + "."
' "${files[@]}")"
echo "$table"
if [[ -n "$out" ]]; then
  printf '%s\n' "$table" >"$out"
fi
