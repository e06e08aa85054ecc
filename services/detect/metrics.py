"""Average precision at IoU 0.5 (AP50), per class, VOC all-point interpolation.

Detections of a class are sorted by score over all frames; each is a true
positive if it overlaps a not yet matched ground-truth box of the same class
in the same frame with IoU >= 0.5 (the best-overlapping one), otherwise a
false positive. AP is the area under the precision envelope of the
precision/recall curve.

Examples
--------
>>> gt = [[("a", (0, 0, 10, 10))], [("a", (0, 0, 10, 10))]]
>>> det = [[("a", 0.9, (0, 0, 10, 10))], [("a", 0.8, (50, 50, 60, 60))]]
>>> round(ap_per_class(det, gt, ["a"])["a"].ap, 3)
0.5
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from services.detect.postprocess import iou_matrix

#: (label, box) or (label, box, difficult)
GtBox = tuple
DetBox = tuple[str, float, tuple[float, float, float, float]]


@dataclass
class ClassAP:
    label: str
    ap: float  # NaN when the class has no ground truth
    n_gt: int
    n_det: int
    recall: float  # at the lowest score kept
    precision_at_max_f1: float
    recall_at_max_f1: float
    score_at_max_f1: float


def average_precision(recall: np.ndarray, precision: np.ndarray) -> float:
    """Area under the monotone precision envelope (VOC 2010+)."""
    mrec = np.concatenate([[0.0], recall, [1.0]])
    mpre = np.concatenate([[1.0], precision, [0.0]])
    mpre = np.maximum.accumulate(mpre[::-1])[::-1]
    steps = np.flatnonzero(mrec[1:] != mrec[:-1])
    return float(np.sum((mrec[steps + 1] - mrec[steps]) * mpre[steps + 1]))


def ap_per_class(detections: Sequence[Sequence[DetBox]], ground_truth: Sequence[Sequence[GtBox]],
                 classes: Sequence[str], iou_threshold: float = 0.5) -> dict[str, ClassAP]:
    """AP per class over frames; ``detections[i]`` and ``ground_truth[i]`` belong to frame i."""
    if len(detections) != len(ground_truth):
        raise ValueError("detections and ground truth must cover the same frames")
    out = {}
    for label in classes:
        gts = [np.array([g[1] for g in frame if g[0] == label], np.float64).reshape(-1, 4) for frame in ground_truth]
        hard = [np.array([bool(g[2]) if len(g) > 2 else False for g in frame if g[0] == label], bool)
                for frame in ground_truth]
        n_gt = int(sum(int((~h).sum()) for h in hard))
        dets = [(score, i, box) for i, frame in enumerate(detections) for lab, score, box in frame if lab == label]
        dets.sort(key=lambda d: -d[0])
        matched = [np.zeros(len(g), bool) for g in gts]
        tp = np.zeros(len(dets))
        ignored = np.zeros(len(dets), bool)
        for k, (_, i, box) in enumerate(dets):
            if len(gts[i]) == 0:
                continue
            ious = iou_matrix(np.array(box, np.float64)[None], gts[i])[0]
            ious[matched[i] & ~hard[i]] = -1.0
            j = int(np.argmax(ious))
            if ious[j] >= iou_threshold:
                if hard[i][j]:
                    ignored[k] = True
                else:
                    tp[k] = 1.0
                    matched[i][j] = True
        dets = [d for d, ign in zip(dets, ignored, strict=True) if not ign]
        tp = tp[~ignored]
        if n_gt == 0:
            out[label] = ClassAP(label, float("nan"), 0, len(dets),
                                 float("nan"), float("nan"), float("nan"), float("nan"))
            continue
        ctp = np.cumsum(tp)
        cfp = np.cumsum(1.0 - tp)
        recall = ctp / n_gt
        precision = ctp / np.maximum(ctp + cfp, 1e-12)
        ap = average_precision(recall, precision) if len(dets) else 0.0
        if len(dets):
            f1 = 2 * precision * recall / np.maximum(precision + recall, 1e-12)
            best = int(np.argmax(f1))
            best_vals = (float(precision[best]), float(recall[best]), float(dets[best][0]))
            final_recall = float(recall[-1])
        else:
            best_vals, final_recall = (0.0, 0.0, float("nan")), 0.0
        out[label] = ClassAP(label, ap, n_gt, len(dets), final_recall, *best_vals)
    return out


def format_table(results: dict[str, ClassAP]) -> str:
    """A plain-text table of :func:`ap_per_class` results."""
    head = (f"{'class':<15} {'AP50':>6} {'GT':>6} {'dets':>6} {'recall':>7} "
            f"{'P@bestF1':>9} {'R@bestF1':>9} {'conf@bestF1':>11}")
    lines = [head, "-" * len(head)]
    for r in results.values():
        lines.append(f"{r.label:<15} {r.ap:>6.3f} {r.n_gt:>6d} {r.n_det:>6d} {r.recall:>7.3f} "
                     f"{r.precision_at_max_f1:>9.3f} {r.recall_at_max_f1:>9.3f} {r.score_at_max_f1:>11.3f}")
    valid = [r.ap for r in results.values() if np.isfinite(r.ap)]
    if valid:
        lines.append(f"{'mAP50':<15} {float(np.mean(valid)):>6.3f}")
    return "\n".join(lines)
