"""Pure pre- and post-processing shared by every detector backend.

Everything here is numpy (and cv2 for resizing): no model runtime, no state.

Boxes are ``(N, 4)`` float arrays of ``x1, y1, x2, y2`` [px] unless a name
says ``xywh`` (centre x, centre y, width, height [px]).

Examples
--------
>>> boxes = np.array([[0, 0, 10, 10], [1, 1, 11, 11], [50, 50, 60, 60]], float)
>>> nms(boxes, np.array([0.9, 0.8, 0.7]), iou_threshold=0.5).tolist()
[0, 2]
>>> lb = letterbox_geometry(640, 480, 256, 256)
>>> round(lb.scale, 3), lb.pad_x, lb.pad_y
(0.4, 0, 32)
>>> lb.to_source(np.array([[0.0, 32.0, 256.0, 224.0]])).tolist()
[[0.0, 0.0, 640.0, 480.0]]
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from shared.messages import Box

#: Grey used to pad letterboxed images (the YOLOv5/v8 convention).
PAD_VALUE = 114


class InvalidImage(ValueError):
    """An input image the detectors cannot use (empty, wrong dtype, wrong shape)."""


def check_rgb(rgb: object) -> np.ndarray:
    """Return ``rgb`` if it is a non-empty (H, W, 3) uint8 array, else raise :class:`InvalidImage`.

    Examples
    --------
    >>> check_rgb(np.zeros((4, 4, 3), np.uint8)).shape
    (4, 4, 3)
    >>> check_rgb(np.zeros((4, 4, 3), np.float32))
    Traceback (most recent call last):
    ...
    services.detect.postprocess.InvalidImage: image dtype must be uint8, got float32
    """
    if not isinstance(rgb, np.ndarray):
        raise InvalidImage(f"image must be a numpy array, got {type(rgb).__name__}")
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise InvalidImage(f"image must be (H, W, 3), got shape {rgb.shape}")
    if rgb.shape[0] < 2 or rgb.shape[1] < 2:
        raise InvalidImage(f"image is empty or degenerate: shape {rgb.shape}")
    if rgb.dtype != np.uint8:
        raise InvalidImage(f"image dtype must be uint8, got {rgb.dtype}")
    return rgb


@dataclass(frozen=True)
class Letterbox:
    """How a source image maps into a network input: ``net = src * scale + pad``."""

    src_w: int  # [px]
    src_h: int  # [px]
    net_w: int  # [px]
    net_h: int  # [px]
    scale: float  # net px per source px
    pad_x: int  # [net px] left padding
    pad_y: int  # [net px] top padding

    def to_source(self, boxes_net: np.ndarray) -> np.ndarray:
        """(N, 4) xyxy boxes in network pixels -> source pixels, clipped to the image."""
        out = np.asarray(boxes_net, dtype=np.float64).reshape(-1, 4).copy()
        out[:, [0, 2]] = (out[:, [0, 2]] - self.pad_x) / self.scale
        out[:, [1, 3]] = (out[:, [1, 3]] - self.pad_y) / self.scale
        out[:, [0, 2]] = out[:, [0, 2]].clip(0, self.src_w)
        out[:, [1, 3]] = out[:, [1, 3]].clip(0, self.src_h)
        return out

    def to_net(self, boxes_src: np.ndarray) -> np.ndarray:
        """(N, 4) xyxy boxes in source pixels -> network pixels."""
        out = np.asarray(boxes_src, dtype=np.float64).reshape(-1, 4).copy()
        out[:, [0, 2]] = out[:, [0, 2]] * self.scale + self.pad_x
        out[:, [1, 3]] = out[:, [1, 3]] * self.scale + self.pad_y
        return out


def _fit(size: int, scale: float, limit: int) -> int:
    return int(min(limit, max(1, round(size * scale))))


def letterbox_geometry(src_w: int, src_h: int, net_w: int, net_h: int) -> Letterbox:
    """Scale to fit ``net_w x net_h`` keeping the aspect ratio, centred, padded."""
    scale = min(net_w / src_w, net_h / src_h)
    new_w, new_h = _fit(src_w, scale, net_w), _fit(src_h, scale, net_h)
    return Letterbox(src_w, src_h, net_w, net_h, scale, (net_w - new_w) // 2, (net_h - new_h) // 2)


def letterbox(rgb: np.ndarray, net_w: int, net_h: int) -> tuple[np.ndarray, Letterbox]:
    """Resize ``rgb`` (H, W, 3) uint8 into a padded ``(net_h, net_w, 3)`` uint8 image.

    Area interpolation when shrinking (what training used), linear when growing.
    """
    h, w = rgb.shape[:2]
    geo = letterbox_geometry(w, h, net_w, net_h)
    new_w, new_h = _fit(w, geo.scale, net_w), _fit(h, geo.scale, net_h)
    interp = cv2.INTER_AREA if geo.scale < 1 else cv2.INTER_LINEAR
    resized = rgb if (new_w, new_h) == (w, h) else cv2.resize(rgb, (new_w, new_h), interpolation=interp)
    if (new_w, new_h) == (net_w, net_h):
        return np.ascontiguousarray(resized), geo
    out = np.full((net_h, net_w, 3), PAD_VALUE, dtype=np.uint8)
    out[geo.pad_y:geo.pad_y + new_h, geo.pad_x:geo.pad_x + new_w] = resized
    return out, geo


def to_nchw_float(img: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 -> (1, 3, H, W) float32 in [0, 1]."""
    return np.ascontiguousarray(img.transpose(2, 0, 1)[None], dtype=np.float32) * np.float32(1.0 / 255.0)


