#!/usr/bin/env bash
# One entry point for the side-by-side benchmarks (throughput vs PyTorch included). Not a test.
# Runs the parts one after another (never two at once, so they do not compete for the cores)
# and prints one markdown report: date, commit, CPU model, cores, load average before and
# after, then one table per part. docs/benchmarks/ keeps the recorded ones.
#
#   scripts/bench.sh [--parts models,slam,mapper,memory,synth] [--seq20 DIR] [--slam-seq DIR]
#                    [--threads "2 1"] [--size 224] [--batch 2] [--iters 3]
#                    [--detector DIR --classifier DIR [--conf C]] [--out FILE]
#
# Parts (default: all, in the order synth, mapper/memory, slam, models):
#   models  Burn flex vs PyTorch CPU images/s, forward (inference) and forward+backward, ResNet-18
#           and ResNet-101 single branch and CAFN-101, via scripts/bench-models.sh, once per
#           --threads value (the same thread count on both sides). Release build of the example.
#           FLEX_FEATURES=burn/x86-v4 is passed through (AVX-512 kernels).
#   slam    scripts/bench-slam.sh on --slam-seq (default: a fresh 4 s 640×480 default-world
#           sequence): ours with and without loop closing, Open3D odometry, OpenCV ORB.
#   mapper  `matmap map` on the 20 s sequence: profile.json per keyframe vs the paper's. With
#           --detector/--classifier (trained checkpoints) OBJ and MCN are real; otherwise the
#           sequence's ground-truth detections.jsonl is read (OBJ/MCN ≈ 0). Poses from our SLAM.
#   memory  peak RSS of that same `matmap map` run (/usr/bin/time -v, maximum resident set).
#   synth   wall time of a fresh `matmap synth --parts sequence` render of the default world
#           (20 s, 640×480); the target is under ~2 min on 2 cores. If --seq20 is not given
#           this fresh sequence is the one mapped.
# Everything but `models` uses the dev build (`cargo build --workspace`; matmap-data, -mapping
# and -model are at opt-level 3 in the dev profile).
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-target}"

parts="models,slam,mapper,memory,synth"
seq20="" slam_seq="" threads="$(nproc)" size=224 batch=2 iters=3 detector="" classifier="" conf="" out=""
while [ $# -gt 0 ]; do
    case "$1" in
        --parts) parts="$2"; shift 2 ;;
        --seq20) seq20="$2"; shift 2 ;;
        --slam-seq) slam_seq="$2"; shift 2 ;;
        --threads) threads="$2"; shift 2 ;;
        --size) size="$2"; shift 2 ;;
        --batch) batch="$2"; shift 2 ;;
        --iters) iters="$2"; shift 2 ;;
        --detector) detector="$2"; shift 2 ;;
        --classifier) classifier="$2"; shift 2 ;;
        --conf) conf="$2"; shift 2 ;;
        --out) out="$2"; shift 2 ;;
        -h|--help) sed -n '2,26p' "$0"; exit 0 ;;
        *) echo "bench.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
    esac
done
has() { [[ ",$parts," == *",$1,"* ]]; }
for p in ${parts//,/ }; do
    case "$p" in models|slam|mapper|memory|synth) ;; *) echo "bench.sh: unknown part '$p'" >&2; exit 2 ;; esac
done
if { [ -n "$detector" ] && [ -z "$classifier" ]; } || { [ -z "$detector" ] && [ -n "$classifier" ]; }; then
    echo "bench.sh: --detector and --classifier go together" >&2; exit 2
fi

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
report="$work/report.md"
emit() { tee -a "$report"; }
loadavg() { cut -d' ' -f1-3 /proc/loadavg; }

