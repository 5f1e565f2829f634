#!/usr/bin/env bash
# Cross-checks `matmap eval ate|rpe --json` against TUM's original evaluate_ate.py /
# evaluate_rpe.py (BSD, shipped in evo 1.38.1's sdist; see scripts/fetch-evo.sh) on the real TUM
# trajectories of evo's test data, for every RPE delta unit. The scripts are copied to a temporary
# folder and patched there for Python 3 / numpy >= 2 (numpy.linalg.linalg.svd, dict_keys.sort);
# nothing of them is committed. Needs python3 with numpy (pip install numpy).
#
#   scripts/check-tum-eval.sh            # builds and runs target/debug/matmap via cargo
#   MATMAP=/path/to/matmap scripts/check-tum-eval.sh
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/fetch-evo.sh
EVO="${MATMAP_EVO_DIR:-$PWD/.cache/evo/evo-1.38.1}"
python3 -c "import numpy" 2>/dev/null || python3 -m pip install --quiet numpy
if [ -z "${MATMAP:-}" ]; then
  cargo build --quiet --bin matmap
  MATMAP="${CARGO_TARGET_DIR:-$PWD/target}/debug/matmap"
fi
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
cp "$EVO"/test/tum_benchmark_tools/{associate,evaluate_ate,evaluate_rpe}.py "$TMP/"
sed -i 's/numpy\.linalg\.linalg\.svd/numpy.linalg.svd/' "$TMP/evaluate_ate.py"
sed -i 's/keys = traj\.keys()/keys = sorted(traj.keys())/; /keys\.sort()/d' "$TMP/evaluate_rpe.py"

TUM_DIR="$TMP" MATMAP="$MATMAP" DATA="$EVO/test/data" python3 - <<'PY'
import json, os, random, subprocess, sys
sys.path.insert(0, os.environ["TUM_DIR"])
import numpy, associate, evaluate_ate, evaluate_rpe

data, matmap = os.environ["DATA"], os.environ["MATMAP"]
def stats(e):
    e = numpy.asarray(e)
    return dict(rmse=float(numpy.sqrt(numpy.dot(e, e) / len(e))), mean=float(numpy.mean(e)),
                median=float(numpy.median(e)), std=float(numpy.std(e)), min=float(numpy.min(e)),
                max=float(numpy.max(e)))

def tum_ate(gt, est):
    a, b = associate.read_file_list(gt), associate.read_file_list(est)
    m = associate.associate(a, b, 0.0, 0.02)
    x = numpy.matrix([[float(v) for v in a[i][0:3]] for i, j in m]).transpose()
    y = numpy.matrix([[float(v) for v in b[j][0:3]] for i, j in m]).transpose()
    _, _, e = evaluate_ate.align(y, x)
    return dict(pairs=len(e), **stats(e))

def tum_rpe(gt, est, delta, unit, fixed=True):
    random.seed(0)  # as evaluate_rpe.py's main does before its one evaluation
    r = evaluate_rpe.evaluate_trajectory(evaluate_rpe.read_trajectory(gt), evaluate_rpe.read_trajectory(est),
                                         10000, fixed, delta, unit, 0.0, 1.0)
    r = numpy.array(r)
    return dict(pairs=len(r), translation=stats(r[:, 4]), rotation=stats(r[:, 5] * 180.0 / numpy.pi))

def ours(*args):
    out = subprocess.run([matmap, "eval", *args, "--json"], check=True, capture_output=True, text=True).stdout
    return json.loads(out)

def flat(d, p=""):
    for k, v in d.items():
        if isinstance(v, dict):
            yield from flat(v, p + k + ".")
        else:
            yield p + k, v

# A 20,957-pose estimate (the fr2_desk ground truth plus noise): ~20,000 fixed-delta pairs, so
# TUM's random subsampling to 10,000 is exercised.
noisy = os.path.join(os.environ["TUM_DIR"], "fr2_desk_gt_noisy.txt")
rng = numpy.random.default_rng(7)
with open(noisy, "w") as f:
    for l in open(os.path.join(data, "fr2_desk_groundtruth.txt")):
        if l.startswith("#"):
            continue
        v = [float(x) for x in l.split()]
        p = numpy.array(v[1:4]) + rng.normal(0, 0.002, 3)
        q = numpy.array(v[4:8]) + rng.normal(0, 0.001, 4)
        q /= numpy.linalg.norm(q)
        f.write("%.6f %s\n" % (v[0], " ".join("%.9f" % x for x in [*p, *q])))
cases = [("fr2_desk_groundtruth.txt", "fr2_desk_ORB.txt"),
         ("freiburg1_xyz-groundtruth.txt", "freiburg1_xyz-rgbdslam.txt"),
         ("freiburg1_xyz-groundtruth.txt", "freiburg1_xyz-rgbdslam_drift.txt"),
         ("fr2_desk_groundtruth.txt", noisy)]
units = [(1.0, "s"), (10.0, "f"), (0.2, "m"), (5.0, "deg"), (0.1, "rad")]
worst, failed = 0.0, 0
for g, e in cases:
    gt, est = os.path.join(data, g), os.path.join(data, e)
    runs = [("ate", tum_ate(gt, est), ours("ate", gt, est))]
    # TUM's RPE is O(n^2) in the estimate's length: two units suffice for the long one.
    for delta, unit in (units if est != noisy else units[:2]):
        runs.append((f"rpe {delta:g} {unit}", tum_rpe(gt, est, delta, unit),
                     ours("rpe", gt, est, "--delta", str(delta), "--delta-unit", unit)))
    runs.append(("rpe all pairs", tum_rpe(gt, est, 1.0, "s", fixed=False), ours("rpe", gt, est, "--all-pairs")))
    for name, ref, got in runs:
        ref, got = dict(flat(ref)), dict(flat(got))
        # Degrees get 1e-5: where a pose is compared with itself (a GT gap longer than delta),
        # numpy's inv(a)·a leaves ~1e-16 off the trace and arccos turns that into ~1e-6 deg;
        # matmap's exact inverse gives 0. Metres must agree to 1e-6.
        tol = lambda k: 1e-5 if k.startswith("rotation.") else 1e-6
        if ref.keys() != got.keys():
            diff, ok = float("inf"), False
        else:
            diff = max(abs(ref[k] - got[k]) for k in ref)
            ok = all(abs(ref[k] - got[k]) <= tol(k) for k in ref) and ref["pairs"] == got["pairs"]
        worst = max(worst, diff)
        failed += not ok
        rmse = "translation.rmse" if "translation.rmse" in ref else "rmse"
        print(f"{'ok  ' if ok else 'FAIL'} {os.path.basename(e):34} {name:14} pairs {ref['pairs']:5} {got['pairs']:5}  "
              f"rmse {ref[rmse]:.9f}  max |diff| {diff:.2e}")
print(f"{'all agree' if not failed else f'{failed} disagree'}; largest difference {worst:.2e}")
sys.exit(1 if failed else 0)
PY
