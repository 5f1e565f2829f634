#!/usr/bin/env python3
"""The paper's Table II: material classification on the Washington RGB-D Object dataset, five-fold
cross-validation, RGB only, depth only, late fusion and the CAFN (CA fusion), all with the
paper-size config (two ResNet-101 at 224x224, level-wise supervision, `other` below 0.5).

    scripts/reproduce/table2-washington.sh WASHINGTON_ROOT --out OUT [--init RESNET101.pth]
        [--materials MAP.toml] [--dry-run] [--backend flex|wgpu|cuda] [--matmap BIN]

WASHINGTON_ROOT is the cropped release, rgbd-dataset/ (<category>/<category>_<i>/
<category>_<i>_<video>_<frame>_{crop,depthcrop,maskcrop}.png and _loc.txt). The folds are
instance-disjoint (no object in both training and test) and stratified by material; every 5th
frame of each video is used (Lai et al.'s protocol). The category -> material mapping is
configs/materials/washington.toml (its reasons: docs/datasets.md); Washington has no wooden
category, so the wood row stays N/A unless --materials names a map that adds wooden categories
you placed in the same layout (docs/reproduce.md).

Writes OUT/table2.md and OUT/table2.csv: per material the paper's four columns and ours (recall,
mean ± std over folds), and whether the paper's ordering (CA fusion > late fusion > the better
single modality, in overall accuracy) holds. The paper's late fusion joins the two modalities'
predictions (`late_fusion_scores`: the class probabilities of an RGB and a depth network
averaged); `--methods ...,late_fusion` adds late fusion of features as a fifth column. With
--dry-run everything runs under OUT/dry-run on two crops per class and one optimiser step per
fold, and the full protocol's commands are printed with their expected time per fold.
"""

import sys
from pathlib import Path

from common import ROOT, classifier_parser, cv_command, plan_lines, read_report, run_cv, write_table

CONFIG = ROOT / "configs" / "train" / "cafn-paper.toml"
# The paper's four columns; its late fusion joins the two modalities' predictions.
METHODS = [("rgb_only", "RGB only"), ("depth_only", "Depth only"), ("late_fusion_scores", "Late fusion"),
           ("cafn", "CA fusion")]
# Not in the paper: late fusion of features (one head on the joined last features), on request.
EXTRA = [("late_fusion", "late fusion of features")]
# The paper's Table II (%): material -> (RGB only, Depth only, Late fusion, Ours).
PAPER = {
    "cardboard": (77.4, 73.8, 73.1, 83.4), "ceramic": (87.3, 84.1, 90.8, 95.2),
    "cloth": (82.1, 79.8, 82.5, 87.8), "glass": (86.3, 83.7, 86.2, 94.2), "metal": (87.3, 85.3, 89.1, 93.8),
    "paper": (69.9, 68.3, 64.2, 76.1), "plastic": (90.0, 87.3, 91.2, 95.6), "rubber": (86.3, 85.4, 87.2, 94.0),
    "sponge": (84.8, 82.5, 86.5, 92.7), "wood": (84.3, 82.6, 83.5, 88.7),
}


def cell(v):
    if v is None:
        return "N/A"
    return f"{100 * v[0]:.2f} ± {100 * v[1]:.2f}" if v[2] > 1 else f"{100 * v[0]:.2f}"


