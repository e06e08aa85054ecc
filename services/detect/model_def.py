"""The builtin detector's network, in torch (training only; the ``train`` extra).

A small single-stage, anchor-free YOLO-style CNN:

* backbone: plain 3x3 conv + BatchNorm + ReLU blocks down to stride 32;
* neck: a light FPN (upsample + concat + 1x1/3x3 convs) giving stride-8,
  16 and 32 feature maps;
* heads: one 1x1 conv per level predicting, per grid cell,
  ``tx, ty, tw, th, objectness, class logits``.

Decoding (YOLOv5 convention, done *inside* the exported ONNX graph so the
model emits YOLOv5-layout rows ``(1, N, 5 + C)`` of ``cx, cy, w, h`` [input px],
``obj``, class probabilities): ``cx = (gx + 2 sigmoid(tx) - 0.5) * s``,
``w = exp(clip(tw)) * s`` for a cell at column ``gx`` of a stride-``s`` level.

Which level and cells learn an object is :func:`build_targets`'s job.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

#: Clip on the log-size output before exp, so an untrained or odd model cannot overflow.
MAX_LOG_SIZE = 6.0


@dataclass(frozen=True)
class NetConfig:
    """Shape of the builtin network."""

    input_w: int = 320  # [px] network input width
    input_h: int = 256  # [px] network input height (letterboxed 640x480 -> 320x240 + 8 px pad each side)
    num_classes: int = 3
    widths: tuple[int, ...] = (16, 32, 48, 96, 128)  # channels at strides 2, 4, 8, 16, 32
    neck: tuple[int, int, int] = (48, 64, 96)  # channels of the P8, P16, P32 outputs
    strides: tuple[int, int, int] = (8, 16, 32)
    #: object size ranges [input px] (max side) that each level learns; overlapping on purpose
    size_ranges: tuple[tuple[float, float], ...] = ((0.0, 48.0), (32.0, 112.0), (80.0, 1e9))


def conv_bn(cin: int, cout: int, k: int = 3, s: int = 1) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, k, s, k // 2, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True))


class TinyYolo(nn.Module):
    """See the module docstring. ``forward`` returns raw per-level maps; ``decode`` the YOLOv5 rows."""

    def __init__(self, cfg: NetConfig | None = None) -> None:
        super().__init__()
        cfg = cfg or NetConfig()
        self.cfg = cfg
        w2, w4, w8, w16, w32 = cfg.widths
        n8, n16, n32 = cfg.neck
        self.s2 = conv_bn(3, w2, 3, 2)
        self.s4 = nn.Sequential(conv_bn(w2, w4, 3, 2))
        self.s8 = nn.Sequential(conv_bn(w4, w8, 3, 2), conv_bn(w8, w8))
        self.s16 = nn.Sequential(conv_bn(w8, w16, 3, 2), conv_bn(w16, w16))
        self.s32 = nn.Sequential(conv_bn(w16, w32, 3, 2), conv_bn(w32, w32), conv_bn(w32, n32))
        self.lat16 = conv_bn(w16 + n32, n16, 1)
        self.out16 = conv_bn(n16, n16)
        self.lat8 = conv_bn(w8 + n16, n8, 1)
        self.out8 = conv_bn(n8, n8)
        no = 5 + cfg.num_classes
        self.heads = nn.ModuleList([nn.Conv2d(c, no, 1) for c in (n8, n16, n32)])
        self._init_heads()

    def _init_heads(self) -> None:
        for head in self.heads:
            nn.init.normal_(head.weight, std=0.01)
            with torch.no_grad():
                head.bias.zero_()
                head.bias[4] = -4.6  # objectness prior ~1 %
                head.bias[5:] = -2.0

    def forward(self, x: torch.Tensor) -> list[torch.Tensor]:
        """(B, 3, H, W) in [0, 1] -> list of (B, 5 + C, H/s, W/s) raw maps, strides 8, 16, 32."""
        c8 = self.s8(self.s4(self.s2(x)))
        c16 = self.s16(c8)
        p32 = self.s32(c16)
        p16 = self.out16(self.lat16(torch.cat([c16, F.interpolate(p32, size=c16.shape[2:], mode="nearest")], 1)))
        p8 = self.out8(self.lat8(torch.cat([c8, F.interpolate(p16, size=c8.shape[2:], mode="nearest")], 1)))
        return [head(p) for head, p in zip(self.heads, (p8, p16, p32), strict=False)]


def grid_for(h: int, w: int, stride: int) -> np.ndarray:
    """(H*W, 2) cell column/row indices, row-major."""
    gy, gx = np.meshgrid(np.arange(h), np.arange(w), indexing="ij")
    return np.stack([gx.ravel(), gy.ravel()], 1).astype(np.float32)


class ExportWrapper(nn.Module):
    """Wraps :class:`TinyYolo` so its output is decoded YOLOv5 rows (for ONNX export)."""

    def __init__(self, model: TinyYolo) -> None:
        super().__init__()
        self.model = model
        cfg = model.cfg
        grids, strides = [], []
        for s in cfg.strides:
            h, w = -(-cfg.input_h // s), -(-cfg.input_w // s)
            g = grid_for(h, w, s)
            grids.append(g)
            strides.append(np.full((g.shape[0], 1), s, np.float32))
        self.register_buffer("grid", torch.from_numpy(np.concatenate(grids)))
        self.register_buffer("stride", torch.from_numpy(np.concatenate(strides)))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        maps = self.model(x)
        rows = torch.cat([m.flatten(2) for m in maps], 2).transpose(1, 2)  # (B, N, 5 + C)
        xy = (self.grid + torch.sigmoid(rows[..., 0:2]) * 2.0 - 0.5) * self.stride
        wh = torch.exp(rows[..., 2:4].clamp(-MAX_LOG_SIZE, MAX_LOG_SIZE)) * self.stride
        return torch.cat([xy, wh, torch.sigmoid(rows[..., 4:])], 2)


def build_targets(boxes_per_image: list[np.ndarray], cfg: NetConfig, map_shapes: list[tuple[int, int]]):
    """Assign ground-truth boxes to grid cells.

    Parameters
    ----------
    boxes_per_image : per image an (M, 5) array ``class, cx, cy, w, h`` [input px].
    cfg : the network config (strides, size ranges).
    map_shapes : (H, W) of each level's map.

    Returns
    -------
    per level a dict of numpy arrays: ``obj`` (B, H, W) 0/1 targets and, for
    the positive cells, ``b, gy, gx`` indices, ``txy`` (P, 2) centre offsets
    in cells (in [-0.5, 1.5], what ``2 sigmoid - 0.5`` can reach), ``twh``
    (P, 2) log sizes in strides, ``cls`` (P,) class ids.

    An object goes to each level whose size range holds its larger side; on
    that level its centre cell and the two neighbours nearest to the centre
    (YOLOv5's rule) are positives. A cell claimed twice keeps the smaller box.
    """
    batch = len(boxes_per_image)
    out = []
    for (h, w), stride, (lo, hi) in zip(map_shapes, cfg.strides, cfg.size_ranges, strict=False):
        obj = np.zeros((batch, h, w), np.float32)
        claim: dict[tuple[int, int, int], tuple[float, int, float, float, float, float]] = {}
        for b, boxes in enumerate(boxes_per_image):
            for cls, cx, cy, bw, bh in np.asarray(boxes, np.float64).reshape(-1, 5):
                side = max(bw, bh)
                if not lo <= side < hi or bw < 1 or bh < 1:
                    continue
                fx, fy = cx / stride, cy / stride
                gx, gy = int(fx), int(fy)
                cells = [(gx, gy)]
                cells.append((gx - 1, gy) if fx - gx < 0.5 else (gx + 1, gy))
                cells.append((gx, gy - 1) if fy - gy < 0.5 else (gx, gy + 1))
                area = bw * bh
                for cx_i, cy_i in cells:
                    if not (0 <= cx_i < w and 0 <= cy_i < h):
                        continue
                    key = (b, cy_i, cx_i)
                    if key in claim and claim[key][0] <= area:
                        continue
                    claim[key] = (area, int(cls), fx - cx_i, fy - cy_i, np.log(bw / stride), np.log(bh / stride))
        idx = np.array(list(claim.keys()), np.int64).reshape(-1, 3)
        vals = np.array(list(claim.values()), np.float64).reshape(-1, 6)
        if idx.size:
            obj[idx[:, 0], idx[:, 1], idx[:, 2]] = 1.0
        out.append({"obj": obj, "b": idx[:, 0], "gy": idx[:, 1], "gx": idx[:, 2],
                    "cls": vals[:, 1].astype(np.int64), "txy": vals[:, 2:4].astype(np.float32),
                    "twh": vals[:, 4:6].astype(np.float32)})
    return out


def focal_bce(logits: torch.Tensor, target: torch.Tensor, gamma: float = 2.0, alpha: float = 0.25) -> torch.Tensor:
    """Sum of the focal binary cross-entropy (RetinaNet)."""
    p = torch.sigmoid(logits)
    ce = F.binary_cross_entropy_with_logits(logits, target, reduction="none")
    p_t = p * target + (1 - p) * (1 - target)
    a_t = alpha * target + (1 - alpha) * (1 - target)
    return (a_t * (1 - p_t) ** gamma * ce).sum()


def detection_loss(maps: list[torch.Tensor], targets: list[dict],
                   cfg: NetConfig) -> tuple[torch.Tensor, dict[str, float]]:
    """Focal objectness + BCE class + L1 box loss, normalised by the number of positives."""
    device = maps[0].device
    n_pos = sum(len(t["b"]) for t in targets)
    norm = max(1.0, float(n_pos))
    l_obj = torch.zeros((), device=device)
    l_cls = torch.zeros((), device=device)
    l_box = torch.zeros((), device=device)
    for m, t in zip(maps, targets, strict=False):
        l_obj = l_obj + focal_bce(m[:, 4], torch.from_numpy(t["obj"]).to(device))
        if len(t["b"]) == 0:
            continue
        b, gy, gx = (torch.from_numpy(t[k]) for k in ("b", "gy", "gx"))
        pos = m[b, :, gy, gx]  # (P, 5 + C)
        pxy = torch.sigmoid(pos[:, 0:2]) * 2.0 - 0.5
        l_box = l_box + F.smooth_l1_loss(pxy, torch.from_numpy(t["txy"]), reduction="sum", beta=0.1) * 2.0
        l_box = l_box + F.smooth_l1_loss(pos[:, 2:4], torch.from_numpy(t["twh"]), reduction="sum", beta=0.1)
        onehot = F.one_hot(torch.from_numpy(t["cls"]), cfg.num_classes).float()
        l_cls = l_cls + F.binary_cross_entropy_with_logits(pos[:, 5:], onehot, reduction="sum")
    total = (l_obj * 4.0 + l_cls + l_box) / norm
    return total, {"obj": l_obj.item() / norm, "cls": l_cls.item() / norm, "box": l_box.item() / norm}


def export_onnx(model: TinyYolo, path, names: list[str], opset: int = 13) -> None:
    """Write the decoded model to ONNX with class names in the ``names`` metadata."""
    import onnx

    model = model.eval()
    wrapper = ExportWrapper(model).eval()
    dummy = torch.zeros(1, 3, model.cfg.input_h, model.cfg.input_w)
    with warnings.catch_warnings():  # the TorchScript exporter warns that it is deprecated; it is what we want
        warnings.simplefilter("ignore")
        torch.onnx.export(wrapper, (dummy,), str(path), input_names=["images"], output_names=["output0"],
                          opset_version=opset, dynamo=False)
    proto = onnx.load(str(path))
    meta = {"names": repr({i: n for i, n in enumerate(names)}), "stride": "8,16,32", "layout": "v5",
            "producer": "waggle detector train"}
    for key, value in meta.items():
        entry = proto.metadata_props.add()
        entry.key, entry.value = key, value
    onnx.save(proto, str(path))