{
    echo "## matmap benchmarks"
    echo
    echo "- date: $(date -u '+%Y-%m-%d %H:%M UTC'), commit $(git rev-parse --short HEAD 2>/dev/null || echo '?')"
    echo "- CPU: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//'), $(nproc) cores, $(awk '/MemTotal/ {printf "%.0f GiB", $2/1048576}' /proc/meminfo) RAM, AVX-512: $(grep -q avx512f /proc/cpuinfo && echo yes || echo no)"
    echo "- load average (1/5/15 min) at start: $(loadavg)"
    echo
} | emit

if has synth || has mapper || has memory || { has slam && [ -z "$slam_seq" ]; }; then
    cargo build -q --workspace
fi
bin="$CARGO_TARGET_DIR/debug/matmap"

if has synth; then
    start=$(date +%s.%N)
    "$bin" synth --out "$work/synth" --parts sequence --json > "$work/synth.json"
    end=$(date +%s.%N)
    python3 - "$work/synth.json" "$start" "$end" <<'PY' | emit
import json, sys
s = json.load(open(sys.argv[1]))
wall = float(sys.argv[3]) - float(sys.argv[2])
f = s["sequence"]["frames"]
c = s["camera"]
print("### Synthetic world render (`matmap synth --parts sequence`, default config, dev build)\n")
print("| frames | size | wall (s) | render + write (s) | ms/frame | target |")
print("|---:|---|---:|---:|---:|---|")
print(f"| {f} | {c['width']}×{c['height']} | {wall:.1f} | {s['sequence_wall_s']:.1f} | {s['ms_per_frame']:.0f} | < ~120 s on 2 cores |\n")
PY
    [ -n "$seq20" ] || seq20="$work/synth/sequence"
fi

if has mapper || has memory; then
    [ -n "$seq20" ] || { echo "bench.sh: mapper/memory need --seq20 DIR (or the synth part)" >&2; exit 2; }
    [ -f "$seq20/rgb.txt" ] || seq20="$seq20/sequence"
    [ -f "$seq20/rgb.txt" ] || { echo "bench.sh: $seq20 has no rgb.txt (not a TUM-layout sequence)" >&2; exit 2; }
    if [ -n "$detector" ]; then
        det=(--detector "$detector" --classifier "$classifier"); detlabel="detector \`$detector\` + classifier \`$classifier\`"
        [ -z "$conf" ] || { det+=(--conf "$conf"); detlabel="$detlabel, --conf $conf"; }
    else
        det=(--detections "$seq20/detections.jsonl"); detlabel="ground-truth detections.jsonl (OBJ/MCN not run)"
    fi
    /usr/bin/time -v -o "$work/time.txt" "$bin" map --sequence "$seq20" "${det[@]}" --poses slam \
        --out "$work/map" --json > "$work/map.json" 2> "$work/map.err" \
        || { cat "$work/map.err" >&2; echo "bench.sh: matmap map failed" >&2; exit 1; }
    python3 - "$work/map/profile.json" "$work/time.txt" "$detlabel" "$seq20" "$(has mapper && echo 1 || echo 0)" "$(has memory && echo 1 || echo 0)" <<'PY' | emit
import json, re, sys
p = json.load(open(sys.argv[1]))
tv = open(sys.argv[2]).read()
label, seq, mapper, memory = sys.argv[3], sys.argv[4], sys.argv[5] == "1", sys.argv[6] == "1"
paper = {"obj": 56.0, "mcn": 3.27, "vslam": 6.34, "cloud": None, "voxm": 92.0, "propagation": 8.26, "total": 165.87}
names = {"obj": "OBJ (detector)", "mcn": "MCN (classifier)", "vslam": "VSLAM", "cloud": "map points (in the paper's VSLAM)", "voxm": "VOXM (lifting + voxel matching)",
         "propagation": "propagation (association + MSCC)", "total": "total"}
if mapper:
    print(f"### Mapper per-keyframe profile (`matmap map --poses slam`, {p['keyframes']} keyframes of {p['frames']} frames)\n")
    print(f"Sequence `{seq}`; detections: {label}. Paper: §IV, laptop.\n")
    print("| stage | paper (ms) | matmap mean (ms) | matmap p95 (ms) | matmap / paper |")
    print("|---|---:|---:|---:|---:|")
    for k, v in paper.items():
        s = p[k]
        ratio = f"{s['mean'] / v:.2f}" if v else "–"
        print(f"| {names[k]} | {v if v else '–'} | {s['mean']:.2f} | {s['p95']:.2f} | {ratio} |")
    print()
