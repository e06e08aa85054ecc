"""services.detect.tools on hand-made frames: no simulator, so a robot's install can run them."""

from __future__ import annotations

import math

import numpy as np

from services.detect.backends import BUILTIN_CLASSES
from services.detect.dataset_io import read_dataset
from services.detect.tools import EVAL_MIN_VISIBLE, TRAIN_MIN_VISIBLE, evaluate, write_dataset
from shared.messages import Box

W, H = 64, 48
FRAMES = [
    (np.full((H, W, 3), 100, np.uint8), [("messenger", 8.0, 4.0, 24.0, 20.0, 1.0),
                                         ("person", 30.0, 10.0, 40.0, 40.0, TRAIN_MIN_VISIBLE / 2)]),
    (np.full((H, W, 3), 50, np.uint8), [("package_robot", 0.0, 0.0, 32.0, 24.0, 0.5)]),
]


def test_write_dataset_labels_the_visible_objects_only(tmp_path, capsys):
    data = write_dataset(tmp_path / "ds", iter(FRAMES), total=len(FRAMES), every=1)
    assert data == tmp_path / "ds" / "obj.data" and data.is_file()
    names, samples = read_dataset(tmp_path / "ds")
    assert names == list(BUILTIN_CLASSES)
    labels = [s.labels for s in samples]
    # the half-hidden person (visible < TRAIN_MIN_VISIBLE) gets no line; YOLO cx, cy, w, h normalised (6 decimals)
    want = [[[0, 16 / W, 12 / H, 16 / W, 16 / H]], [[1, 16 / W, 12 / H, 32 / W, 24 / H]]]
    assert [lab.shape for lab in labels] == [(1, 5), (1, 5)]
    assert all(np.allclose(lab, w, atol=1e-6) for lab, w in zip(labels, want, strict=True))
    out = capsys.readouterr().out
    assert "written 1/2" in out and "written 2/2" in out
    assert "'messenger': 1, 'package_robot': 1, 'person': 0" in out


class _Replay:
    """A 'detector' that returns fixed boxes per call, in order."""

    names = list(BUILTIN_CLASSES)

    def __init__(self, per_frame):
        self.per_frame = iter(per_frame)

    def detect(self, rgb):
        return next(self.per_frame)


def test_evaluate_scores_ap50_and_ignores_difficult_objects():
    frames = [(np.zeros((H, W, 3), np.uint8), [("messenger", 0.0, 0.0, 20.0, 20.0, 1.0),
                                                 ("person", 30.0, 0.0, 50.0, 40.0, EVAL_MIN_VISIBLE / 2)]),
              (np.zeros((H, W, 3), np.uint8), [("messenger", 10.0, 10.0, 30.0, 30.0, 1.0)])]
    found = [[Box(label="messenger", score=0.9, x1=0, y1=0, x2=20, y2=20)],  # hit
             [Box(label="messenger", score=0.8, x1=40, y1=0, x2=60, y2=20)]]  # miss (IoU 0) and a false positive
    result = evaluate(_Replay(found), iter(frames), total=2, every=10)
    assert result["frames"] == 2 and result["ms"].shape == (2,)
    assert math.isclose(result["ap"]["messenger"].ap, 0.5, abs_tol=1e-9)
    # the person is difficult in "ap" (no ground truth left: NaN) and a missed object in "ap_all" (AP 0)
    assert math.isnan(result["ap"]["person"].ap)
    assert result["ap_all"]["person"].ap == 0.0
