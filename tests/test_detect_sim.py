"""The committed builtin model on simulator renders, the YOLO export, and a short training run on tiny data."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from services.detect.backends import BUILTIN_CLASSES, BuiltinDetector
from services.detect.dataset_io import DatasetWriter, read_dataset
from services.detect.postprocess import PostParams, iou_matrix
from services.detect.tools import TRAIN_MIN_VISIBLE
from sim_bridge.detector import EVAL_SEED, export_dataset, scene_frames


def _frames(n, seed):
    return list(scene_frames(n, seed))


def test_builtin_finds_the_messenger_on_fresh_renders():
    det = BuiltinDetector(params=PostParams(conf_threshold=0.3))
    assert tuple(det.names[:3]) == BUILTIN_CLASSES
    hits = total = false_pos = 0
    for rgb, boxes in _frames(24, EVAL_SEED + 5):
        found = [b for b in det.detect(rgb) if b.label == "messenger"]
        pred = np.array([[b.x1, b.y1, b.x2, b.y2] for b in found], float).reshape(-1, 4)
        truth = np.array([b[1:5] for b in boxes if b[0] == "messenger" and b[5] >= 0.3], float).reshape(-1, 4)
        anything = np.array([b[1:5] for b in boxes if b[0] == "messenger"], float).reshape(-1, 4)
        total += len(truth)
        if len(pred) and len(truth):
            hits += int((iou_matrix(truth, pred).max(axis=1) > 0.5).sum())
        if len(pred):  # a box on no messenger at all (a barely visible one is not a false positive)
            best = iou_matrix(pred, anything).max(axis=1) if len(anything) else np.zeros(len(pred))
            false_pos += int((best <= 0.3).sum())
    assert total >= 10, "the scenes should show the messenger"
    assert hits / total >= 0.85, f"found {hits} of {total} messengers with IoU > 0.5"
    assert false_pos <= max(2, total // 10), f"{false_pos} false messenger boxes"


def test_export_dataset_writes_yolo_labels_that_match_the_renders(tmp_path):
    export_dataset(tmp_path / "ds", frames=4, seed=3)
    names, samples = read_dataset(tmp_path / "ds")
    assert names == list(BUILTIN_CLASSES)
    samples = list(samples)
    assert len(samples) == 4
    assert (tmp_path / "ds" / "obj.data").read_text().startswith("classes = 3")
    for sample, (rgb, boxes) in zip(samples, scene_frames(4, 3), strict=True):
        h, w = rgb.shape[:2]
        want = sorted((BUILTIN_CLASSES.index(lab), round((x1 + x2) / 2 / w, 4), round((y2 - y1) / h, 4))
                      for lab, x1, y1, x2, y2, vis in boxes
                      if lab in BUILTIN_CLASSES and x2 > x1 and y2 > y1 and vis >= TRAIN_MIN_VISIBLE)
        got = sorted((int(c), round(cx, 4), round(bh, 4)) for c, cx, _, _, bh in sample.labels)
        assert got == want


@pytest.mark.skipif(importlib.util.find_spec("torch") is None, reason="torch (train extra) not installed")
def test_training_runs_on_a_tiny_yolo_dataset_and_exports_onnx(tmp_path):
    from services.detect.backends import OnnxDetector
    from services.detect.model_def import NetConfig
    from services.detect.train import TrainParams, train

    rng = np.random.default_rng(0)
    writer = DatasetWriter(tmp_path / "ds", ["square"])

    def scene():
        img = rng.integers(60, 140, (96, 128, 3)).astype(np.uint8)
        s = int(rng.integers(20, 40))
        x, y = int(rng.integers(0, 128 - s)), int(rng.integers(0, 96 - s))
        img[y:y + s, x:x + s] = (250, 30, 30)
        return img, [("square", x, y, x + s, y + s)]

    for _ in range(64):
        writer.add(*scene())
    writer.finish()
    cfg = NetConfig(input_w=128, input_h=96, widths=(8, 16, 16, 32, 32), neck=(16, 16, 32))
    report = train(tmp_path / "ds", tmp_path / "m.onnx", cfg,
                   TrainParams(epochs=12, batch=16, max_minutes=1.0, log_every=1000, lr=1e-2, threads=1),
                   progress=lambda s: None)
    losses = [h["loss"] for h in report["history"]]
    assert losses[-1] < 0.5 * losses[0]
    det = OnnxDetector(tmp_path / "m.onnx", params=PostParams(conf_threshold=0.2))
    assert det.names == ["square"] and (det.net_w, det.net_h) == (128, 96)
    hits = 0
    for _ in range(10):
        img, ((_, *box),) = scene()
        found = det.detect(img)
        hits += any(iou_matrix(np.array([box], float), np.array([[b.x1, b.y1, b.x2, b.y2]]))[0, 0] > 0.5 for b in found)
    assert hits >= 6
