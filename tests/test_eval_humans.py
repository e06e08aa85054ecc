"""``waggle eval --humans``: random people read under MediaPipe's envelope (sim_bridge.evaluation.humans)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sim_bridge.evaluation import humans as eh
from sim_bridge.evaluation.cli import main


def test_a_person_facing_the_camera_in_its_envelope_is_read_and_one_turned_away_is_not():
    params = eh.HumansParams(occluded_share=0.0, distances_m=(4.5, 4.6), heights_m=(1.75, 1.75))
    # the draw's turn is random: find seeds where she faces the camera and where she turns her back
    front = back = None
    for i in range(200):
        r = eh.one_person(np.random.default_rng([7, i]), "package", "stop_crossed", params)
        if abs(r["turn_deg"]) < 20 and front is None:
            front = r
        if abs(r["turn_deg"]) > 150 and back is None:
            back = r
        if front and back:
            break
    assert front["read"] and front["wrong"] == [] and 0.0 < front["latency_s"] < 1.0
    assert not back["read"] and back["frames_seen"] == 0 and back["misses"].get("turned_away", 0) > 0


def test_near_the_package_robot_her_face_is_cut_and_nothing_is_read():
    params = eh.HumansParams(occluded_share=0.0, distances_m=(2.0, 2.2), heights_m=(1.75, 1.75))
    r = eh.one_person(np.random.default_rng(3), "package", "stop_crossed", params)
    assert not r["read"] and r["frames_seen"] == 0 and r["misses"].get("face_cut", 0) > 0


def test_the_floor_target_of_a_pointing_arm():
    pts = np.zeros((33, 3))
    pts[12] = (0.0, 0.0, 1.4)  # right shoulder
    pts[16] = (0.6, 0.0, 1.1)  # right wrist: down 0.3 over 0.6 forward -> the floor 2.8 m ahead
    assert eh._floor_target(pts, "right") == pytest.approx((2.8, 0.0))
    pts[16] = (0.6, 0.0, 1.5)
    assert eh._floor_target(pts, "right") is None  # pointing up


def test_eval_humans_writes_its_json_and_no_wrong_stop_or_go_to(tmp_path, capsys):
    out = tmp_path / "h.json"
    assert main(["--humans", "--people", "48", "--split", "development", "--json", str(out), "--no-progress"]) == 0
    doc = json.loads(out.read_text())
    s = doc["summary"]
    assert s["people"] == 48 == len(doc["people"]) and doc["settings"]["seed"] == eh.SEEDS["development"]
    assert s["wrong_stop"] == 0 and s["wrong_go_to"] == 0
    assert 0 < s["read"] <= s["with_a_command"]
    assert s["by_facing"]["back"]["read"] == 0  # nobody reads a face turned away
    assert sum(v["people"] for v in s["by_robot"].values()) == 48
    assert "read robot" in capsys.readouterr().out
    assert main(["--humans", "--people", "0"]) == 2
