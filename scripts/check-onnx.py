#!/usr/bin/env python3
"""Checks an ONNX file written by `matmap export` with Python onnxruntime (and the onnx checker
when the `onnx` package is installed).

Usage: scripts/check-onnx.py MODEL.onnx EXPORT.json [--tolerance 1e-4]

EXPORT.json is the output of `matmap export --json` for MODEL.onnx: it holds the graph's input
shapes and Burn's logits (`reference_logits`) on the check inputs
rgb[i] = (i*7919 mod 1000)/500 - 1 and depth[i] = (i*104729 mod 997)/997 (row-major flat index).
The batch axis of the graph is symbolic; the script feeds the export's batch. It rebuilds those inputs, runs the model with onnxruntime's CPU provider and fails when
any logit differs from Burn's by more than the tolerance. A detector export (architecture
`yolov5`) has one image input (the rgb pattern) and three outputs, compared flattened and
concatenated in output order. Test oracle only (pip install
onnxruntime onnx); matmap never runs Python.
"""
import argparse
import json
import sys

import numpy as np

try:
    import onnxruntime as ort
except ImportError:
    sys.exit("check-onnx: the `onnxruntime` Python package is missing: pip install onnxruntime")


def pattern(shape, mul, mod, scale, offset):
    n = int(np.prod(shape))
    i = np.arange(n, dtype=np.int64)
    return (((i * mul) % mod).astype(np.float32) / np.float32(scale) - np.float32(offset)).reshape(shape)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("model")
    ap.add_argument("export_json")
    ap.add_argument("--tolerance", type=float, default=1e-4)
    args = ap.parse_args()
    with open(args.export_json) as f:
        doc = json.load(f)
    export = doc.get("export", doc)
    try:
        import onnx

        onnx.checker.check_model(onnx.load(args.model))
        print("check-onnx: onnx.checker OK")
    except ImportError:
        print("check-onnx: onnx package not installed, checker skipped")
    sess = ort.InferenceSession(args.model, providers=["CPUExecutionProvider"])
    feeds = {}
    names = [inp.name for inp in sess.get_inputs()]
    if names not in (["rgb", "depth"], ["rgb"], ["depth"], ["images"]):
        sys.exit(f"check-onnx: graph inputs {names}, expected rgb/depth or images")
    for inp in sess.get_inputs():
        # The batch axis is symbolic (`batch`): feed the batch Burn's reference was made with.
        shape = [d if isinstance(d, int) else int(export["batch"]) for d in inp.shape]
        if inp.name == "depth":
            feeds[inp.name] = pattern(shape, 104729, 997, 997.0, 0.0)
        else:
            feeds[inp.name] = pattern(shape, 7919, 1000, 500.0, 1.0)
    # All outputs flattened in order: the classifier's logits, or a detector's three head maps.
    got = np.concatenate([o.astype(np.float32).ravel() for o in sess.run(None, feeds)])
    ref = np.asarray(export["reference_logits"], dtype=np.float32)
    if got.shape != ref.shape:
        print(f"check-onnx: FAIL {got.size} logits from onnxruntime, {ref.size} from Burn", file=sys.stderr)
        return 1
    diff = float(np.max(np.abs(got - ref)))
    print(f"check-onnx: onnxruntime {ort.__version__} vs Burn: max abs diff {diff:.3e} over {ref.size} logits")
    if not diff <= args.tolerance:
        print(f"check-onnx: FAIL max abs diff above {args.tolerance}", file=sys.stderr)
        return 1
    print("check-onnx: OK")
    return 0


if __name__ == "__main__":
    sys.exit(main())