def xywh_to_xyxy(xywh: np.ndarray) -> np.ndarray:
    xywh = np.asarray(xywh, dtype=np.float64).reshape(-1, 4)
    half = xywh[:, 2:4] / 2.0
    return np.concatenate([xywh[:, :2] - half, xywh[:, :2] + half], axis=1)


def box_area(boxes: np.ndarray) -> np.ndarray:
    return (boxes[..., 2] - boxes[..., 0]).clip(0) * (boxes[..., 3] - boxes[..., 1]).clip(0)


def iou_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N, 4) x (M, 4) xyxy -> (N, M) intersection over union (0 where both are empty)."""
    a = np.asarray(a, dtype=np.float64).reshape(-1, 4)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 4)
    lt = np.maximum(a[:, None, :2], b[None, :, :2])
    rb = np.minimum(a[:, None, 2:], b[None, :, 2:])
    inter = (rb - lt).clip(0).prod(axis=2)
    union = box_area(a)[:, None] + box_area(b)[None, :] - inter
    return np.where(union > 0, inter / np.where(union > 0, union, 1.0), 0.0)


def nms(boxes: np.ndarray, scores: np.ndarray, iou_threshold: float, max_keep: int | None = None) -> np.ndarray:
    """Greedy non-max suppression; returns the kept indices, best score first.

    A box is dropped when its IoU with an already kept, higher-scoring box is
    above ``iou_threshold``. Each round is vectorised over the remaining boxes;
    it stops once ``max_keep`` boxes are kept.
    """
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    order = np.argsort(-np.asarray(scores, dtype=np.float64), kind="stable")
    keep = []
    while order.size:
        best = order[0]
        keep.append(best)
        if order.size == 1 or (max_keep is not None and len(keep) >= max_keep):
            break
        rest = order[1:]
        ious = iou_matrix(boxes[best:best + 1], boxes[rest])[0]
        order = rest[ious <= iou_threshold]
    return np.asarray(keep, dtype=np.int64)


def batched_nms(boxes: np.ndarray, scores: np.ndarray, class_ids: np.ndarray, iou_threshold: float,
                max_keep: int | None = None) -> np.ndarray:
    """Per-class NMS (boxes of different classes never suppress each other).

    Uses the coordinate-offset trick: each class is moved to its own region of
    the plane so one NMS pass handles all classes.
    """
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    if boxes.shape[0] == 0:
        return np.zeros(0, dtype=np.int64)
    offset = (np.abs(boxes).max() + 1.0) * 2.0
    shifted = boxes + (np.asarray(class_ids, dtype=np.float64) * offset)[:, None]
    return nms(shifted, scores, iou_threshold, max_keep)


@dataclass(frozen=True)
class PostParams:
    """Confidence threshold, NMS and class filter, common to every backend."""

    conf_threshold: float = 0.4  # keep boxes with score >= this (score = objectness x class prob)
    iou_threshold: float = 0.45  # NMS overlap above which the weaker box goes
    classes: tuple[str, ...] | None = None  # keep only these labels (None: all)
    max_detections: int = 100
    max_candidates: int = 1000  # at most this many best-scoring boxes enter NMS
    class_agnostic_nms: bool = False  # True: boxes of different classes suppress each other too
    min_box_px: float = 1.0  # drop boxes narrower or shorter than this [source px]

    def __post_init__(self) -> None:
        if not 0.0 <= self.conf_threshold <= 1.0:
            raise ValueError(f"conf_threshold {self.conf_threshold} not in [0, 1]")
        if not 0.0 <= self.iou_threshold <= 1.0:
            raise ValueError(f"iou_threshold {self.iou_threshold} not in [0, 1]")
        if self.max_detections < 1:
            raise ValueError("max_detections must be >= 1")


def select(boxes_src: np.ndarray, scores: np.ndarray, class_ids: np.ndarray, names: list[str],
           params: PostParams) -> list[Box]:
    """Threshold, class-filter, NMS and wrap candidate boxes as :class:`Box` messages.

    Parameters
    ----------
    boxes_src : (N, 4) xyxy boxes in source-image pixels.
    scores : (N,) confidences in [0, 1].
    class_ids : (N,) integer class indices into ``names``.
    names : class names; an id without a name is labelled ``class<id>``.
    params : thresholds and filter.
    """
    boxes_src = np.asarray(boxes_src, dtype=np.float64).reshape(-1, 4)
    scores = np.asarray(scores, dtype=np.float64).ravel()
    class_ids = np.asarray(class_ids, dtype=np.int64).ravel()
    with np.errstate(invalid="ignore"):
        mask = np.isfinite(scores) & (scores >= params.conf_threshold)
    idx = np.flatnonzero(mask)
    idx = idx[np.isfinite(boxes_src[idx]).all(axis=1)]
    b = boxes_src[idx]
    idx = idx[((b[:, 2] - b[:, 0]) >= params.min_box_px) & ((b[:, 3] - b[:, 1]) >= params.min_box_px)]
    if params.classes is not None:
        wanted = [k for k, n in enumerate(names) if n in params.classes]
        wanted += [c for c in np.unique(class_ids[idx]) if c >= len(names) and f"class{c}" in params.classes]
        idx = idx[np.isin(class_ids[idx], np.asarray(wanted, dtype=np.int64))]
    if idx.size == 0:
        return []
    if idx.size > params.max_candidates:  # NMS cost grows with candidates; the weakest cannot make the cut anyway
        idx = idx[np.argsort(-scores[idx], kind="stable")[: params.max_candidates]]
    groups = np.zeros(idx.size) if params.class_agnostic_nms else class_ids[idx]
    keep = idx[batched_nms(boxes_src[idx], scores[idx], groups, params.iou_threshold, params.max_detections)]

    def label(c: int) -> str:
        return names[c] if 0 <= c < len(names) else f"class{c}"

    return [Box(label=label(int(class_ids[i])), score=float(np.clip(scores[i], 0.0, 1.0)),
                x1=float(boxes_src[i, 0]), y1=float(boxes_src[i, 1]),
                x2=float(boxes_src[i, 2]), y2=float(boxes_src[i, 3])) for i in keep]


def decode_yolo_rows(rows: np.ndarray, has_objectness: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows of ``cx, cy, w, h, [obj,] class scores...`` -> (xyxy, score, class id).

    YOLOv5-style rows carry an objectness column and the score is
    ``obj * class score``; YOLOv8-style rows have none and the score is the
    best class score.
    """
    rows = np.asarray(rows, dtype=np.float32)
    if rows.ndim != 2 or rows.shape[1] < (6 if has_objectness else 5):
        raise ValueError(f"YOLO output rows have shape {rows.shape}; too few columns")
    cls = rows[:, 5:] if has_objectness else rows[:, 4:]
    class_ids = cls.argmax(axis=1)
    scores = cls[np.arange(rows.shape[0]), class_ids]
    if has_objectness:
        scores = scores * rows[:, 4]
    return xywh_to_xyxy(rows[:, :4]), scores, class_ids


