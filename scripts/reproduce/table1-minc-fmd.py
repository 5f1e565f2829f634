#!/usr/bin/env python3
"""The paper's Table I: RGB-only material classification on MINC-2500 and FMD, the CAFN's RGB
branch (ResNet-101 at 224x224, the paper's training setting) as the paper's "Ours".

    scripts/reproduce/table1-minc-fmd.sh MINC_ROOT FMD_ROOT --out OUT [--init RESNET101.pth]
        [--dry-run] [--backend flex|wgpu|cuda] [--matmap BIN]

MINC_ROOT is the unpacked minc-2500/ folder (categories.txt, images/<category>/, labels/ with
train1..5.txt, validate1..5.txt, test1..5.txt): its own five splits are the five folds. FMD_ROOT
holds image/<class>/ (and mask/<class>/): five-fold cross-validation stratified by class over its
100 images per class. Only the materials of the paper's Table I are kept (configs/materials/
minc.toml and fmd.toml): ceramic, cloth, glass, metal, paper, plastic, wood (FMD has no ceramic).

Writes OUT/table1.md and OUT/table1.csv: per material the paper's GoogLeNet, VGG and Ours, our
accuracy (recall, mean ± std over the folds) and our difference to the paper's Ours. With
--dry-run everything runs under OUT/dry-run on two images per class and one optimiser step per
fold (the accuracies are then meaningless), and the full protocol's commands are printed with
their expected time per fold. docs/reproduce.md has the details.
"""

import sys
from pathlib import Path

from common import ROOT, classifier_parser, cv_command, plan_lines, read_report, run_cv, write_table

CONFIG = ROOT / "configs" / "train" / "table1-rgb.toml"
MATERIALS = ["ceramic", "cloth", "glass", "metal", "paper", "plastic", "wood"]
# The paper's Table I (%): material -> (GoogLeNet, VGG, Ours) on MINC-2500, then on FMD.
PAPER = {
    "minc": {"ceramic": (89.49, 88.7, 87.1), "cloth": (81.39, 79.85, 82.6), "glass": (84.97, 84.76, 86.3),
             "metal": (86.51, 84.76, 87.23), "paper": (92.87, 90.15, 74.26), "plastic": (71.04, 61.39, 77.82),
             "wood": (92.52, 86.47, 86.38)},
    "fmd": {"cloth": (71.07, 68, 84.35), "glass": (94.03, 96.54, 89.2), "metal": (86.3, 92.28, 88.4),
            "paper": (90.57, 82.69, 77.3), "plastic": (87.25, 87.01, 89.46), "wood": (86.87, 85.35, 88.52)},
}
DATASETS = [("minc", "MINC-2500"), ("fmd", "FMD")]


def main():
    ap = classifier_parser(__doc__)
    ap.add_argument("minc", type=Path, help="MINC-2500 root (minc-2500/)")
    ap.add_argument("fmd", type=Path, help="FMD root (holding image/)")
    a = ap.parse_args()
    work = a.out / ("dry-run" if a.dry_run else "cv")
    roots = {"minc": a.minc, "fmd": a.fmd}
    commands, outs = [], []
    for key, _ in DATASETS:
        out = work / key
        cmd = cv_command(a, CONFIG, roots[key], out, [f"data.format=\"{key}\""])
        run_cv(a, cmd, "table1-minc-fmd")
        full = cv_command(a, CONFIG, roots[key], a.out / "cv" / key, [f"data.format=\"{key}\""])
        commands.append(full)
        outs.append((out, "rgb_only"))

    reports = {key: read_report(work / key) for key, _ in DATASETS}
    head = "| Material | " + " | ".join(
        f"{name} GoogLeNet | VGG | paper Ours | matmap | Δ" for _, name in DATASETS) + " |"
    lines = [head, "|---|" + "---:|---:|---:|---:|---:|" * len(DATASETS)]
    rows = []
    for m in MATERIALS:
        cells = []
        for key, _ in DATASETS:
            paper = PAPER[key].get(m)
            ours = reports[key].get(("rgb_only", m))
            p = [f"{v:.2f}" for v in paper] if paper else ["N/A"] * 3
            o = "N/A" if ours is None else (f"{100 * ours[0]:.2f} ± {100 * ours[1]:.2f}" if ours[2] > 1
                                             else f"{100 * ours[0]:.2f}")
            d = f"{100 * ours[0] - paper[2]:+.2f}" if (paper and ours) else "–"
            cells.append(" | ".join(p + [o, d]))
            rows.append([key, m] + (list(paper) if paper else [None] * 3)
                        + ([100 * ours[0], 100 * ours[1], ours[2]] if ours else [None] * 3))
        lines.append(f"| {m.capitalize()} | " + " | ".join(cells) + " |")
    overall = []
    for key, name in DATASETS:
        o = reports[key].get(("rgb_only", "overall accuracy"))
        if o:
            overall.append(f"{name}: {100 * o[0]:.2f} % over {o[2]} folds")
    title = "# Table I: material classification accuracy (%) on the RGB datasets"
    text = [title + (" — DRY RUN (one training step per fold: the accuracies mean nothing)" if a.dry_run else ""),
            "", "\n".join(lines), "",
            "matmap: the CAFN's RGB branch (configs/train/table1-rgb.toml), recall per material, mean ± std "
            "over folds; Δ = matmap − the paper's Ours. Overall accuracy: " + "; ".join(overall) + ".", ""]
    if a.dry_run:
        text += plan_lines("Table I", commands, outs)
    write_table(a, "table1", "\n".join(text), ["dataset", "material", "paper_googlenet", "paper_vgg", "paper_ours",
                                               "matmap_mean", "matmap_std", "folds"], rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
