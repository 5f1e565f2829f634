#!/usr/bin/env python3
"""Opens a matmap map.ply with independent readers (plyfile; Open3D when installed) and checks the
properties docs/formats.md lists. Usage: scripts/check-map-ply.py MAP_DIR  (pip install plyfile [open3d])."""
import json
import sys
import urllib.parse
from pathlib import Path

import numpy as np
from plyfile import PlyData

d = Path(sys.argv[1])
ply = PlyData.read(str(d / "map.ply"))
v = ply["vertex"].data
names = v.dtype.names
expected = ("x", "y", "z", "red", "green", "blue", "material", "instance", "class", "confidence",
            "top1_material", "top1_probability", "top2_material", "top2_probability",
            "top3_material", "top3_probability")
assert names == expected, names
assert ply.text is False and ply.byte_order == "<", (ply.text, ply.byte_order)
comments = {c.split(":")[0]: c.split(":", 1)[1].strip() for c in ply.comments}
materials = comments["materials"].split(" ")[0].split(",")
# Class names are %XX-encoded where they hold `%`, `,` or a control character (docs/formats.md).
classes = [urllib.parse.unquote(c) for c in comments["classes"].split(",")]
assert materials[:3] == ["cardboard", "ceramic", "cloth"] and len(materials) == 11, materials
assert v["material"].max() <= 10 or 255 in set(v["material"].tolist())
assert v["class"].max() < len(classes), (v["class"].max(), classes)
assert ((v["confidence"] >= 0) & (v["confidence"] <= 1)).all(), "confidence outside [0, 1]"
top_m = np.stack([v[f"top{k}_material"] for k in (1, 2, 3)], 1)
top_p = np.stack([v[f"top{k}_probability"] for k in (1, 2, 3)], 1)
assert ((top_m <= 10) | (top_m == 255)).all(), "top material outside the taxonomy"
assert ((top_p >= 0) & (top_p <= 1)).all() and (top_p.sum(1) <= 1 + 1e-4).all(), "top probabilities"
assert (np.diff(top_p, axis=1) <= 1e-6).all(), "top materials not most probable first"
assert (top_p[top_m == 255] == 0).all(), "an empty slot with a probability"
objects = json.loads((d / "objects.json").read_text())
ids = set(v["instance"].tolist()) - {0}
assert ids <= {o["id"] for o in objects}, (ids, [o["id"] for o in objects])
for o in objects:
    n = int((v["instance"] == o["id"]).sum())
    assert n == o["points"], (o["id"], n, o["points"])
print(f"plyfile: {len(v)} points, {len(ids)} labelled objects, classes {classes}")
try:
    import open3d as o3d
except ImportError:
    print("open3d not installed: skipped")
else:
    pc = o3d.io.read_point_cloud(str(d / "map.ply"))
    assert len(pc.points) == len(v), (len(pc.points), len(v))
    assert np.allclose(np.asarray(pc.points), np.stack([v["x"], v["y"], v["z"]], 1), atol=1e-6)
    print(f"open3d: {len(pc.points)} points with colours: {pc.has_colors()}")
print("map.ply OK")
