#!/usr/bin/env python3
"""PyTorch oracle for matmap's ResNet backbones (an oracle only, never a runtime dependency).

Builds torchvision ResNets whose every parameter and BatchNorm running statistic is a
deterministic function of its state-dict key (the counter-based generator below, which
crates/model/tests/common/parity.rs reproduces bit for bit), runs them in eval mode on a fixed
input and writes, per model, into OUT/<name>/:

  weights.safetensors, weights.pth   torchvision state dict (the .pth via torch.save)
  outputs.safetensors                 input, logits and the five stage features f1..f5
                                      (f1 = stem after ReLU, f2..f5 = layer1..layer4)
  manifest.json                       depth, dilation, input size

Models: ResNet-18 and ResNet-101, plain and (ResNet-101 only: torchvision refuses dilation in
BasicBlock) with replace_stride_with_dilation=[False, True, True], the paper's dilated backbone.

With --check it then runs `cargo run -p matmap-model --example parity_check -- OUT`, which loads
both weight files into matmap's ResNet and asserts relative error < 1e-4 on every output.
With --fixture it also rewrites the committed fixtures in crates/model/tests/fixtures/:
resnet18_parity_64.safetensors (ResNet-18 outputs; the Rust test regenerates the weights with
the same generator instead of committing 45 MB) and resnet18_width16th.pth (a ResNet-18 state
dict at 1/16 width, to test reading torch.save files).

    python3 -m venv .venv && .venv/bin/pip install torch torchvision safetensors numpy
    .venv/bin/python scripts/parity_resnet.py --out .cache/parity --check
"""

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import torch
import torchvision
from safetensors.torch import save_file

MASK = np.uint64(0xFFFFFFFFFFFFFFFF)
GOLDEN = np.uint64(0x9E3779B97F4A7C15)