if memory:
    rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", tv).group(1))
    wall = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): (\S+)", tv).group(1)
    user = float(re.search(r"User time \(seconds\): (\S+)", tv).group(1))
    sys_ = float(re.search(r"System time \(seconds\): (\S+)", tv).group(1))
    print("### Memory (`/usr/bin/time -v matmap map`, same run)\n")
    print("| sequence frames | keyframes | peak RSS (MiB) | wall (m:ss) | CPU user + sys (s) |")
    print("|---:|---:|---:|---|---:|")
    print(f"| {p['frames']} | {p['keyframes']} | {rss / 1024:.0f} | {wall} | {user + sys_:.1f} |\n")
PY
fi

if has slam; then
    if [ -z "$slam_seq" ]; then
        sed 's/^duration_s = .*/duration_s = 4.0/' configs/synth/default.toml > "$work/synth4.toml"
        "$bin" synth --config "$work/synth4.toml" --out "$work/seq4" --parts sequence --json > /dev/null
        slam_seq="$work/seq4"
    fi
    {
        echo "### SLAM vs Open3D RGB-D odometry and OpenCV ORB (scripts/bench-slam.sh, dev build)"
        echo
        scripts/bench-slam.sh "$slam_seq"
        echo
    } | emit
fi

if has models; then
    for t in $threads; do
        RAYON_NUM_THREADS="$t" MODELS="resnet18 resnet101 cafn101" \
            scripts/bench-models.sh "$size" "$batch" "$iters" > "$work/models-$t.txt"
    done
    python3 - "$size" "$batch" "$iters" "${FLEX_FEATURES:-default}" "$work"/models-*.txt <<'PY' | emit
import json, re, sys
size, batch, iters, feats = sys.argv[1:5]
print(f"### Material models, Burn flex vs PyTorch CPU (images/s, {size}×{size}, batch {batch}, mean of {iters} steps after one warm-up; flex features: {feats})\n")
print("| model | threads | Burn fwd | PyTorch fwd | Burn / PyTorch fwd | Burn train | PyTorch train | Burn / PyTorch train |")
print("|---|---:|---:|---:|---:|---:|---:|---:|")
torch_version = "?"
for path in sys.argv[5:]:
    t = re.search(r"models-(\d+)\.txt$", path).group(1)
    rows = {}
    for line in open(path):
        if line.startswith("{"):
            r = json.loads(line)
            side = "burn" if r["impl"] == "burn-flex" else "torch"
            if side == "torch":
                torch_version = r["impl"]
            rows.setdefault(r["model"], {})[side] = r
    for m, d in rows.items():
        b, p = d.get("burn"), d.get("torch")
        if b is None:
            continue
        if p is None:
            print(f"| {m} | {t} | {b['forward_img_s']:.2f} | – | – | {b['train_img_s']:.2f} | – | – |")
        else:
            print(f"| {m} | {t} | {b['forward_img_s']:.2f} | {p['forward_img_s']:.2f} | {b['forward_img_s'] / p['forward_img_s']:.2f} "
                  f"| {b['train_img_s']:.2f} | {p['train_img_s']:.2f} | {b['train_img_s'] / p['train_img_s']:.2f} |")
print(f"\nPyTorch: {torch_version}. Train = forward + backward of mean(logits²) (no optimiser step); "
      "cafn101 on the PyTorch side is two dilated torchvision ResNet-101 branches (no gates, no aux heads).\n")
PY
fi

echo "- load average at end: $(loadavg)" | emit
if [ -n "$out" ]; then
    cp "$report" "$out.tmp" && mv "$out.tmp" "$out"
fi
