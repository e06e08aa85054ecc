"""Detector datasets and evaluation on labelled frames, from any source (no simulator here).

A frame is ``(rgb, boxes)``: an (H, W, 3) uint8 image and its ground-truth
boxes as :data:`GtTuple` ``(label, x1, y1, x2, y2, visible_fraction)`` [px].
:func:`write_dataset` writes frames as a YOLO/Darknet dataset
(:mod:`services.detect.dataset_io`) that :func:`services.detect.train.train`
trains on; :func:`evaluate` scores a detector's AP50 per class on frames.
``waggle detector`` (:mod:`sim_bridge.detector`) feeds both with simulator renders.

Examples
--------
>>> box_tuple(("messenger", 1, 2, 3, 4))
('messenger', 1.0, 2.0, 3.0, 4.0, 1.0)
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from services.detect.backends import BUILTIN_CLASSES
from services.detect.dataset_io import DatasetWriter

#: Training labels keep objects at least this visible (less is a sliver behind a crate).
TRAIN_MIN_VISIBLE = 0.15
#: Evaluation counts objects at least this visible; less visible ones are "difficult" (VOC): ignored.
EVAL_MIN_VISIBLE = 0.3

GtTuple = tuple[str, float, float, float, float, float]
Frame = tuple[np.ndarray, list[GtTuple]]


def box_tuple(box) -> GtTuple:
    """(label, x1, y1, x2, y2, visible_fraction) from a ground-truth box object or tuple."""
    if isinstance(box, (tuple, list)):
        label, x1, y1, x2, y2 = box[:5]
        visible = box[5] if len(box) > 5 else 1.0
        return str(label), float(x1), float(y1), float(x2), float(y2), float(visible)
    return (str(box.label), float(box.x1), float(box.y1), float(box.x2), float(box.y2),
            float(getattr(box, "visible_fraction", 1.0)))


def progress_line(done: int, total: int, t0: float, what: str) -> str:
    """``"<what> done/total (rate/s, ETA m:ss)"`` since ``t0`` (``time.monotonic()``)."""
    elapsed = time.monotonic() - t0
    eta = elapsed / max(done, 1) * (total - done)
    return f"{what} {done}/{total} ({done / max(elapsed, 1e-9):.1f}/s, ETA {int(eta) // 60}:{int(eta) % 60:02d})"


def write_dataset(out: Path, frames: Iterable[Frame], total: int, valid_fraction: float = 0.0, every: int = 200,
                  min_visible: float = TRAIN_MIN_VISIBLE, what: str = "written") -> Path:
    """Write ``frames`` (``total`` of them, for progress) into a YOLO dataset at ``out``; returns its ``obj.data``.

    Objects less visible than ``min_visible`` get no label line.
    """
    writer = DatasetWriter(out, BUILTIN_CLASSES)
    t0 = time.monotonic()
    counts = dict.fromkeys(BUILTIN_CLASSES, 0)
    for k, (rgb, boxes) in enumerate(frames):
        boxes = [b[:5] for b in boxes if b[5] >= min_visible]
        writer.add(rgb, boxes)
        for label, *_ in boxes:
            if label in counts:
                counts[label] += 1
        if (k + 1) % every == 0 or k + 1 == total:
            print(progress_line(k + 1, total, t0, what), flush=True)
    data = writer.finish(valid_fraction)
    print(f"wrote {len(writer.stems)} images to {out} (objects: {counts}); index {data}", flush=True)
    return data


def evaluate(detector, frames: Iterable[Frame], total: int, every: int = 100,
             min_visible: float = EVAL_MIN_VISIBLE) -> dict:
    """AP50 per class of ``detector`` on ``frames`` (``total`` of them, for progress); also the inference
    times [ms].

    ``ap``: objects less visible than ``min_visible`` are difficult (ignored:
    neither a miss nor, when detected, a false positive); ``ap_all``: every
    object counts.
    """
    from services.detect.metrics import ap_per_class

    dets, gts, times = [], [], []
    t0 = time.monotonic()
    for k, (rgb, boxes) in enumerate(frames):
        t = time.perf_counter()
        found = detector.detect(rgb)
        times.append((time.perf_counter() - t) * 1000.0)
        dets.append([(b.label, b.score, (b.x1, b.y1, b.x2, b.y2)) for b in found])
        gts.append([(label, (x1, y1, x2, y2), visible < min_visible) for label, x1, y1, x2, y2, visible in boxes])
        if (k + 1) % every == 0 or k + 1 == total:
            print(progress_line(k + 1, total, t0, "evaluated"), flush=True)
    classes = [c for c in detector.names if c in BUILTIN_CLASSES] or list(detector.names)
    every_box = [[(label, box, False) for label, box, _ in frame] for frame in gts]
    return {"ap": ap_per_class(dets, gts, classes), "ap_all": ap_per_class(dets, every_box, classes),
            "ms": np.asarray(times), "frames": len(gts)}
