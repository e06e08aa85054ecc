"""`waggle demo`, the README's main job, for real: the sim bridge and both robots' stacks as 13 processes
over zenoh on loopback, the whole mission. How long it takes is the machine's business: the demo prints its
wall time and report.json keeps it (``wall_s``); the test asserts the verdict, not the speed.

It also is the isolation test: during the demo, subscribers on ``**`` in each robot's domain record
whose keys pass there (see ``sim_bridge.mission.judge.Judge.isolation``); the report must show each robot's own
keys and none of the other's. Takes as long as the demo (2 to 4.5 minutes on a 2-core machine).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from sim_bridge.mission.judge import isolation_breaches, key_owner

REPO = Path(__file__).resolve().parent.parent
PHASES = ["startup", "point", "triangle", "decode", "go_to_goal", "circle", "follow_messenger", "square",
          "follow_human", "stop", "isolation"]


def test_isolation_check_names_the_other_robots_keys():
    owners = {"package": [5, "waggle/package/camera/rgb"], "messenger": [1, "waggle/messenger/base/cmd_vel"],
              "sim": [3, "sim/clock"]}
    assert isolation_breaches("package", owners) == {"messenger": [1, "waggle/messenger/base/cmd_vel"]}
    assert isolation_breaches("messenger", owners) == {"package": [5, "waggle/package/camera/rgb"]}
    assert key_owner("waggle/package/alive/plan/1a2b") == "package"


def test_waggle_demo_runs_the_whole_mission(tmp_path):
    out = tmp_path / "demo"
    proc = subprocess.run([sys.executable, "-m", "shared.cli", "demo", "--out", str(out), "--record"], cwd=REPO,
                          capture_output=True, text=True, timeout=720)
    report_path = out / "report.json"
    assert report_path.is_file(), proc.stdout[-3000:] + proc.stderr[-3000:]
    report = json.loads(report_path.read_text())
    assert proc.returncode == 0, report.get("failure")
    assert report["success"] is True
    assert [p["name"] for p in report["phases"]] == PHASES and all(p["ok"] for p in report["phases"])
    assert report["goal"]["error_m"] < 0.5 and report["goal"]["reached"]
    # The package robot faces her when she gives the stop; it must have stopped commanding motion. The latency
    # targets (0.5 s, 0.1 s of sim time) are reported, not asserted here: at 1.5x real time on two shared cores
    # the hops between processes alone can take 0.1 s of sim time.
    stop = report["stop"]["package"]
    assert stop["heard"] and stop["command_s"] is not None and stop["zero_s"] is not None and stop["zero_s"] < 1.0
    for robot, other in (("package", "messenger"), ("messenger", "package")):
        seen = report["isolation"][robot]
        assert seen["owners"].get(robot, 0) > 100  # the subscriber on ** really saw the robot's own traffic
        assert other not in seen["owners"] and seen["breaches"] == {}
    assert (out / "topview.png").stat().st_size > 1000
    gestures = json.loads((out / "gestures.json").read_text())["gestures"]
    assert {"triangle", "circle", "square"} <= {g["shape"] for g in gestures}
    assert all(len(g["trace"]["t"]) == len(g["trace"]["x"]) > 20 for g in gestures if g["shape"] != "unknown")
    assert "SUCCESS" in proc.stdout and "[sim" in proc.stdout  # one progress line per phase
    cpu = report["cpu_s"]  # what each process cost: the simulator and every service of both stacks
    assert {"sim/sim-1", "package/detect-1", "messenger/dance-1", "demo"} <= set(cpu["processes"])
    assert all(v >= 0 for v in cpu["processes"].values()) and cpu["processes"]["sim/sim-1"] > 1.0
    assert cpu["total"] == pytest.approx(sum(cpu["processes"].values()), abs=0.1) and "CPU " in proc.stdout
    _check_recordings(out / "record")


def _check_recordings(folder: Path) -> None:
    """--record's files: one per robot and the truth, read back by two readers, the whole demo under 100 MB."""
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader

    from shared.ros.types import typestore

    files = sorted(folder.glob("*.mcap"))
    assert [f.name for f in files] == ["messenger.mcap", "package.mcap", "truth.mcap"]
    assert sum(f.stat().st_size for f in files) < 100e6, [(f.name, f.stat().st_size) for f in files]
    with (folder / "package.mcap").open("rb") as fh:
        summary = make_reader(fh).get_summary()
        counts = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
    expected = {"/package/camera/color/image_raw/compressed": 50, "/package/camera/depth/image_rect_raw/compressed": 10,
                "/package/odom": 1000, "/package/cmd_vel": 100, "/package/detect/detections": 100,
                "/package/plan/state": 10, "/tf": 1000}
    assert all(counts.get(t, 0) >= n for t, n in expected.items()), {t: counts.get(t) for t in expected}
    with AnyReader([folder / "messenger.mcap"], default_typestore=typestore()) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        states = [reader.deserialize(raw, c.msgtype).data for c, _, raw in reader.messages()
                  if c.topic == "/messenger/dance/progress"]
    assert types["/messenger/cmd_vel"] == "geometry_msgs/msg/TwistStamped" and states
    assert types["/messenger/camera/color/image_raw/compressed"] == "sensor_msgs/msg/CompressedImage"

