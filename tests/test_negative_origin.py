"""Maps may have any origin: the shipped testbed moved 20 m west and 10 m south, so every pose is negative.

Options that take a point or a pose (``--pose -17.5,-7,0``, ``--from -17.5,-7``) must read them as values, and
the whole mission must run there as it does on the original (``waggle demo`` end to end, about 2.5 minutes).
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import yaml

from sim_bridge.static import TESTBED_STATIONS

REPO = Path(__file__).resolve().parent.parent
SHIFT = (-20.0, -10.0)  # [m] added to every x, y of the testbed


def _moved(x: float, y: float) -> list[float]:
    return [round(x + SHIFT[0], 3), round(y + SHIFT[1], 3)]


def shifted_testbed(folder: Path) -> Path:
    """The shipped testbed map file with its origin moved by SHIFT; returns the new YAML's path."""
    source = REPO / "shared" / "maps_data" / "testbed.yaml"
    meta = yaml.safe_load(source.read_text())
    shutil.copy(source.with_name(meta["image"]), folder / meta["image"])
    meta["origin"] = [*_moved(*meta["origin"][:2]), 0.0]
    path = folder / "testbed_shifted.yaml"
    path.write_text(yaml.safe_dump(meta))
    return path


def test_waggle_plan_takes_negative_points_on_a_map_with_a_negative_origin(tmp_path):
    map_yaml = shifted_testbed(tmp_path)
    start, goal = _moved(*TESTBED_STATIONS["package_dock"][:2]), _moved(*TESTBED_STATIONS["pick_to_light"][:2])
    proc = subprocess.run([sys.executable, "-m", "shared.cli", "plan", "--map", str(map_yaml),
                           "--from", f"{start[0]},{start[1]}", "--to", f"{goal[0]},{goal[1]}"],
                          cwd=REPO, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = json.loads(proc.stdout)
    assert summary["status"] == "ok", summary
    assert math.dist(start, goal) <= summary["length_m"] < 1.3 * math.dist(start, goal)
    # The unshifted goal lies outside the moved map: the origin is honoured, not ignored.
    original = TESTBED_STATIONS["pick_to_light"][:2]
    proc = subprocess.run([sys.executable, "-m", "shared.cli", "plan", "--map", str(map_yaml),
                           "--from", f"{start[0]},{start[1]}", "--to", f"{original[0]},{original[1]}"],
                          cwd=REPO, capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0 and json.loads(proc.stdout)["status"] != "ok"


def negative_mission(folder: Path) -> Path:
    """The default demo mission (sim_bridge/scenarios/mission.yaml) moved onto the shifted map."""
    data = yaml.safe_load((REPO / "sim_bridge" / "scenarios" / "mission.yaml").read_text())
    data["name"] = "mission_negative"
    data["map"] = str(shifted_testbed(folder))
    data["wall_height_m"] = 2.5
    data["stations"] = {name: [*_moved(x, y), math.degrees(yaw)] for name, (x, y, yaw) in TESTBED_STATIONS.items()}
    for body in data["robots"] + data["humans"]:
        body["pose"] = [*_moved(*body["pose"][:2]), body["pose"][2]]
    data["mission"]["walk_to"] = _moved(*data["mission"]["walk_to"])
    path = folder / "mission_negative.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_the_demo_mission_runs_where_every_coordinate_is_negative(tmp_path):
    scenario, out = negative_mission(tmp_path), tmp_path / "demo"
    proc = subprocess.run([sys.executable, "-m", "shared.cli", "demo", "--scenario", str(scenario), "--out", str(out)],
                          cwd=REPO, capture_output=True, text=True, timeout=720)
    report_path = out / "report.json"
    assert report_path.is_file(), proc.stdout[-3000:] + proc.stderr[-3000:]
    report = json.loads(report_path.read_text())
    assert proc.returncode == 0 and report["success"] is True, report.get("failure")
    assert report["goal"]["error_m"] < 0.5 and report["goal"]["reached"]
    assert all(v < 0 for v in report["goal"]["intended"][:2])
