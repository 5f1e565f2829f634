#!/usr/bin/env bash
# The mapper's ablation (not a test): maps each synthetic sequence once per variant and scores
# every map with `matmap eval map` (the sequence's exact-geometry ground_truth.ply). Variants, each
# a set of `--set` overrides on the base mapping config:
#   paper      points geometry, depth-mode lift, VOXM + MSCC        (the paper's pipeline as before)
#   +support   points geometry, segment lift,    VOXM + MSCC        (support separation)
#   +evidence  points geometry, segment lift,    per-point evidence (background votes)
#   +room      +evidence with the learnt floor as support sample by sample (earlier keyframes
#              rechecked once it is found) and planar classes split from their wall by colour
#   +transparent +room with glass boxes lifted as transparent objects (their scattered real
#              returns kept through the flying-pixel filter)
#   +smooth    +transparent with each keyframe's depth denoised by local plane fits before
#              back-projection
#   +dense     +smooth with keyframe pixels sampled on a stride of 2 at a 525 px focal length
#              instead of 4 (the shipped default; every variant above keeps 4)
#   +fused     +dense on TSDF geometry
# Prints (and writes to OUT/ablation.md) the mean ± std over the sequences of mean IoU, material
# accuracy, coverage, AP@0.25, the ceiling and the geometric agreement per variant, and the paper's
# Table IV layout (per material: #objects, IoU, AP@0.25) averaged over the sequences.
#
# Usage: scripts/map-ablation.sh OUT SEQUENCE...
# Env: MATMAP (binary; default: `cargo build` and the dev-profile binary),
#      MATMAP_MAP_CONFIG (base config; default: the built-in configs/mapping/default.toml),
#      MATMAP_ABLATION_POSES (slam, the default, or groundtruth),
#      MATMAP_ABLATION_DETECTIONS (a detections file name inside each sequence folder;
#      default detections.jsonl, the ground truth; `matmap detect` writes one from checkpoints),
#      MATMAP_ABLATION_VARIANTS (a subset of the names above, space separated).
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ $# -lt 2 ]]; then
  echo "usage: scripts/map-ablation.sh OUT SEQUENCE...  (synthetic sequence folders with detections)" >&2
  exit 2
fi
out="$1"
shift
mkdir -p "$out"
poses="${MATMAP_ABLATION_POSES:-slam}"
dets="${MATMAP_ABLATION_DETECTIONS:-detections.jsonl}"
bin="${MATMAP:-}"
if [[ -z "$bin" ]]; then
  cargo build -q -p matmap
  bin="${CARGO_TARGET_DIR:-target}/debug/matmap"
fi
config=()
if [[ -n "${MATMAP_MAP_CONFIG:-}" ]]; then
  config=(--config "$MATMAP_MAP_CONFIG")
