#!/usr/bin/env python3
"""The PyTorch peer of crates/train/examples/bench_step.rs: the same CAFN (paper §III-B: two
ResNet backbones, last two stages dilated, five complementarity-aware fusion gates, cross-modal
residuals, level-wise heads), written here independently of matmap, timed the same way.

  bench_step_torch.py --model cafn-tiny|cafn18|cafn101 --mode train|infer [--batch 8] [--iters 5]
                      [--profile]

train: forward, CE + 0.5·Σ CE(aux), backward, one Adam step (weight decay 5e-4). infer:
eval() under torch.inference_mode(). Threads: RAYON_NUM_THREADS (as matmap), else all CPUs.
One warm-up step, then `iters` timed steps; one JSON line with the median images/s.
--profile: the timed steps under torch.profiler, then its table of operators by self CPU time
(forward and backward operators alike) on stderr.
A benchmark peer only: PyTorch is never a dependency of matmap."""
import argparse
import json
import os
import statistics
import sys
import time

import torch
import torch.nn as nn
import torch.nn.functional as F

MODELS = {  # name: (block, layers, base width, crop size)
    "cafn-tiny": ("basic", [2, 2, 2, 2], 16, 64),
    "cafn18": ("basic", [2, 2, 2, 2], 64, 224),
    "cafn101": ("bottleneck", [3, 4, 23, 3], 64, 224),
}