def fnv1a64(text: str) -> int:
    h = 0xCBF29CE484222325
    for b in text.encode():
        h ^= b
        h = (h * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def uniform01(key: str, n: int) -> np.ndarray:
    """splitmix64 over counters seed + (i+1)*golden; the top 24 bits / 2^24 (exact in f32/f64)."""
    with np.errstate(over="ignore"):
        seed = np.uint64(fnv1a64(key))
        z = seed + (np.arange(1, n + 1, dtype=np.uint64) * GOLDEN)
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        z = z ^ (z >> np.uint64(31))
    return (z >> np.uint64(40)).astype(np.float64) / float(1 << 24)


def value_range(key: str, shape) -> tuple:
    """[lo, hi) of the uniform draw for a state-dict key: He-uniform convs, BatchNorm with
    non-trivial affine parameters and running statistics, small fc."""
    leaf = key.rsplit(".", 1)[-1]
    is_bn = ".bn" in "." + key or ".downsample.1." in key
    if is_bn:
        return {"weight": (0.5, 1.5), "bias": (-0.2, 0.2), "running_mean": (-0.2, 0.2),
                "running_var": (0.5, 1.5)}[leaf]
    if key.startswith("fc."):
        bound = (1.0 / shape[1]) ** 0.5 if leaf == "weight" else 0.1
        return (-bound, bound)
    fan_in = int(np.prod(shape[1:]))
    bound = (6.0 / fan_in) ** 0.5
    return (-bound, bound)


def draw(key: str, shape) -> np.ndarray:
    lo, hi = value_range(key, shape)
    n = int(np.prod(shape))
    return (lo + (hi - lo) * uniform01(key, n)).astype(np.float32).reshape(shape)


def make_input(size: int) -> torch.Tensor:
    shape = (1, 3, size, size)
    u = uniform01("input", int(np.prod(shape)))
    return torch.from_numpy((2.0 * u - 1.0).astype(np.float32).reshape(shape))


def stage_outputs(model, x):
    f1 = model.relu(model.bn1(model.conv1(x)))
    f2 = model.layer1(model.maxpool(f1))
    f3 = model.layer2(f2)
    f4 = model.layer3(f3)
    f5 = model.layer4(f4)
    logits = model.fc(torch.flatten(model.avgpool(f5), 1))
    return {"f1": f1, "f2": f2, "f3": f3, "f4": f4, "f5": f5, "logits": logits}


def build(depth: int, dilated: bool):
    ctor = {18: torchvision.models.resnet18, 50: torchvision.models.resnet50,
            101: torchvision.models.resnet101}[depth]
    kwargs = {"replace_stride_with_dilation": [False, True, True]} if dilated else {}
    model = ctor(weights=None, **kwargs)
    state = {}
    for key, tensor in model.state_dict().items():
        if key.endswith("num_batches_tracked"):
            state[key] = tensor
        else:
            state[key] = torch.from_numpy(draw(key, tuple(tensor.shape)))
    model.load_state_dict(state, strict=True)
    return model.eval(), state


def write_model(out: Path, depth: int, dilated: bool, size: int):
    name = f"resnet{depth}" + ("_dilated" if dilated else "")
    folder = out / name
    folder.mkdir(parents=True, exist_ok=True)
    model, state = build(depth, dilated)
    x = make_input(size)
    with torch.no_grad():
        outputs = stage_outputs(model, x)
    tensors = {"input": x.contiguous()}
    tensors.update({k: v.contiguous() for k, v in outputs.items()})
    save_file(tensors, str(folder / "outputs.safetensors"))
    save_file({k: v.contiguous() for k, v in state.items()}, str(folder / "weights.safetensors"))
    torch.save(state, str(folder / "weights.pth"))
    params = sum(p.numel() for n, p in model.named_parameters() if not n.startswith("fc."))
    manifest = {"depth": depth, "dilated": dilated, "size": size, "params_without_fc": params,
                "torch": torch.__version__, "torchvision": torchvision.__version__}
    (folder / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")
    print(f"{name}: {params} parameters without fc, logits[0,:3] = {outputs['logits'][0, :3].tolist()}")
    return folder, tensors


def write_small_pth(path: Path, divisor: int = 16):
    """A torchvision-named ResNet-18 state dict with every channel width divided by `divisor`
    (generator values as above), saved with torch.save: the Rust test reads it to check the
    .pth path without shipping 45 MB of weights."""
    state = {}
    for key, tensor in torchvision.models.resnet18(weights=None).state_dict().items():
        shape = list(tensor.shape)
        if key.endswith("num_batches_tracked"):
            state[key] = tensor
            continue
        if key == "fc.weight":
            shape[1] //= divisor
        elif len(shape) == 4:
            shape[0] //= divisor
            if key != "conv1.weight":
                shape[1] //= divisor
        elif key != "fc.bias":
            shape[0] //= divisor
        state[key] = torch.from_numpy(draw(key, tuple(shape)))
    torch.save(state, str(path))
    print(f"wrote {path}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=".cache/parity", type=Path)
    ap.add_argument("--size", default=64, type=int)
    ap.add_argument("--check", action="store_true", help="run the Rust parity check on the files")
    ap.add_argument("--fixture", action="store_true", help="rewrite the committed ResNet-18 outputs")
    args = ap.parse_args()
    torch.set_num_threads(max(1, os.cpu_count() or 1))

    root = Path(__file__).resolve().parent.parent
    for depth, dilated in [(18, False), (101, False), (101, True)]:
        folder, tensors = write_model(args.out, depth, dilated, args.size)
        if args.fixture and depth == 18 and not dilated:
            fixture = root / "crates/model/tests/fixtures/resnet18_parity_64.safetensors"
            fixture.parent.mkdir(parents=True, exist_ok=True)
            save_file({k: v for k, v in tensors.items() if k != "input"}, str(fixture))
            print(f"wrote {fixture}")
            write_small_pth(fixture.parent / "resnet18_width16th.pth")
    if args.check:
        cmd = ["cargo", "run", "-p", "matmap-model", "--example", "parity_check", "--",
               str(args.out.resolve())]
        print("+", " ".join(cmd), flush=True)
        sys.exit(subprocess.call(cmd, cwd=root))


if __name__ == "__main__":
    main()
