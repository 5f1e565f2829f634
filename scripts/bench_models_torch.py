#!/usr/bin/env python3
"""PyTorch CPU reference for scripts/bench-models.sh: torchvision ResNets (and a two-branch
ResNet-101 + 5 gates stand-in for the CAFN: same backbone cost, gates are <1% of FLOPs)
forward and forward+backward images/s. One JSON line per model, same keys as bench_models."""
import json, sys, time
import torch, torchvision

size = int(sys.argv[1]) if len(sys.argv) > 1 else 224
batch = int(sys.argv[2]) if len(sys.argv) > 2 else 2
iters = int(sys.argv[3]) if len(sys.argv) > 3 else 3

def bench(name, make, inputs):
    model = make()
    def fwd():
        with torch.no_grad():
            model.eval(); model(*inputs)
    def train():
        model.train(); out = model(*inputs); (out ** 2).mean().backward()
    res = {}
    for key, fn in (("forward_img_s", fwd), ("train_img_s", train)):
        fn()
        t = time.perf_counter()
        for _ in range(iters):
            fn()
        res[key] = round(batch / ((time.perf_counter() - t) / iters), 3)
    print(json.dumps({"impl": f"torch-{torch.__version__}", "model": name, "size": size, "batch": batch, **res}), flush=True)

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
for depth in (18, 50, 101):
    bench(f"resnet{depth}", getattr(torchvision.models, f"resnet{depth}"), (x,))
bench("cafn101 (two dilated resnet101 branches)", TwoBranch, (x, torch.randn(batch, 1, size, size)))