def yolo_output_rows(output: np.ndarray, layout: str, num_classes: int | None) -> tuple[np.ndarray, bool]:
    """Normalise an exported YOLO head tensor to rows; returns (rows, has_objectness).

    ``layout`` is ``"v5"`` (``(1, N, 5+C)``), ``"v8"`` (``(1, 4+C, N)``) or
    ``"auto"``: with ``num_classes`` known the column count decides; without,
    a tensor whose middle axis is the shorter is taken as v8 (N anchors
    always outnumber the 4+C channels of real models).
    """
    out = np.asarray(output)
    if out.ndim == 3:
        if out.shape[0] != 1:
            raise ValueError(f"expected batch size 1, got output shape {out.shape}")
        out = out[0]
    if out.ndim != 2:
        raise ValueError(f"expected a (1, N, 5+C) or (1, 4+C, N) output, got shape {np.shape(output)}")
    if layout == "auto":
        if num_classes is not None and out.shape[1] == 5 + num_classes:
            layout = "v5"
        elif num_classes is not None and out.shape[0] == 4 + num_classes:
            layout = "v8"
        elif num_classes is not None and out.shape[1] == 4 + num_classes:
            raise ValueError(f"output {np.shape(output)} looks like v8 rows without transpose; pass the layout")
        else:
            layout = "v8" if out.shape[0] < out.shape[1] else "v5"
    if layout == "v5":
        return out, True
    if layout == "v8":
        return out.T, False
    raise ValueError(f"unknown YOLO layout {layout!r}; use v5, v8 or auto")
