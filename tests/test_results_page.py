"""docs/results.md is what tools/write_results.py makes of the JSON beside it: never edited by hand, never stale."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def _write_results():
    sys.path.insert(0, str(REPO / "tools"))
    try:
        import write_results
    finally:
        sys.path.pop(0)
    return write_results


def test_the_committed_page_matches_its_json():
    proc = subprocess.run([sys.executable, str(REPO / "tools" / "write_results.py"), "--check"], cwd=REPO,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_missing_files_are_listed_and_trials_figures_come_from_their_json(tmp_path):
    wr = _write_results()
    (tmp_path / "trials").mkdir()
    doc = {"command": "waggle trials --n 2", "missions": 2, "succeeded": 1, "success_rate": 0.5,
           "by_phase": {"point": {"ok": 2, "failed": 0}, "triangle": {"ok": 1, "failed": 1}},
           "failures": [{"seed": 7, "phase": "triangle", "reason": "expected x; saw y"}],
           "goal_error_m": {"p50": 0.123, "max": 0.456}, "wall_s": 12.0,
           "stop": {"command_s": {"p50": 0.41, "max": 0.52}, "zero_s": {"p50": 0.0, "max": 0.03}, "met": 1,
                    "robots_that_saw_it": 2}}
    (tmp_path / "trials" / "testbed.json").write_text(json.dumps(doc))
    page = wr.render(tmp_path)
    assert "1 of 2 missions succeeded (rate 0.50)" in page and "p50 0.12 m" in page and "max 0.46 m" in page
    assert "| triangle | 1 | 1 |" in page and "seed 7 in triangle" in page and "command 0.41 s" in page
    assert "## Not measured yet" in page and "docs/eval/report.json" in page  # no eval JSON in tmp_path


def test_a_stopped_trials_batch_is_shown_as_partial(tmp_path):
    wr = _write_results()
    (tmp_path / "trials").mkdir()
    doc = {"command": "waggle trials --n 20", "missions": 3, "succeeded": 3, "success_rate": 1.0, "by_phase": {},
           "failures": [], "goal_error_m": None, "wall_s": 5.0, "seeds": [1, 20], "complete": False}
    (tmp_path / "trials" / "depot.json").write_text(json.dumps(doc))
    assert "Partial: the batch was stopped after 3 of its 20 missions" in wr.render(tmp_path)
    doc["complete"] = True
    (tmp_path / "trials" / "depot.json").write_text(json.dumps(doc))
    assert "Partial" not in wr.render(tmp_path)


def test_the_pointing_table_comes_from_its_json(tmp_path):
    wr = _write_results()
    (tmp_path / "pose").mkdir()
    doc = {"frames": 10, "machine": {"cores": 2},
           "by_human_distance_m": {"4.5": {"position_error_m": [0.1, 0.3, 0.5], "depth_error_m": [-0.2, -0.1, 0.0],
                                           "targets": {"1.2": {"angle_off_deg": [4.0, 9.0, 14.0], "across_m": [0.1]}}}}}
    (tmp_path / "pose" / "pointing_geometry.json").write_text(json.dumps(doc))
    page = wr.render(tmp_path)
    assert "| 4.5 | 0.30 / 0.46 / 0.50 | -0.10 | 9.0 / 14.0 |" in page  # p90 between ranks, as numpy
    assert "pointing_geometry.json" in wr.render(tmp_path / "nothing")  # missing: named with its command
