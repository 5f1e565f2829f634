#!/usr/bin/env python3
"""PyTorch oracle for the Burn YOLOv5 detector (crates/model/src/yolo).

Builds the YOLOv5 v6 graph (Conv/C3/SPPF backbone, PAN neck, Detect) in plain PyTorch from the
architecture description (yolov5*.yaml layer table; written here, not copied from Ultralytics),
with YOLOv5's state-dict names (`model.<i>.…`), seeded random weights and non-trivial BatchNorm
statistics, and writes, for the tiny config at a 64 px input:

  crates/model/src/yolo/testdata/yolo_tiny_state.pt        torch.save(model.state_dict())
  crates/model/src/yolo/testdata/yolo_tiny_io.safetensors  input and the three raw outputs
  crates/model/src/yolo/testdata/ciou_torchvision.json     CIoU of random boxes (torchvision)
  crates/model/src/yolo/testdata/nms_torchvision.json      batched_nms of random boxes (torchvision)

The Rust test `yolo::weights::tests::pytorch_state_dict_gives_pytorch_outputs` loads the .pt
through burn-store's PytorchStore and compares the outputs (eval mode).
Usage: python3 scripts/parity_yolo.py  (needs torch, torchvision and safetensors from PyPI; an
oracle only, run by hand: its outputs are committed and the Rust tests read them)
"""
import json
import math
import pathlib
import tomllib

import torch
import torch.nn as nn
from safetensors.torch import save_file

ROOT = pathlib.Path(__file__).resolve().parent.parent
def load_config(path):
    """A config file with its `extends` chain merged in (docs/configs.md)."""
    table = tomllib.loads(path.read_text())
    base = table.pop("extends", None)
    if base is None:
        return table
    merged = load_config(path.parent / base)
    for key, value in table.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = {**merged[key], **value}
        else:
            merged[key] = value
    return merged


CFG = load_config(ROOT / "configs/model/yolo-tiny.toml")
SIZE = 64


def width(c):
    return math.ceil(c * CFG["width_multiple"] / 8) * 8


def depth(n):
    return max(round(n * CFG["depth_multiple"]), 1) if n > 1 else n


