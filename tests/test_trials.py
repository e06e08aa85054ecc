"""waggle trials: random missions placed by rules, run in lock-step on the real services, tallied."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sim_bridge.mission import walks
from sim_bridge.trials.placement import PlacementError, PlacementParams, place_mission
from sim_bridge.trials.runner import MapContext, tally

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def testbed():
    return MapContext("builtin:testbed")


@pytest.mark.parametrize("seed", [11, 12, 13, 14])
def test_a_placement_keeps_every_rule(testbed, seed):
    p = PlacementParams()
    got = place_mission(np.random.default_rng(seed), testbed.static, testbed.clearance, testbed.reachable,
                        testbed.code, testbed.arm_offsets, testbed.stations, p)
    pkg, msg, hum, goal = got["package"], got["messenger"], got["human"], got["destination"]
    assert p.messenger_distance_m[0] <= math.dist(pkg[:2], msg[:2]) <= p.messenger_distance_m[1]
    assert p.human_distance_m[0] <= math.dist(msg[:2], hum[:2]) <= p.human_distance_m[1]
    assert math.dist(pkg[:2], hum[:2]) >= walks.SPOT_ROBOT_CLEARANCE_M  # she does not stand against it
    to_human = math.atan2(hum[1] - msg[1], hum[0] - msg[0])
    assert abs(math.remainder(msg[2] - to_human, 2 * math.pi)) <= math.radians(p.facing_noise_deg) + 1e-9
    assert got["station"] in testbed.stations and tuple(testbed.stations[got["station"]][:2]) == goal
    r = math.dist(pkg[:2], goal)
    assert testbed.code.r_min_m < r < testbed.code.d_max_m and testbed.reachable(pkg[:2], goal)
    assert sorted(got["order"]) == ["follow_me", "follow_messenger", "go_to"]
    again = place_mission(np.random.default_rng(seed), testbed.static, testbed.clearance, testbed.reachable,
                          testbed.code, testbed.arm_offsets, testbed.stations, p)
    assert again == got  # a mission is reproduced by its seed


@pytest.mark.parametrize("theta_deg", [-110.0, 0.0, 70.0])
def test_a_direction_case_puts_the_destination_at_theta_and_r_from_the_package_robot(testbed, theta_deg):
    got = place_mission(np.random.default_rng(5), testbed.static, testbed.clearance, testbed.reachable,
                        testbed.code, testbed.arm_offsets, testbed.stations, PlacementParams(),
                        aim=(math.radians(theta_deg), 4.0))
    pkg, msg, goal = got["package"], got["messenger"], got["destination"]
    assert math.dist(pkg[:2], goal) == pytest.approx(4.0)
    to_messenger = math.atan2(msg[1] - pkg[1], msg[0] - pkg[0])
    to_goal = math.atan2(goal[1] - pkg[1], goal[0] - pkg[0])
    assert math.degrees(math.remainder(to_goal - to_messenger, 2 * math.pi)) == pytest.approx(theta_deg)
    assert got["station"] is None  # a target to decode: it may lie beyond the walls


def test_a_map_without_room_says_which_rule_failed(testbed):
    tight = PlacementParams(messenger_distance_m=(20.0, 25.0), max_draws=50)  # farther than the hall is long
    with pytest.raises(PlacementError, match="messenger: free, with a path to the package robot"):
        place_mission(np.random.default_rng(0), testbed.static, testbed.clearance, testbed.reachable,
                      testbed.code, testbed.arm_offsets, testbed.stations, tight)


def test_tally_counts_phases_failures_and_goal_errors():
    recs = [{"seed": 1, "success": True, "phase": None, "reason": "", "goal_error_m": 0.2,
             "phases": [{"name": "point", "ok": True}], "stop": {},
             "contacts": {"package": {"messenger": 2, "map": 1}, "messenger": {"package": 2}}},
            {"seed": 4, "success": True, "phase": None, "reason": "", "goal_error_m": 0.4,
             "phases": [], "stop": {}, "contacts": {"messenger": {"map": 3, "boundary": 1}}},
            {"seed": 2, "success": False, "phase": "point", "reason": "expected a; saw b", "goal_error_m": None,
             "phases": [{"name": "point", "ok": False}], "stop": {}},
            {"seed": 3, "success": False, "phase": "placement", "reason": "no room", "wall_s": 0.0}]
    t = tally(recs)
    assert (t["missions"], t["succeeded"], t["success_rate"]) == (4, 2, 0.5)
    assert t["by_phase"] == {"point": {"ok": 1, "failed": 1}, "placement": {"ok": 0, "failed": 1}}
    assert [f["seed"] for f in t["failures"]] == [2, 3] and t["goal_error_m"] == {"p50": 0.3, "max": 0.4}
    assert t["robot_or_person_contact_seeds"] == [1]  # a robot touching a wall is not counted


def test_bad_options_exit_2_with_one_line(tmp_path):
    for argv, needle in ((["--map", str(tmp_path / "nope.yaml")], "no such map file"), (["--n", "0"], "--n")):
        proc = subprocess.run([sys.executable, "-m", "shared.cli", "trials", *argv], cwd=REPO, capture_output=True,
                              text=True, timeout=120)
        assert proc.returncode == 2 and needle in proc.stderr and "Traceback" not in proc.stderr


def test_the_demo_mission_in_lock_step_succeeds(tmp_path):
    """The default demo mission on the real services in one process (about 2-4 minutes of CPU)."""
    from sim_bridge.mission.inprocess import run_mission

    report = run_mission(None, tmp_path)
    assert report["success"], report.get("failure")
    assert [p["name"] for p in report["phases"]][-1] == "stop" and report["goal"]["error_m"] < 0.5
    assert report["step_errors"] == {}
    assert report["stop"]["package"]["heard"] and report["stop"]["package"]["zero_s"] <= 0.1
    written = json.loads((tmp_path / "report.json").read_text())
    assert written["success"] and (tmp_path / "topview.png").stat().st_size > 1000


def test_the_json_is_rewritten_after_each_mission_and_a_stopped_batch_keeps_its_missions(tmp_path, monkeypatch):
    from sim_bridge.trials import cli

    monkeypatch.setattr(cli, "_init", lambda map_ref: None)  # no map context: the missions are stand-ins
    out = tmp_path / "t.json"
    seen_before = []

    def run(job):
        seed = job[0]
        if out.is_file():  # what a reader finds on disk while this mission runs
            seen_before.append(json.loads(out.read_text()))
        if seed == 7:
            raise KeyboardInterrupt  # the user stops the batch during its third mission
        return {"seed": seed, "success": seed == 5, "phase": None if seed == 5 else "decode",
                "reason": "" if seed == 5 else "0.8 m off", "phases": [], "wall_s": 1.0}

    monkeypatch.setattr(cli, "_run", run)
    assert cli.main(["--map", "testbed", "--n", "4", "--seed", "5", "--json", str(out)]) == 130
    assert [len(d["records"]) for d in seen_before] == [1, 2]
    assert all(d["complete"] is False for d in seen_before)
    doc = json.loads(out.read_text())
    assert doc["complete"] is False and doc["missions"] == 2 and doc["succeeded"] == 1
    assert [r["seed"] for r in doc["records"]] == [5, 6]
    assert not (tmp_path / "t.json.part").exists()