def main():
    ap = classifier_parser(__doc__)
    ap.add_argument("washington", type=Path, help="Washington RGB-D Object root (rgbd-dataset/)")
    ap.add_argument("--materials", type=Path, help="category -> material map (default: the shipped one)")
    ap.add_argument("--methods", default=",".join(m for m, _ in METHODS),
                    help="comma-separated methods (default: the paper's four; late_fusion adds late fusion of "
                         "features)")
    a = ap.parse_args()
    methods = [m for m in a.methods.split(",") if m]
    known = [m for m, _ in METHODS]
    allowed = known + [m for m, _ in EXTRA]
    if not methods or any(m not in allowed for m in methods):
        sys.exit(f"table2-washington: --methods takes a subset of {','.join(allowed)}")
    work = a.out / ("dry-run" if a.dry_run else "cv")
    sets = [f"data.materials=\"{a.materials.resolve()}\""] if a.materials else []
    commands = []
    for m in methods:
        run_cv(a, cv_command(a, CONFIG, a.washington, work, sets + [f"arch=\"{m}\""]), "table2-washington")
        commands.append(cv_command(a, CONFIG, a.washington, a.out / "cv", sets + [f"arch=\"{m}\""]))
    report = read_report(work)

    names = dict(METHODS)
    extra = [m for m, _ in EXTRA if m in methods]
    head = ("| Material | " + " | ".join(f"paper {names[m]} | matmap" for m in known)
            + "".join(f" | matmap {dict(EXTRA)[m]}" for m in extra) + " | Δ CA fusion |")
    lines = [head, "|---|" + "---:|---:|" * len(known) + "---:|" * len(extra) + "---:|"]
    rows = []
    for mat, paper in PAPER.items():
        cells = []
        for i, m in enumerate(known):
            ours = report.get((m, mat))
            cells.append(f"{paper[i]:.2f} | {cell(ours)}")
            rows.append([mat, m, paper[i]] + ([100 * ours[0], 100 * ours[1], ours[2]] if ours else [None] * 3))
        for m in extra:
            ours = report.get((m, mat))
            cells.append(cell(ours))
            rows.append([mat, m, None] + ([100 * ours[0], 100 * ours[1], ours[2]] if ours else [None] * 3))
        ca = report.get(("cafn", mat))
        delta = f"{100 * ca[0] - paper[3]:+.2f}" if ca else "–"
        lines.append(f"| {mat.capitalize()} | " + " | ".join(cells) + f" | {delta} |")
    overall = {m: report.get((m, "overall accuracy")) for m in known}
    lines.append("| Overall accuracy | " + " | ".join(f"– | {cell(overall[m])}" for m in known)
                 + "".join(f" | {cell(report.get((m, 'overall accuracy')))}" for m in extra) + " | – |")

    if all(overall[m] for m in known):
        acc = {m: overall[m][0] for m in known}
        single = max(acc["rgb_only"], acc["depth_only"])
        passed = acc["cafn"] > acc["late_fusion_scores"] > single
        best = sum(1 for mat in PAPER if report.get(("cafn", mat)) and all(
            report.get(("cafn", mat))[0] >= (report.get((m, mat)) or (0,))[0] for m in known))
        with_data = sum(1 for mat in PAPER if report.get(("cafn", mat)))
        ordering = (f"Ordering test (CA fusion > late fusion > the better single modality, overall accuracy): "
                    f"**{'passed' if passed else 'failed'}** (CA fusion {100 * acc['cafn']:.2f}, late fusion "
                    f"{100 * acc['late_fusion_scores']:.2f}, RGB only {100 * acc['rgb_only']:.2f}, depth only "
                    f"{100 * acc['depth_only']:.2f}); CA fusion is the best method in {best} of the "
                    f"{with_data} materials with test samples (the paper: all ten).")
    else:
        missing = [m for m in known if not overall[m]]
        ordering = f"Ordering test: not run ({', '.join(missing)} not cross-validated)."
    title = "# Table II: material classification accuracy (%) on the Washington RGB-D Object dataset"
    text = [title + (" — DRY RUN (one training step per fold: the accuracies mean nothing)" if a.dry_run else ""),
            "", "\n".join(lines), "", ordering, "",
            "matmap: configs/train/cafn-paper.toml with `arch` per column, recall per material, mean ± std over "
            "the folds; Δ = matmap's CA fusion − the paper's. Wood: Washington has no wooden category "
            "(docs/reproduce.md).", ""]
    if a.dry_run:
        text += plan_lines("Table II", commands, [(work, m) for m in methods])
    write_table(a, "table2", "\n".join(text),
                ["material", "method", "paper", "matmap_mean", "matmap_std", "folds"], rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
