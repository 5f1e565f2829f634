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
expected = ("x", "y", "z", "red", "green", "blue", "material", "instance", "class", "confidence")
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
