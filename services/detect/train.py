"""Train the builtin detector on a YOLO/Darknet dataset and export it to ONNX (torch; ``train`` extra).

Reads any dataset in the format of :mod:`services.detect.dataset_io` (the
simulator's renders exported by ``waggle detector export-dataset``, or your
own labelled photos), letterboxes every image once to the network input,
then trains :class:`~services.detect.model_def.TinyYolo` with AdamW, a
cosine learning rate over the *budget* (whichever of the epoch count or the
time limit runs out first, so a slow machine still ends on a low learning
rate), an exponential moving average of the weights, and light
augmentation: horizontal flip, random scale/translate, colour jitter.
Progress (epoch, loss, speed, ETA) goes to ``progress`` (print by default).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import cv2
import numpy as np
import torch

from services.detect.dataset_io import load_rgb, read_dataset
from services.detect.model_def import NetConfig, TinyYolo, build_targets, detection_loss, export_onnx
from services.detect.postprocess import PAD_VALUE, letterbox


@dataclass
class TrainParams:
    """Training settings (times in minutes, rates per optimiser step)."""

    epochs: int = 40
    batch: int = 32
    lr: float = 4e-3  # peak AdamW learning rate
    weight_decay: float = 5e-4
    warmup_fraction: float = 0.03  # of the budget
    max_minutes: float = 25.0  # stop (and still export) when this much training time is spent
    ema_decay: float = 0.998
    seed: int = 0
    threads: int = 2  # torch CPU threads
    flip: bool = True
    scale_jitter: float = 0.3  # random zoom in [1 - j, 1 + j]
    translate: float = 0.1  # random shift, fraction of the input size
    colour_jitter: float = 0.25  # brightness/contrast/per-channel gain amplitude
    min_visible: float = 0.35  # drop an augmented box keeping less than this fraction of its area
    crop_w: int = 0  # [px] train on crops this size (0: whole letterboxed images); multiples of 32
    crop_h: int = 0  # [px]
    crop_on_object: float = 0.8  # probability that a crop is placed around a random object
    log_every: int = 20  # steps


def load_split(root: str | Path, cfg: NetConfig, split: str = "train",
               progress: Callable[[str], None] = print) -> tuple[list[str], np.ndarray, list[np.ndarray]]:
    """Letterbox every image of a split: (names, (N, H, W, 3) uint8, per image (M, 5) ``class cx cy w h`` [net px])."""
    names, samples = read_dataset(root, split)
    images, boxes = [], []
    t0 = time.monotonic()
    for k, sample in enumerate(samples):
        rgb = load_rgb(sample.image_path)
        img, geo = letterbox(rgb, cfg.input_w, cfg.input_h)
        lab = sample.labels
        px = np.empty_like(lab)
        px[:, 0] = lab[:, 0]
        px[:, 1] = lab[:, 1] * geo.src_w * geo.scale + geo.pad_x
        px[:, 2] = lab[:, 2] * geo.src_h * geo.scale + geo.pad_y
        px[:, 3] = lab[:, 3] * geo.src_w * geo.scale
        px[:, 4] = lab[:, 4] * geo.src_h * geo.scale
        images.append(img)
        boxes.append(px)
        if (k + 1) % 500 == 0:
            progress(f"loaded {k + 1} images ({time.monotonic() - t0:.0f} s)")
    return names, np.stack(images), boxes


def augment(img: np.ndarray, boxes: np.ndarray, rng: np.random.Generator,
            p: TrainParams) -> tuple[np.ndarray, np.ndarray]:
    """Random flip, zoom, shift, crop and colour jitter of one letterboxed image and its ``class cx cy w h`` boxes.

    With ``p.crop_w``/``p.crop_h`` set, the output is a crop of that size
    (usually around a random object): the network is fully convolutional, so
    training on crops at the same scale costs less and teaches the same thing.
    Boxes are clipped to the output; one keeping less than ``p.min_visible``
    of its area is dropped unless what remains is still large (a truncated
    big object keeps its visible part as its label, as in real datasets).
    """
    h, w = img.shape[:2]
    out_w, out_h = (p.crop_w, p.crop_h) if p.crop_w and p.crop_h else (w, h)
    boxes = boxes.copy()
    s = 1.0 + rng.uniform(-p.scale_jitter, p.scale_jitter)
    tx, ty = rng.uniform(-p.translate, p.translate) * w, rng.uniform(-p.translate, p.translate) * h
    m = np.array([[s, 0.0, (1 - s) * w / 2 + tx], [0.0, s, (1 - s) * h / 2 + ty]])
    if p.flip and rng.random() < 0.5:
        m = np.array([[-1.0, 0.0, w], [0.0, 1.0, 0.0]]) @ np.vstack([m, [0, 0, 1]])
    if (out_w, out_h) != (w, h):
        if boxes.size and rng.random() < p.crop_on_object:
            k = int(rng.integers(len(boxes)))
            cx, cy = boxes[k, 1] * m[0, 0] + m[0, 2], boxes[k, 2] * m[1, 1] + m[1, 2]
            ox = cx - out_w / 2 + rng.uniform(-out_w / 3, out_w / 3)
            oy = cy - out_h / 2 + rng.uniform(-out_h / 3, out_h / 3)
        else:
            ox, oy = rng.uniform(0, w - out_w), rng.uniform(0, h - out_h)
        m = m.copy()
        m[0, 2] -= float(np.clip(ox, 0, w - out_w))
        m[1, 2] -= float(np.clip(oy, 0, h - out_h))
    out = cv2.warpAffine(img, m, (out_w, out_h), flags=cv2.INTER_LINEAR, borderValue=(PAD_VALUE,) * 3)
    if boxes.size:
        x1, y1 = boxes[:, 1] - boxes[:, 3] / 2, boxes[:, 2] - boxes[:, 4] / 2
        x2, y2 = boxes[:, 1] + boxes[:, 3] / 2, boxes[:, 2] + boxes[:, 4] / 2
        xs = np.stack([x1, x2]) * m[0, 0] + m[0, 2]
        ys = np.stack([y1, y2]) * m[1, 1] + m[1, 2]
        nx1, nx2 = xs.min(0), xs.max(0)
        ny1, ny2 = ys.min(0), ys.max(0)
        full = (nx2 - nx1) * (ny2 - ny1)
        cx1, cx2 = nx1.clip(0, out_w), nx2.clip(0, out_w)
        cy1, cy2 = ny1.clip(0, out_h), ny2.clip(0, out_h)
        kept = (cx2 - cx1) * (cy2 - cy1)
        large = ((cx2 - cx1) >= 0.5 * out_w) | ((cy2 - cy1) >= 0.5 * out_h)
        ok = ((kept >= p.min_visible * np.maximum(full, 1e-9)) | large) & (cx2 - cx1 >= 2) & (cy2 - cy1 >= 2)
        boxes = np.stack([boxes[:, 0], (cx1 + cx2) / 2, (cy1 + cy2) / 2, cx2 - cx1, cy2 - cy1], 1)[ok]
    if p.colour_jitter > 0:
        j = p.colour_jitter
        gain = rng.uniform(1 - j, 1 + j) * rng.uniform(1 - j / 3, 1 + j / 3, size=3)
        bias = rng.uniform(-40 * j, 40 * j)
        out = np.clip(out.astype(np.float32) * gain + bias, 0, 255).astype(np.uint8)
    return out, boxes


class Ema:
    """Exponential moving average of a model's parameters and buffers."""

    def __init__(self, model: torch.nn.Module, decay: float) -> None:
        self.decay = decay
        self.state = {k: v.detach().clone() for k, v in model.state_dict().items()}
        self.updates = 0

    @torch.no_grad()
    def update(self, model: torch.nn.Module) -> None:
        self.updates += 1
        d = self.decay * (1 - math.exp(-self.updates / 200.0))  # ramp up, as YOLOv5 does
        for k, v in model.state_dict().items():
            if v.dtype.is_floating_point:
                self.state[k].mul_(d).add_(v.detach(), alpha=1 - d)
            else:
                self.state[k].copy_(v)