fi
sparse="cloud.pixel_stride=4"
raw="cloud.smooth_radius=0 $sparse"
opaque="lift.transparent_materials=[] $raw"
no_room="support.room_samples=none support.planar_classes=[] $opaque"
declare -A variants=(
  [paper]="cloud.geometry=points lift.method=depth-mode propagation.mode=mscc $no_room"
  [+support]="cloud.geometry=points lift.method=segment propagation.mode=mscc $no_room"
  [+evidence]="cloud.geometry=points lift.method=segment propagation.mode=evidence $no_room"
  [+room]="cloud.geometry=points lift.method=segment propagation.mode=evidence $opaque"
  [+transparent]="cloud.geometry=points lift.method=segment propagation.mode=evidence $raw"
  [+smooth]="cloud.geometry=points lift.method=segment propagation.mode=evidence $sparse"
  [+dense]="cloud.geometry=points lift.method=segment propagation.mode=evidence"
  [+fused]="cloud.geometry=tsdf lift.method=segment propagation.mode=evidence"
)
names="${MATMAP_ABLATION_VARIANTS:-paper +support +evidence +room +transparent +smooth +dense +fused}"
for seq in "$@"; do
  [[ -f "$seq/$dets" && -f "$seq/ground_truth.ply" ]] || {
    echo "map-ablation: $seq has no $dets or no ground_truth.ply (made by matmap synth)" >&2
    exit 1
  }
  tag="$(basename "$(dirname "$(realpath "$seq")")")-$(basename "$seq")"
  for name in $names; do
    sets=()
    for kv in ${variants[$name]}; do sets+=(--set "$kv"); done
    dir="$out/$tag/$name"
    rm -rf "$dir"
    mkdir -p "$out/$tag"
    "$bin" map --sequence "$seq" --detections "$seq/$dets" --poses "$poses" "${config[@]}" "${sets[@]}" \
      --out "$dir" >"$dir.log" 2>&1 || { cat "$dir.log" >&2; exit 1; }
    "$bin" eval map "$dir" --ground-truth "$seq" --align poses --json >"$dir.json"
    echo "map-ablation: $tag $name: $(jq -r '"mean IoU \(.mean_iou*1000|round/1000), ceiling \(.ceiling_mean_iou*1000|round/1000)"' "$dir.json")" >&2
  done
done
python3 - "$out" "$names" "$@" <<'EOF' | tee "$out/ablation.md"
import json, os, statistics, sys
out, names, seqs = sys.argv[1], sys.argv[2].split(), sys.argv[3:]
tags = [os.path.basename(os.path.dirname(os.path.realpath(s))) + "-" + os.path.basename(os.path.realpath(s)) for s in seqs]
runs = {n: [json.load(open(f"{out}/{t}/{n}.json")) for t in tags] for n in names}
def ms(xs):
    xs = [x for x in xs if x is not None]
    if not xs:
        return "-"
    sd = statistics.stdev(xs) if len(xs) > 1 else 0.0
    return f"{statistics.mean(xs):.3f} ± {sd:.3f}"
keys = [("mean IoU", "mean_iou"), ("material accuracy", "material_accuracy"), ("coverage", "coverage"),
        ("AP@0.25 (material)", "map25_material"), ("ceiling mean IoU", "ceiling_mean_iou"),
        ("geometric agreement", "geometric_agreement")]
print(f"{len(tags)} sequences ({', '.join(tags)}); mean ± std over sequences.\n")
print("| variant | " + " | ".join(k for k, _ in keys) + " | map voxels |")
print("|---|" + "---:|" * (len(keys) + 1))
for n in names:
    cells = [ms([r[k] for r in runs[n]]) for _, k in keys]
    cells.append(f"{statistics.mean(r['map_voxels'] for r in runs[n]):.0f}")
    print(f"| {n} | " + " | ".join(cells) + " |")
print("\nTable IV layout, per material (IoU and AP@0.25 mean over the sequences where the material is present):\n")
mats = []
for n in names:
    for r in runs[n]:
        for m in r["per_material"]:
            if (m["gt_voxels"] > 0 or m["gt_objects"] > 0) and m["material"] not in mats:
                mats.append(m["material"])
print("| Material | #Objects | " + " | ".join(f"{n} IoU | {n} AP@0.25" for n in names) + " |")
print("|---|---:|" + "---:|---:|" * len(names))
for mat in sorted(mats):
    objs = sum(m["gt_objects"] for r in runs[names[0]] for m in r["per_material"] if m["material"] == mat)
    row = [mat, str(objs)]
    for n in names:
        per = [m for r in runs[n] for m in r["per_material"] if m["material"] == mat and m["gt_voxels"] > 0]
        iou = statistics.mean(m["iou"] for m in per) if per else None
        aps = [m["ap25"] for r in runs[n] for m in r["per_material"] if m["material"] == mat and m["ap25"] is not None]
        row += ["-" if iou is None else f"{iou:.3f}", f"{statistics.mean(aps):.3f}" if aps else "-"]
    print("| " + " | ".join(row) + " |")
EOF
