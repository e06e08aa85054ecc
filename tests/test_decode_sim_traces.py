"""Regression on traces recorded from the simulator pipeline (tests/data/traces/sim).

Recorded with ``python -m sim_bridge.checks.decode_capture_sim tests/data/traces/sim --seed 5`` (rendered depth,
ground-truth boxes, Kalman track, segmentation; 15 Hz camera). Each ``.json`` holds the case: intended
shape, θ and speed, the segment window and the observer pose.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from services.classify.classifier import classify, classify_paper, load_config
from services.classify.trace_io import read_trace
from services.decode.decoder import DecodeParams, decode_arrays, theta_paper
from shared import equations
from shared.gesture_code import GestureCode

SIM = Path(__file__).parent / "data" / "traces" / "sim"
FILES = sorted(SIM.glob("*.csv"))
pytestmark = pytest.mark.skipif(len(FILES) < 10, reason="recorded simulator traces missing")


def _load(path):
    t, x, y = read_trace(path)
    return t, x, y, json.loads(path.with_suffix(".json").read_text())


def test_recorded_shapes_are_classified():
    cfg = load_config()
    robust = paper = 0
    for path in FILES:
        t, x, y, meta = _load(path)
        r = classify(t, x, y, cfg)
        robust += r.shape == meta["shape"]
        paper += classify_paper(t, x, y, cfg.paper).shape == meta["shape"]
    assert robust == len(FILES)
    assert paper < robust


def test_recorded_triangles_decode_theta_and_duration():
    code = GestureCode()
    e_fit, e_paper, e_t = [], [], []
    for path in FILES:
        t, x, y, meta = _load(path)
        if meta["shape"] != "triangle":
            continue
        d = decode_arrays(t, x, y, meta["t_start"], meta["t_end"], code,
                          DecodeParams(theta_method="fit", duration_method="motion"), *meta["observer"])
        th = math.radians(meta["theta_deg"])
        e_fit.append(float(equations.angle_errors_deg(d.theta_rad, th)))
        e_paper.append(float(equations.angle_errors_deg(theta_paper(x, y), th)))
        e_t.append(d.duration_s - float(equations.triangle_duration_s(meta["speed_m_s"])))
        assert d.duration_method == "motion" and math.isfinite(d.goal_x)
    assert len(e_fit) >= 10
    # the messenger's own odometry error (about 1.4 deg RMS, sim_bridge.checks.dance_sim_check) is included
    assert equations.rmse(e_fit) < 1.6 and equations.rmse(e_paper) < 1.6
    assert equations.rmse(e_t) < 0.2 and abs(np.mean(e_t)) < 0.1