def _fmt_s(seconds: float) -> str:
    seconds = max(0, int(seconds))
    return f"{seconds // 60:d}:{seconds % 60:02d}"


def train(data_root: str | Path, out_path: str | Path, cfg: NetConfig | None = None, params: TrainParams | None = None,
          progress: Callable[[str], None] = print) -> dict:
    """Train on ``data_root`` (YOLO format) and export the ONNX model to ``out_path``; returns a report."""
    cfg = cfg or NetConfig()
    params = params or TrainParams()
    torch.set_num_threads(max(1, params.threads))
    torch.manual_seed(params.seed)
    rng = np.random.default_rng(params.seed)
    names, images, boxes = load_split(data_root, cfg, "train", progress)
    if len(names) != cfg.num_classes:
        cfg = replace(cfg, num_classes=len(names))
    n = len(images)
    progress(f"training on {n} images of {data_root}, classes {names}, input {cfg.input_w}x{cfg.input_h}, "
             f"{params.epochs} epochs of batch {params.batch}, at most {params.max_minutes:.0f} min")
    model = TinyYolo(cfg)
    ema = Ema(model, params.ema_decay)
    decay, no_decay = [], []
    for _name, p in model.named_parameters():
        (no_decay if p.ndim <= 1 else decay).append(p)
    opt = torch.optim.AdamW([{"params": decay, "weight_decay": params.weight_decay},
                             {"params": no_decay, "weight_decay": 0.0}], lr=params.lr)
    steps_per_epoch = max(1, n // params.batch)
    total_steps = steps_per_epoch * params.epochs
    budget_s = params.max_minutes * 60.0
    t_start = time.monotonic()
    step = 0
    history = []
    done = False
    train_w, train_h = (params.crop_w, params.crop_h) if params.crop_w and params.crop_h else (cfg.input_w, cfg.input_h)
    with torch.no_grad():
        map_shapes = [tuple(m.shape[2:]) for m in model(torch.zeros(1, 3, train_h, train_w))]
    model.train()
    for epoch in range(params.epochs):
        order = rng.permutation(n)
        sums = {"loss": 0.0, "obj": 0.0, "cls": 0.0, "box": 0.0}
        for k in range(steps_per_epoch):
            elapsed = time.monotonic() - t_start
            frac = max(step / total_steps, elapsed / budget_s)
            if frac >= 1.0:
                done = True
                break
            lr = params.lr * (frac / params.warmup_fraction if frac < params.warmup_fraction
                              else 0.5 * (1 + math.cos(math.pi * (frac - params.warmup_fraction)
                                                       / (1 - params.warmup_fraction))))
            lr = max(lr, params.lr * 0.01)
            for group in opt.param_groups:
                group["lr"] = lr
            idx = order[k * params.batch:(k + 1) * params.batch]
            batch_imgs, batch_boxes = [], []
            for i in idx:
                img, bx = augment(images[i], boxes[i], rng, params)
                batch_imgs.append(img)
                batch_boxes.append(bx)
            x = torch.from_numpy(np.stack(batch_imgs)).permute(0, 3, 1, 2).float().div_(255.0)
            targets = build_targets(batch_boxes, cfg, map_shapes)
            maps = model(x)
            loss, parts = detection_loss(maps, targets, cfg)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), 10.0)
            opt.step()
            ema.update(model)
            step += 1
            sums["loss"] += loss.item()
            for key in ("obj", "cls", "box"):
                sums[key] += parts[key]
            if step % params.log_every == 0:
                elapsed = time.monotonic() - t_start
                frac = max(step / total_steps, elapsed / budget_s)
                eta = elapsed / max(frac, 1e-9) - elapsed
                progress(f"epoch {epoch + 1}/{params.epochs} step {k + 1}/{steps_per_epoch} "
                         f"loss {sums['loss'] / (k + 1):.3f} (obj {sums['obj'] / (k + 1):.3f} "
                         f"cls {sums['cls'] / (k + 1):.3f} "
                         f"box {sums['box'] / (k + 1):.3f}) lr {lr:.2e} {step * params.batch / elapsed:.0f} img/s "
                         f"elapsed {_fmt_s(elapsed)} ETA {_fmt_s(eta)}")
        steps_done = max(1, k + (0 if done else 1))
        history.append({"epoch": epoch + 1, "loss": sums["loss"] / steps_done})
        progress(f"epoch {epoch + 1} done: mean loss {history[-1]['loss']:.3f} "
                 f"({_fmt_s(time.monotonic() - t_start)} elapsed)")
        if done:
            progress("time budget reached: stopping and exporting")
            break
    model.load_state_dict(ema.state)
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    export_onnx(model, out_path, names)
    report = {"data": str(data_root), "images": n, "names": names, "steps": step, "epochs_run": len(history),
              "train_minutes": round((time.monotonic() - t_start) / 60.0, 2), "history": history,
              "net": asdict(cfg), "params": asdict(params), "onnx_bytes": out_path.stat().st_size}
    out_path.with_suffix(".json").write_text(json.dumps(report, indent=1), encoding="utf-8")
    progress(f"wrote {out_path} ({report['onnx_bytes'] / 1e6:.2f} MB) and {out_path.with_suffix('.json').name}")
    return report
