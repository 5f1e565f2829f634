#!/usr/bin/env python3
"""PyTorch CPU reference for scripts/bench-models.sh: torchvision ResNets (and a two-branch
ResNet-101 + 5 gates stand-in for the CAFN: same backbone cost, gates are <1% of FLOPs)
forward and forward+backward images/s. One JSON line per model, same keys as bench_models.

Fair against burn flex: the same thread count (RAYON_NUM_THREADS, else all CPUs; torch's own default
is the number of *physical* cores, which is 1 on a 2-vCPU VM), inference in eval() under no_grad
(burn: a non-autodiff device, BatchNorm on running statistics), training step = forward + backward
of the same loss with fresh gradients each step (burn's backward() returns new gradients; torch
would otherwise accumulate into .grad), no optimiser step on either side.
  bench_models_torch.py [size=224] [batch=2] [iters=3] [--mode both|fwd|train] [MODEL...]
MODEL: resnet18 resnet50 resnet101 cafn101; --mode times one pass only (for perf record)."""
import json, os, sys, time
import torch, torchvision

threads = int(os.environ.get("RAYON_NUM_THREADS") or os.cpu_count())
torch.set_num_threads(threads)
torch.set_num_interop_threads(1)

argv = sys.argv[1:]
mode = "both"
if "--mode" in argv:
    i = argv.index("--mode")
    mode = argv[i + 1]
    del argv[i:i + 2]
assert mode in ("both", "fwd", "train"), f"--mode must be both, fwd or train, got {mode}"
size = int(argv[0]) if len(argv) > 0 else 224
batch = int(argv[1]) if len(argv) > 1 else 2
iters = int(argv[2]) if len(argv) > 2 else 3
models = argv[3:] or ["resnet18", "resnet50", "resnet101", "cafn101"]

def bench(name, make, inputs):
    model = make()
    def fwd():
        with torch.no_grad():
            model.eval(); model(*inputs)
    def train():
        model.train(); model.zero_grad(set_to_none=True); out = model(*inputs); (out ** 2).mean().backward()
    res = {}
    for key, fn in (("forward", fwd), ("train", train)):
        if (key == "forward" and mode == "train") or (key == "train" and mode == "fwd"):
            res[f"{key}_img_s"] = res[f"{key}_best_img_s"] = None
            continue
        fn()
        times = []
        for _ in range(iters):
            t = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t)
        # mean and fastest step, as bench_models reports them
        res[f"{key}_img_s"] = round(batch / (sum(times) / len(times)), 3)
        res[f"{key}_best_img_s"] = round(batch / min(times), 3)
    print(json.dumps({"impl": f"torch-{torch.__version__}", "model": name, "size": size, "batch": batch, "threads": torch.get_num_threads(), **res}), flush=True)

class TwoBranch(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.rgb = torchvision.models.resnet101(replace_stride_with_dilation=[False, True, True])
        self.depth = torchvision.models.resnet101(replace_stride_with_dilation=[False, True, True])
        self.depth.conv1 = torch.nn.Conv2d(1, 64, 7, 2, 3, bias=False)
        self.rgb.fc = torch.nn.Identity(); self.depth.fc = torch.nn.Identity()
        self.head = torch.nn.Linear(2048, 10)
    def forward(self, r, d):
        return self.head(self.rgb(r) * self.depth(d))

x = torch.randn(batch, 3, size, size)
for name in models:
    if name == "cafn101":
        bench("cafn101", TwoBranch, (x, torch.randn(batch, 1, size, size)))
    else:
        bench(name, getattr(torchvision.models, name), (x,))