class Conv(nn.Module):
    def __init__(self, c1, c2, k=1, s=1, p=None):
        super().__init__()
        self.conv = nn.Conv2d(c1, c2, k, s, k // 2 if p is None else p, bias=False)
        self.bn = nn.BatchNorm2d(c2, eps=CFG["bn_eps"], momentum=CFG["bn_momentum"])

    def forward(self, x):
        return nn.functional.silu(self.bn(self.conv(x)))


class Bottleneck(nn.Module):
    def __init__(self, c1, c2, shortcut):
        super().__init__()
        self.cv1 = Conv(c1, c2, 1)
        self.cv2 = Conv(c2, c2, 3)
        self.add = shortcut and c1 == c2

    def forward(self, x):
        y = self.cv2(self.cv1(x))
        return x + y if self.add else y


class C3(nn.Module):
    def __init__(self, c1, c2, n, shortcut=True):
        super().__init__()
        h = c2 // 2
        self.cv1, self.cv2, self.cv3 = Conv(c1, h), Conv(c1, h), Conv(2 * h, c2)
        self.m = nn.Sequential(*[Bottleneck(h, h, shortcut) for _ in range(n)])

    def forward(self, x):
        return self.cv3(torch.cat([self.m(self.cv1(x)), self.cv2(x)], 1))


class SPPF(nn.Module):
    def __init__(self, c1, c2, k=5):
        super().__init__()
        h = c1 // 2
        self.cv1, self.cv2 = Conv(c1, h), Conv(4 * h, c2)
        self.m = nn.MaxPool2d(k, 1, k // 2)

    def forward(self, x):
        x = self.cv1(x)
        y1 = self.m(x)
        y2 = self.m(y1)
        return self.cv2(torch.cat([x, y1, y2, self.m(y2)], 1))


class Detect(nn.Module):
    def __init__(self, nc, ch):
        super().__init__()
        self.no, self.na = nc + 5, 3
        self.m = nn.ModuleList(nn.Conv2d(c, self.no * self.na, 1) for c in ch)
        # YOLOv5 keeps anchors as a buffer in grid units of each scale (pixels / stride); the
        # config's anchors are pixels at anchor_reference_size, scaled to the input.
        scale = SIZE / CFG["anchor_reference_size"]
        px = torch.tensor(CFG["anchors"]).view(3, 3, 2) * scale
        self.register_buffer("anchors", px / torch.tensor([8.0, 16.0, 32.0]).view(3, 1, 1))

    def forward(self, xs):
        out = []
        for x, conv in zip(xs, self.m):
            y = conv(x)
            n, _, h, w = y.shape
            out.append(y.view(n, self.na, self.no, h, w).permute(0, 1, 3, 4, 2).contiguous())
        return out


class Yolo(nn.Module):
    def __init__(self):
        super().__init__()
        w = width
        layers = [
            Conv(3, w(64), 6, 2, 2), Conv(w(64), w(128), 3, 2), C3(w(128), w(128), depth(3)),
            Conv(w(128), w(256), 3, 2), C3(w(256), w(256), depth(6)),
            Conv(w(256), w(512), 3, 2), C3(w(512), w(512), depth(9)),
            Conv(w(512), w(1024), 3, 2), C3(w(1024), w(1024), depth(3)), SPPF(w(1024), w(1024)),
            Conv(w(1024), w(512)), nn.Upsample(scale_factor=2.0, mode="nearest"), nn.Identity(),
            C3(2 * w(512), w(512), depth(3), False),
            Conv(w(512), w(256)), nn.Upsample(scale_factor=2.0, mode="nearest"), nn.Identity(),
            C3(2 * w(256), w(256), depth(3), False),
            Conv(w(256), w(256), 3, 2), nn.Identity(), C3(2 * w(256), w(512), depth(3), False),
            Conv(w(512), w(512), 3, 2), nn.Identity(), C3(2 * w(512), w(1024), depth(3), False),
            Detect(len(CFG["classes"]), [w(256), w(512), w(1024)]),
        ]
        self.model = nn.ModuleList(layers)

    def forward(self, x):
        m = self.model
        x = m[2](m[1](m[0](x)))
        p3 = m[4](m[3](x))
        p4 = m[6](m[5](p3))
        p5 = m[9](m[8](m[7](p4)))
        l5 = m[10](p5)
        t4 = m[13](torch.cat([m[11](l5), p4], 1))
        l4 = m[14](t4)
        n3 = m[17](torch.cat([m[15](l4), p3], 1))
        n4 = m[20](torch.cat([m[18](n3), l4], 1))
        n5 = m[23](torch.cat([m[21](n4), l5], 1))
        return m[24]([n3, n4, n5])


def main():
    torch.manual_seed(0)
    model = Yolo()
    with torch.no_grad():
        for mod in model.modules():
            if isinstance(mod, nn.BatchNorm2d):
                mod.weight.uniform_(0.5, 1.5)
                mod.bias.normal_(0.0, 0.1)
                mod.running_mean.normal_(0.0, 0.1)
                mod.running_var.uniform_(0.5, 1.5)
    model.eval()
    x = torch.rand(1, 3, SIZE, SIZE)
    with torch.no_grad():
        p3, p4, p5 = model(x)
    out = ROOT / "crates/model/src/yolo/testdata"
    out.mkdir(parents=True, exist_ok=True)
    torch.save(model.state_dict(), out / "yolo_tiny_state.pt")
    save_file({"input": x, "p3": p3, "p4": p4, "p5": p5}, str(out / "yolo_tiny_io.safetensors"))
    params = sum(p.numel() for p in model.parameters())
    print(f"tiny: {params} parameters; outputs {list(p3.shape)} {list(p4.shape)} {list(p5.shape)}")
    ciou_oracle()
    nms_oracle()



def ciou_oracle():
    """CIoU of random box pairs from torchvision's `complete_box_iou_loss` (1 − CIoU), an
    implementation independent of ours: crates/model/src/yolo/testdata/ciou_torchvision.json."""
    from torchvision.ops import complete_box_iou_loss

    g = torch.Generator().manual_seed(1)
    n = 64
    xy = torch.rand(2, n, 2, generator=g) * 10
    wh = torch.rand(2, n, 2, generator=g) * 6 + 0.1
    xywh = torch.cat([xy, wh], 2).double()
    xyxy = torch.cat([xywh[..., :2] - xywh[..., 2:] / 2, xywh[..., :2] + xywh[..., 2:] / 2], 2)
    ciou = 1.0 - complete_box_iou_loss(xyxy[0], xyxy[1], reduction="none")
    rows = [
        {"b1": xywh[0, i].tolist(), "b2": xywh[1, i].tolist(), "ciou": ciou[i].item()}
        for i in range(n)
    ]
    path = ROOT / "crates/model/src/yolo/testdata/ciou_torchvision.json"
    path.write_text(json.dumps(rows, indent=0) + "\n")
    print(f"ciou: {n} pairs, range {ciou.min().item():.3f} … {ciou.max().item():.3f}")


def nms_oracle():
    """Class-aware NMS of random boxes from torchvision's `batched_nms` (IoU 0.45):
    crates/model/src/yolo/testdata/nms_torchvision.json (kept indices, highest score first)."""
    from torchvision.ops import batched_nms

    g = torch.Generator().manual_seed(2)
    n = 200
    xy = torch.rand(n, 2, generator=g) * 40
    wh = torch.rand(n, 2, generator=g) * 30 + 10
    boxes = torch.cat([xy, xy + wh], 1)
    scores = torch.rand(n, generator=g)
    classes = torch.randint(0, 4, (n,), generator=g)
    keep = batched_nms(boxes.double(), scores.double(), classes, 0.45)
    data = {
        "boxes": boxes.tolist(),
        "scores": scores.tolist(),
        "classes": classes.tolist(),
        "iou_threshold": 0.45,
        "keep": keep.tolist(),
    }
    path = ROOT / "crates/model/src/yolo/testdata/nms_torchvision.json"
    path.write_text(json.dumps(data) + "\n")
    print(f"nms: {n} boxes, 4 classes, {len(keep)} kept")


if __name__ == "__main__":
    main()
