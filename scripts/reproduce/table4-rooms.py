#!/usr/bin/env python3
"""The paper's Table IV for any list of rooms: per room and material, #objects, voxel IoU and AP,
and an average row, with the paper's five robot rooms beside ours.

    scripts/reproduce/table4-rooms.py OUT SEQUENCE... [--poses slam|groundtruth]
        [--detections NAME | --detector DIR --classifier DIR] [--ground-truth NAME] [--matmap BIN]

Each SEQUENCE is mapped once (`matmap map`) and scored (`matmap eval map --align poses --json`)
against its ground truth: by default the sequence folder itself (a synthetic sequence's exact
`ground_truth.ply`, or its label images), or `--ground-truth NAME`, a labelled PLY in map.ply's
layout inside each sequence folder (how a recorded room brings its annotation). A room without
ground truth is mapped and reported by its object count only, and the table says what is missing.

Columns per room, as the paper's: #Objects (ground-truth objects of the material), IoU (voxel IoU,
5 cm) and mAP (the material's AP of the 3D object boxes at 3D IoU 0.25; the paper does not state
its threshold). Average row: total objects, the mean IoU and mean AP over the materials present.
Writes OUT/table4.md and OUT/table4.csv and prints the Markdown. With --dry-run [--frames 30]
the rooms are mapped on their first frames only, into OUT/dry-run, and OUT/table4-dry-run.md
ends with the full protocol's commands and expected time.
"""

import json
import sys

from common import Stages, ground_truth, parser, score, sequence_tag, write_table
MATERIALS = ["cardboard", "ceramic", "cloth", "glass", "metal", "paper", "plastic", "rubber", "sponge",
             "wood", "other"]
# The paper's Table IV (real robot rooms): material -> room -> (#objects, IoU, mAP); and averages.
PAPER_ROOMS = ["Kitchen", "Office Room 1", "Office Room 2", "Laboratory Room", "Conference Room"]
PAPER_AVERAGE = {"Kitchen": (22, 0.801, 0.642), "Office Room 1": (24, 0.778, 0.650),
                 "Office Room 2": (15, 0.811, 0.652), "Laboratory Room": (26, 0.791, 0.638),
                 "Conference Room": (25, 0.799, 0.675)}




def main():
    ap = parser(__doc__, "detections.jsonl")
    a = ap.parse_args()
    if (a.detector is None) != (a.classifier is None):
        sys.exit("table4-rooms: --detector and --classifier go together")
    a.out.mkdir(parents=True, exist_ok=True)
    base = a.out / "dry-run" if a.dry_run else a.out
    stages = Stages(a)

    rooms = []
    for seq in a.sequences:
        tag = sequence_tag(seq)
        room = {"name": tag, "scores": None, "missing": None, "objects_mapped": None}
        map_dir = base / tag / "map"
        cmd = [a.matmap, "map", "--sequence", seq, "--poses", a.poses, "--out", map_dir, "--json"]
        if a.detector:
            cmd += ["--detector", a.detector, "--classifier", a.classifier]
        else:
            dets = seq / a.detections
            if not dets.is_file():
                sys.exit(f"table4-rooms: {dets}: no such detections file (pass --detections or --detector)")
            cmd += ["--detections", dets]
        (base / tag).mkdir(parents=True, exist_ok=True)
        p = stages.run(seq, cmd, base / tag / "map.log")
        if p.returncode != 0:
            sys.exit(f"table4-rooms: mapping {seq} failed; see {base / tag / 'map.log'}")
        room["objects_mapped"] = json.loads(p.stdout)["objects"]
        gt, has_gt = ground_truth(seq, a.ground_truth)
        if not has_gt:
            room["missing"] = f"no ground truth ({gt if a.ground_truth else seq / 'ground_truth.ply'})"
        else:
            room["scores"] = score(a.matmap, map_dir, gt, base / tag / "eval.log", "table4-rooms")
        rooms.append(room)

    scored = [r for r in rooms if r["scores"]]
    present = [m for m in MATERIALS if any(
        s["gt_objects"] > 0 or s["gt_voxels"] > 0 for r in scored for s in r["scores"]["per_material"]
        if s["material"] == m)]
    f = lambda v: "–" if v is None else f"{v:.3f}"
    header = "| Material | " + " | ".join(f"{r['name']} #Objects | IoU | mAP" for r in scored) + " |"
    lines = [header, "|---|" + "---:|---:|---:|" * len(scored)]
    rows_csv = []
    averages = []
    for m in present:
        cells = []
        for r in scored:
            s = next((x for x in r["scores"]["per_material"] if x["material"] == m), None)
            if s is None or s["gt_voxels"] == 0:
                cells.append("– | – | –")
                continue
            cells.append(f"{s['gt_objects']} | {s['iou']:.3f} | {f(s['ap25'])}")
            rows_csv.append([r["name"], m, s["gt_objects"], s["iou"], s["ap25"]])
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    cells = []
    for r in scored:
        mats = [x for x in r["scores"]["per_material"] if x["gt_voxels"] > 0]
        total = sum(x["gt_objects"] for x in mats)
        iou = sum(x["iou"] for x in mats) / max(len(mats), 1)
        aps = [x["ap25"] for x in mats if x["ap25"] is not None]
        ap = sum(aps) / len(aps) if aps else None
        averages.append((total, iou, ap))
        cells.append(f"{total} (total) | **{iou:.3f}** | **{f(ap)}**")
        rows_csv.append([r["name"], "average", total, iou, ap])
    lines.append("| Average | " + " | ".join(cells) + " |")
    table = "\n".join(lines)

    paper = "| Paper's room | #Objects | IoU | mAP |\n|---|---:|---:|---:|\n" + "\n".join(
        f"| {n} | {o} | {i:.3f} | {m:.3f} |" for n, (o, i, m) in PAPER_AVERAGE.items())
    paper_iou = sum(v[1] for v in PAPER_AVERAGE.values()) / len(PAPER_AVERAGE)
    paper_map = sum(v[2] for v in PAPER_AVERAGE.values()) / len(PAPER_AVERAGE)
    out = [f"# Table IV layout: {len(scored)} rooms scored, poses `{a.poses}`, detections "
           f"{'`' + str(a.detector) + '` + `' + str(a.classifier) + '`' if a.detector else '`' + a.detections + '`'}",
           "", table, ""]
    if averages:
        our_iou = sum(x[1] for x in averages) / len(averages)
        aps = [x[2] for x in averages if x[2] is not None]
        our_map = sum(aps) / len(aps) if aps else None
        out += [f"Mean over our rooms: IoU {our_iou:.3f}, mAP {f(our_map)}; over the paper's five robot rooms: "
                f"IoU {paper_iou:.3f}, mAP {paper_map:.3f} (difference {our_iou - paper_iou:+.3f} IoU"
                + (f", {our_map - paper_map:+.3f} mAP" if our_map is not None else "")
                + "). The rooms differ, so the comparison is of levels, not of rooms.", ""]
    out += ["The paper's Table IV, average rows (real robot rooms, its own annotation):", "", paper, ""]
    for r in rooms:
        if r["missing"]:
            out.append(f"- {r['name']}: {r['objects_mapped']} objects mapped; not scored: {r['missing']}.")
    if a.dry_run:
        out[0] += f" — DRY RUN (the first {a.frames} frames of each room)"
        out += [""] + stages.plan("Table IV", a.sequences)
    text = "\n".join(out).rstrip() + "\n"
    write_table(a, "table4", text, ["room", "material", "objects", "iou", "ap25"], rows_csv)
    return 0 if scored else 1


if __name__ == "__main__":
    sys.exit(main())
