#!/usr/bin/env python3
"""The paper's Table III (3D clustering on TUM RGB-D sequences) for any sequences: #Objects,
#Detections, IoU and mAP per sequence, with the paper's figures beside ours where the sequence is
one the paper reports (fr2_desk, fr3_sitting_xyz).

    scripts/reproduce/table3-tum.py OUT SEQUENCE... --detector DIR --classifier DIR
        [--poses slam|groundtruth] [--ground-truth NAME] [--matmap BIN]
    scripts/reproduce/table3-tum.py OUT SEQUENCE... --detections NAME [...]
    scripts/reproduce/table3-tum.py OUT SEQUENCE... ... --dry-run [--frames 30]

Per sequence: `matmap detect` over every frame (with checkpoints; or the sequence's own
detections file), `matmap map` on those detections, and, when the sequence has ground truth (a
synthetic sequence's exact geometry, or `--ground-truth NAME`, a labelled PLY in map.ply's layout
inside the sequence folder), `matmap eval map --align poses --json`.

#Detections is the number of 2D detections over the sequence (the paper's count); #Objects the
ground-truth objects; IoU the mean voxel IoU over materials (5 cm; matmap scores voxels by
material, the paper's Table III by object class: the two agree when each class has one
material); mAP the class mAP of the 3D object boxes at 3D IoU 0.25. Without ground truth the row
gives #Detections and the mapped objects and says what is missing. Writes OUT/table3.md and
OUT/table3.csv and prints the Markdown. With --dry-run the same runs go to OUT/dry-run on the
first --frames frames of each sequence (the scores then cover only that start), and the table
(OUT/table3-dry-run.md) ends with the full protocol's commands and expected time.
"""

import json
import sys
from pathlib import Path

from common import Stages, ground_truth, parser, score, sequence_tag, write_table
# The paper's Table III: sequence -> (#objects, #detections, IoU, mAP), ours and its baseline's.
PAPER = {
    "fr2_desk": {"objects": 10, "ours": (598, 0.776, 0.734), "baseline": (581, 0.567, 0.671)},
    "fr3_sitting_xyz": {"objects": 5, "ours": (367, 0.765, 0.718), "baseline": (356, 0.615, 0.652)},
}


def paper_key(seq: Path):
    name = seq.resolve().name.lower()
    for key in PAPER:
        if key in name.replace("freiburg2", "fr2").replace("freiburg3", "fr3"):
            return key
    return None




def main():
    ap = parser(__doc__, None)
    a = ap.parse_args()
    if bool(a.detections) == bool(a.detector and a.classifier):
        sys.exit("table3-tum: pass either --detections NAME or --detector DIR --classifier DIR")
    a.out.mkdir(parents=True, exist_ok=True)
    base = a.out / "dry-run" if a.dry_run else a.out
    stages = Stages(a)

    rows = []
    for seq in a.sequences:
        tag = sequence_tag(seq)
        work = base / tag
        work.mkdir(parents=True, exist_ok=True)
        if a.detections:
            dets = seq / a.detections
        else:
            dets = work / "detections.jsonl"
            p = stages.run(seq, [a.matmap, "detect", "--sequence", seq, "--detector", a.detector, "--classifier",
                                 a.classifier, "--out", dets], work / "detect.log")
            if p.returncode != 0:
                sys.exit(f"table3-tum: detection on {seq} failed; see {work / 'detect.log'}")
        if not dets.is_file():
            sys.exit(f"table3-tum: {dets}: no such detections file")
        frames = [l for l in dets.read_text().splitlines() if l.strip()]
        if a.dry_run:
            frames = frames[:a.frames]  # one line per frame, in order: those the dry run mapped
        n_dets = sum(len(json.loads(l)["detections"]) for l in frames)
        map_dir = work / "map"
        p = stages.run(seq, [a.matmap, "map", "--sequence", seq, "--poses", a.poses, "--detections", dets, "--out",
                             map_dir, "--json"], work / "map.log")
        row = {"sequence": tag, "paper": paper_key(seq), "detections": n_dets, "mapped": None, "scores": None,
               "missing": None}
        if p.returncode != 0:
            row["missing"] = f"mapping failed ({work / 'map.log'})"
            rows.append(row)
            continue
        row["mapped"] = json.loads(p.stdout)["objects"]
        gt, has_gt = ground_truth(seq, a.ground_truth)
        if not has_gt:
            row["missing"] = ("no ground truth: IoU and mAP need a labelled cloud (--ground-truth NAME, "
                              "map.ply's layout) in " + str(seq))
        else:
            row["scores"] = score(a.matmap, map_dir, gt, work / "eval.log", "table3-tum")
        rows.append(row)

    f = lambda v: "–" if v is None else f"{v:.3f}"
    lines = ["| sequence | #Objects | #Detections | IoU | mAP | paper #Objects | paper #Detections | paper IoU | paper mAP "
             "| paper baseline IoU | paper baseline mAP |", "|---|" + "---:|" * 10]
    csv_rows = []
    for r in rows:
        s = r["scores"]
        objects = s["gt_objects"] if s else None
        iou = s["mean_iou"] if s else None
        map25 = s["map25_class"] if s else None
        pk = PAPER.get(r["paper"])
        paper_cells = (f"{pk['objects']} | {pk['ours'][0]} | {pk['ours'][1]:.3f} | {pk['ours'][2]:.3f} | "
                       f"{pk['baseline'][1]:.3f} | {pk['baseline'][2]:.3f}") if pk else "– | – | – | – | – | –"
        lines.append(f"| {r['sequence']} | {objects if objects is not None else '–'} | {r['detections']} | {f(iou)} | "
                     f"{f(map25)} | {paper_cells} |")
        csv_rows.append([r["sequence"], objects, r["detections"], iou, map25, r["mapped"]])
    out = [f"# Table III layout: poses `{a.poses}`, detections "
           + (f"`{a.detections}`" if a.detections else f"`{a.detector}` + `{a.classifier}`"), "", "\n".join(lines), ""]
    for r in rows:
        if r["missing"]:
            out.append(f"- {r['sequence']}: {r['detections']} detections, {r['mapped']} objects mapped; "
                       f"not scored: {r['missing']}.")
    if a.dry_run:
        out[0] += f" — DRY RUN (the first {a.frames} frames of each sequence)"
        out += [""] + stages.plan("Table III", a.sequences)
    text = "\n".join(out).rstrip() + "\n"
    write_table(a, "table3", text, ["sequence", "objects", "detections", "iou", "map25_class", "objects_mapped"],
                csv_rows)
    return 0 if any(r["scores"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
