"""`waggle classify FILE` and the classify service over the in-process bus."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from services.classify import service as classify_service
from services.classify.classifier import load_config
from services.classify.synthetic import synth_trace
from shared import keys
from shared.messages import Classification, GestureTrace, decode, encode
from shared.service import InProcessBus, Service

DATA = Path(__file__).parent / "data" / "traces"

BAD_FILES = {
    "bad_no_header.csv": "missing header",
    "bad_non_numeric.csv": "not a number",
    "bad_nan.csv": "not finite",
    "bad_unsorted.csv": "not sorted",
    "bad_empty.csv": "empty file",
    "bad_header_only.csv": "no samples",
    "bad_json.jsonl": "not valid JSON",
}


@pytest.mark.parametrize("name, problem", sorted(BAD_FILES.items()))
def test_bad_trace_files_give_one_line_and_exit_2(name, problem, capsys):
    assert classify_service.main([str(DATA / name)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and problem in lines[0] and name in lines[0]


def test_missing_file_and_bad_config_exit_2(tmp_path, capsys):
    assert classify_service.main([str(tmp_path / "nope.csv")]) == 2
    assert "cannot read" in capsys.readouterr().err
    cfg = tmp_path / "cfg.json"
    cfg.write_text("{not json")
    assert classify_service.main([str(DATA / "square_noisy.csv"), "--config", str(cfg)]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


@pytest.mark.parametrize("name, shape", [("triangle_noisy.csv", "triangle"), ("square_noisy.csv", "square"),
                                         ("circle_noisy.csv", "circle"), ("triangle_clean.jsonl", "triangle")])
def test_good_files_print_one_json_object(name, shape, capsys):
    assert classify_service.main([str(DATA / name)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["shape"] == shape and out["method"] == "robust"
    assert 0.0 <= out["confidence"] <= 1.0 and 0.0 < out["extent"] <= 1.0


def test_paper_method_and_short_trace(capsys):
    assert classify_service.main([str(DATA / "square_noisy.csv"), "--method", "paper"]) == 0
    out = json.loads(capsys.readouterr().out)
    # the paper's extent is taken on the raw points: outliers widen the box and shrink it
    assert out["method"] == "paper" and 0.0 < out["extent"] < 0.5
    assert classify_service.main([str(DATA / "short.csv")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert (out["shape"], out["confidence"]) == ("unknown", 0.0)


def test_console_script_end_to_end():
    proc = subprocess.run([sys.executable, "-m", "shared.cli", "classify", str(DATA / "bad_unsorted.csv")],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1


def _trace_msg(shape: str, seed: int = 1) -> GestureTrace:
    tr = synth_trace(shape, np.random.default_rng(seed), speed_m_s=0.1)
    return GestureTrace(t=tr.t.tolist(), x=tr.x.tolist(), y=tr.y.tolist(), t_start=float(tr.t[0]),
                        t_end=float(tr.t[-1]), observer_x=1.0, observer_y=2.0, observer_yaw=0.5, stamp=float(tr.t[-1]))


def test_service_says_why_a_trace_is_unknown():
    """An open trace (the last side cut off) comes out unknown with the classifier's reason on the wire."""
    bus = InProcessBus()
    svc = classify_service.ClassifyService(bus.transport(), "package", load_config(), worker="w0")
    whole = _trace_msg("triangle")
    keep = int(0.7 * len(whole.t))  # two sides and a bit: the ends lie far apart
    cut = GestureTrace(t=whole.t[:keep], x=whole.x[:keep], y=whole.y[:keep], t_start=whole.t_start,
                       t_end=whole.t[keep - 1], stamp=whole.t[keep - 1])
    msg = svc.handle(cut)
    assert msg.shape == "unknown" and "not closed" in msg.reason
    assert decode(encode(msg), Classification).reason == msg.reason
    assert svc.handle(whole).reason == ""  # a good trace carries no reason
    svc.close()


def test_service_classifies_traces_and_survives_garbage():
    bus = InProcessBus()
    svc = classify_service.ClassifyService(bus.transport(), "package", load_config(), worker="w0")
    probe = Service(bus.transport(), "package", "probe", worker="p0")
    out = probe.queue(keys.shape("package"), Classification)
    feeder = bus.transport()
    feeder.publish(keys.gesture_trace("package"), b"\x00garbage")
    feeder.publish(keys.gesture_trace("package"), encode(_trace_msg("square")))
    bad = _trace_msg("circle")
    feeder.publish(keys.gesture_trace("package"), encode(bad))
    svc.step()
    got = out.drain()
    assert [m.shape for m in got] == ["square", "circle"]
    assert got[0].trace.observer_yaw == pytest.approx(0.5) and len(got[0].trace.t) > 100
    assert svc.rejects["bad GestureTrace"] == 1
    # a trace whose samples lie outside its own window is refused, not classified
    odd = _trace_msg("triangle")
    odd.t_end = odd.t_start + 1.0  # its samples run on for many seconds
    assert svc.handle(odd) is None and svc.rejects["bad GestureTrace"] == 2
    svc.close()
    probe.close()