def conv_bn(cin, cout, k, stride=1, dilation=1):
    pad = dilation * (k // 2)
    return nn.Sequential(nn.Conv2d(cin, cout, k, stride, pad, dilation, bias=False), nn.BatchNorm2d(cout))


class Basic(nn.Module):
    expansion = 1

    def __init__(self, cin, planes, stride, dilation):
        super().__init__()
        self.a = conv_bn(cin, planes, 3, stride, dilation)
        self.b = conv_bn(planes, planes, 3, 1, dilation)
        self.down = conv_bn(cin, planes, 1, stride) if stride != 1 or cin != planes else None

    def forward(self, x):
        y = self.b(F.relu(self.a(x)))
        return F.relu(y + (self.down(x) if self.down is not None else x))


class Bottleneck(nn.Module):
    expansion = 4

    def __init__(self, cin, planes, stride, dilation):
        super().__init__()
        out = planes * 4
        self.a = conv_bn(cin, planes, 1)
        self.b = conv_bn(planes, planes, 3, stride, dilation)
        self.c = conv_bn(planes, out, 1)
        self.down = conv_bn(cin, out, 1, stride) if stride != 1 or cin != out else None

    def forward(self, x):
        y = self.c(F.relu(self.b(F.relu(self.a(x)))))
        return F.relu(y + (self.down(x) if self.down is not None else x))


class Backbone(nn.Module):
    """ResNet whose stages 4 and 5 keep stride 8 (dilation 2 and 4); returns F1..F5."""

    def __init__(self, block, layers, width, cin):
        super().__init__()
        block = Basic if block == "basic" else Bottleneck
        self.stem = conv_bn(cin, width, 7, 2)
        c = width
        self.stages = nn.ModuleList()
        for i, (n, stride, dilation) in enumerate(zip(layers, [1, 2, 1, 1], [1, 1, 2, 4])):
            planes = width * 2 ** i
            blocks = []
            for j in range(n):
                blocks.append(block(c, planes, stride if j == 0 else 1, dilation))
                c = planes * block.expansion
            self.stages.append(nn.Sequential(*blocks))
        self.channels = [width] + [width * 2 ** i * block.expansion for i in range(4)]

    def forward(self, x):
        f = [F.relu(self.stem(x))]
        x = F.max_pool2d(f[0], 3, 2, 1)
        for stage in self.stages:
            x = stage(x)
            f.append(x)
        return f


class Gate(nn.Module):
    """α_RGB, α_Depth, α_fuse = α_RGB·α_Depth·σ(W_fuse f_fuse), α = α_fuse / max(union, ε),
    output α·f_fuse + (1 − α)·½(α_RGB f_RGB + α_Depth f_Depth)."""

    def __init__(self, c, eps=1e-6):
        super().__init__()
        self.w_rgb, self.w_depth, self.w_fuse = (nn.Conv2d(c, 1, 3, padding=1) for _ in range(3))
        self.eps = eps

    def forward(self, fr, fd):
        ff = fr * fd
        ar, ad = torch.sigmoid(self.w_rgb(fr)), torch.sigmoid(self.w_depth(fd))
        af = ar * ad * torch.sigmoid(self.w_fuse(ff))
        a = af / torch.clamp(ar + ad - af, min=self.eps)
        return a * ff + (1 - a) * 0.5 * (ar * fr + ad * fd)


class Cafn(nn.Module):
    def __init__(self, block, layers, width, classes=10):
        super().__init__()
        self.rgb, self.depth = Backbone(block, layers, width, 3), Backbone(block, layers, width, 1)
        ch = self.rgb.channels
        self.gates = nn.ModuleList(Gate(c) for c in ch)
        self.res = nn.ModuleList(conv_bn(a, b, 1) for a, b in zip(ch, ch[1:]))
        self.heads = nn.ModuleList(nn.Linear(c, classes) for c in ch)

    def forward(self, r, d):
        prev, logits = None, []
        for i, (fr, fd) in enumerate(zip(self.rgb(r), self.depth(d))):
            fused = self.gates[i](fr, fd)
            if prev is not None:
                fused = fused + self.res[i - 1](F.adaptive_avg_pool2d(prev, fused.shape[-2:]))
            prev = fused
            logits.append(self.heads[i](F.adaptive_avg_pool2d(fused, 1).flatten(1)))
        return logits[-1], logits[:-1]


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--model", default="cafn-tiny", choices=sorted(MODELS))
    p.add_argument("--mode", default="train", choices=["train", "infer"])
    p.add_argument("--batch", type=int, default=8)
    p.add_argument("--iters", type=int, default=5)
    p.add_argument("--profile", action="store_true")
    a = p.parse_args()
    threads = int(os.environ.get("RAYON_NUM_THREADS", os.cpu_count()))
    torch.set_num_threads(threads)
    block, layers, width, size = MODELS[a.model]
    torch.manual_seed(0)
    net = Cafn(block, layers, width)
    r, d = torch.rand(a.batch, 3, size, size), torch.rand(a.batch, 1, size, size)
    y = torch.arange(a.batch) % 10
    times = []
    prof = torch.profiler.profile(activities=[torch.profiler.ProfilerActivity.CPU]) if a.profile else None
    if a.mode == "train":
        net.train()
        opt = torch.optim.Adam(net.parameters(), lr=1e-4, weight_decay=5e-4)
        for i in range(a.iters + 1):
            if i == 1 and prof:
                prof.start()
            t = time.perf_counter()
            opt.zero_grad(set_to_none=True)
            out, aux = net(r, d)
            loss = F.cross_entropy(out, y) + 0.5 * sum(F.cross_entropy(z, y) for z in aux)
            loss.backward()
            opt.step()
            if i:
                times.append(time.perf_counter() - t)
    else:
        net.eval()
        with torch.inference_mode():
            for i in range(a.iters + 1):
                if i == 1 and prof:
                    prof.start()
                t = time.perf_counter()
                net(r, d)[0].numpy()
                if i:
                    times.append(time.perf_counter() - t)
    if prof:
        prof.stop()
        print(prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=30), file=sys.stderr)
    s = statistics.median(times)
    print(json.dumps({"impl": f"torch-{torch.__version__}", "model": a.model, "mode": a.mode, "size": size,
                      "batch": a.batch, "threads": threads, "img_s": round(a.batch / s, 3), "step_s": round(s, 5)}))


if __name__ == "__main__":
    main()
