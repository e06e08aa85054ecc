"""`waggle plan`: the one-shot planner CLI, and the plan service over the in-process bus and over zenoh."""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time

import cv2
import pytest

from services.plan import service as plan_service
from services.plan.bench import default_map_path
from services.plan.service import PlanService, main
from shared import cli, keys
from shared.maps import load_testbed_map
from shared.messages import (
    BehaviourState,
    Classification,
    Clock,
    CmdVel,
    Goal,
    HumanCommand,
    Odometry,
    TrackEstimate,
    decode,
    encode,
)
from shared.procs import stop_process
from shared.service import InProcessBus


@pytest.fixture
def depot_path():
    path = default_map_path()
    if path is None:
        pytest.skip("team map depot.yaml not found (set WAGGLE_TEAM_SHARED or put the team folder at ../shared)")
    return path


def run_cli(capsys, argv):
    rc = cli.main(["plan", *argv])  # through the real `waggle` dispatcher
    out, err = capsys.readouterr()
    return rc, out, err


def test_cli_plans_on_depot_and_draws(capsys, tmp_path, depot_path):
    png, js = tmp_path / "p.png", tmp_path / "p.json"
    rc, out, err = run_cli(capsys, ["--map", str(depot_path), "--from", "0.7,0.6", "--to", "29.8,14.7",
                                    "--png", str(png), "--json", str(js)])
    assert rc == 0, err
    lines = out.strip().splitlines()
    assert len(lines) == 1
    summary = json.loads(lines[0])
    assert summary["status"] == "ok"
    assert {"status", "length_m", "cells_expanded", "waypoints", "plan_ms", "costmap_ms"} <= set(summary)
    assert summary["length_m"] > math.dist((0.7, 0.6), (29.8, 14.7))
    assert 2 <= summary["waypoints"] <= 10
    img = cv2.imread(str(png))
    assert img is not None and img.shape[0] > 300 and img.shape[1] > 600
    full = json.loads(js.read_text())
    assert full["path"][0] == pytest.approx([0.7, 0.6], abs=0.026)  # the start cell's centre
    assert full["path"][-1] == pytest.approx([29.8, 14.7], abs=0.026)
    assert full["waypoints_xy"][0] == full["path"][0] and full["waypoints_xy"][-1] == full["path"][-1]


def test_cli_on_the_builtin_testbed(capsys):
    rc, out, _ = run_cli(capsys, ["--map", "testbed", "--from", "1,3", "--to", "13,4"])
    assert rc == 0 and json.loads(out)["status"] == "ok"
    # The conveyor along the north wall is an obstacle.
    rc, out, err = run_cli(capsys, ["--map", "testbed", "--from", "1,3", "--to", "7.5,5.3"])
    assert rc == 2 and json.loads(out)["status"] == "invalid"
    assert len(err.strip().splitlines()) == 1 and "inside an obstacle" in err


@pytest.mark.parametrize("to, words", [("nan,3", "not finite"), ("500,3", "off the map")])
def test_cli_invalid_goal_is_one_line_and_exit_2(capsys, to, words):
    rc, out, err = run_cli(capsys, ["--map", "testbed", "--from", "1,3", "--to", to])
    assert rc == 2
    assert json.loads(out)["status"] == "invalid"
    assert len(err.strip().splitlines()) == 1 and words in err


def test_cli_unreachable_exit_1(capsys, tmp_path):
    # A map file made here: a wall splits it.
    import numpy as np

    img = np.full((40, 60), 254, dtype=np.uint8)
    img[:, 30] = 0
    cv2.imwrite(str(tmp_path / "split.pgm"), img)
    (tmp_path / "split.yaml").write_text("image: split.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 0\n"
                                         "occupied_thresh: 0.65\nfree_thresh: 0.25\n")
    rc, out, _ = run_cli(capsys, ["--map", str(tmp_path / "split.yaml"), "--from", "1,2", "--to", "5,2"])
    assert rc == 1 and json.loads(out)["status"] == "unreachable"


@pytest.mark.parametrize("argv, words", [
    (["--map", "/no/such/map.yaml", "--from", "1,1", "--to", "2,2"], "/no/such/map.yaml"),
    (["--map", "testbed", "--from", "1", "--to", "2,2"], "--from"),
    (["--map", "testbed", "--from", "1,1", "--to", "a,b"], "--to"),
    (["--map", "testbed", "--from", "1,1", "--to", "2,2", "--radius", "-1"], "--radius"),
    (["--from", "1,1", "--to", "2,2"], "--map"),
])
def test_cli_bad_input_is_one_line_and_exit_2(capsys, argv, words):
    rc, out, err = run_cli(capsys, argv)
    assert rc == 2
    assert out == ""
    assert len(err.strip().splitlines()) == 1 and words in err


def test_cli_malformed_map_names_file_and_field(capsys, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("image: x.pgm\nresolution: -0.05\norigin: [0, 0, 0]\noccupied_thresh: 0.65\nfree_thresh: 0.25\n")
    rc, _, err = run_cli(capsys, ["--map", str(bad), "--from", "1,1", "--to", "2,2"])
    assert rc == 2 and "bad.yaml" in err and "resolution" in err and len(err.strip().splitlines()) == 1
    (tmp_path / "img.yaml").write_text("image: missing.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n"
                                       "occupied_thresh: 0.65\nfree_thresh: 0.25\n")
    rc, _, err = run_cli(capsys, ["--map", str(tmp_path / "img.yaml"), "--from", "1,1", "--to", "2,2"])
    assert rc == 2 and "missing.pgm" in err


# ------------------------------------------------------------------ service, in process


class Harness:
    def __init__(self):
        self.bus = InProcessBus()
        self.svc = PlanService(self.bus.transport(), "pkg", load_testbed_map(),
                               plan_service.BehaviourParams(start_pose=(2.0, 3.0, 0.0)), worker="w0")
        self.io = self.bus.transport()
        self.cmds: list[CmdVel] = []
        self.states: list[BehaviourState] = []
        self.io.subscribe(keys.cmd_vel("pkg"), lambda k, p: self.cmds.append(decode(p, CmdVel)))
        self.io.subscribe(keys.behaviour_state("pkg"), lambda k, p: self.states.append(decode(p, BehaviourState)))

    def send(self, key, msg):
        self.io.publish(key, encode(msg))

    def at(self, t, odom_v=0.0):
        self.send(keys.clock("pkg"), Clock(stamp=t))
        self.send(keys.odom("pkg"), Odometry(x=0.0, linear=odom_v, stamp=t))
        self.svc.step()


def test_service_goal_to_cmd_vel_and_emergency_stop():
    h = Harness()
    h.at(0.0)
    assert h.states[-1].state == "idle" and h.cmds == []  # idle: the base is left alone
    h.send(keys.goal("pkg"), Goal(x=10.0, y=3.0, stamp=0.05))
    h.at(0.1)
    assert h.states[-1].state == "going_to_goal" and h.cmds[-1].linear > 0.0
    n = len(h.cmds)
    h.at(0.12)  # less than a control period later: no new command
    assert len(h.cmds) == n
    h.send(keys.human_command("pkg"), HumanCommand(command="stop", confidence=0.9, stamp=0.13))
    h.at(0.13)  # a stop is acted on at once, not at the next tick
    assert len(h.cmds) == n + 1
    assert h.cmds[-1].emergency and h.cmds[-1].linear == 0.0 and h.states[-1].state == "stopped"
    h.send(keys.goal("pkg"), Goal(x=12.0, y=3.0, stamp=0.2))
    h.at(0.3)
    assert h.states[-1].state == "stopped" and h.cmds[-1].emergency


def test_service_survives_bad_input():
    h = Harness()
    h.at(0.0)
    for key in (keys.goal("pkg"), keys.shape("pkg"), keys.human_command("pkg"), keys.track_estimate("pkg")):
        h.io.publish(key, b"\x93garbage")
    h.io.publish(keys.goal("pkg"), encode(Classification(shape="circle", confidence=0.9)))  # wrong type
    h.send(keys.track_estimate("pkg"), TrackEstimate(label="person", x=1.0, map_x=math.nan, stamp=0.05))
    h.at(0.1)
    assert h.states[-1].state == "idle" and h.cmds == []  # nothing moved
    assert sum(h.svc.rejects.values()) == 5
    h.send(keys.human_command("pkg"), HumanCommand(command="go_to", confidence=0.9, target_x=math.nan, stamp=0.1))
    h.svc.step()
    assert h.svc.rejects["bad HumanCommand"] == 2
    h.io.publish(keys.odom("pkg"), b"\x93garbage")  # odometry is a latest-value slot: bad newest sample
    h.svc.step()
    assert h.svc.rejects["bad Odometry"] == 1
    # An unreachable/invalid goal: no motion, clear status.
    h.send(keys.goal("pkg"), Goal(x=7.5, y=5.3, stamp=0.15))  # on the conveyor
    h.at(0.2)
    assert h.cmds == [] and "inside an obstacle" in h.states[-1].detail
    h.svc.close()


def test_service_cli_rejects_bad_flags(capsys):
    assert main(["--robot", "pkg", "--pose", "1,2"]) == 2
    assert "--pose" in capsys.readouterr().err
    assert main(["--robot", "pkg", "--map", "/no/map.yaml"]) == 2
    assert "/no/map.yaml" in capsys.readouterr().err
    assert main([]) == 2


# ------------------------------------------------------------------ service, as a process over zenoh


def test_service_process_starts_and_stops_on_sigterm(free_port):
    proc = subprocess.Popen([sys.executable, "-m", "shared.cli", "plan", "--robot", "pkg", "--map", "testbed",
                             "--listen", f"tcp/127.0.0.1:{free_port}", "--no-multicast"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 20.0
        lines = []
        while time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.2)
            # The service logs "plan up for robot pkg" once it runs; poll stderr without blocking forever.
            import select

            ready, _, _ = select.select([proc.stderr], [], [], 0.1)
            if ready:
                lines.append(proc.stderr.readline())
                if any("plan up for robot pkg" in line for line in lines):
                    break
        assert any("plan up for robot pkg" in line for line in lines), lines
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=10) == 0
    finally:
        stop_process(proc, grace_s=5.0)


def test_service_follows_a_box_when_there_is_no_depth():
    from shared.camera import intrinsics_from_fov
    from shared.messages import Box, Detections

    h = Harness()
    h.at(0.0)
    h.send(keys.human_command("pkg"), HumanCommand(command="follow_me", confidence=0.9, stamp=0.05))
    person = Box(label="person", score=0.9, x1=300.0, y1=0.0, x2=340.0, y2=188.0)  # feet at about 6 m, head cut
    h.send(keys.detections("pkg"), Detections(width=640, height=480, boxes=[person], stamp=0.05, frame_stamp=0.05))
    h.at(0.1)
    assert h.svc.rejects["Detections before CameraInfo"] == 1 and h.cmds[-1].linear == 0.0
    info = intrinsics_from_fov(640, 480, 69.4, mount_height_m=0.9, tilt_down_rad=math.radians(15), mount_x_m=0.1)
    info.stamp = 0.15
    h.send(keys.camera_info("pkg"), info)
    h.send(keys.detections("pkg"), Detections(width=640, height=480, boxes=[person], stamp=0.15, frame_stamp=0.15))
    h.at(0.2)
    assert h.states[-1].state == "following_human" and "(box;" in h.states[-1].detail
    assert h.cmds[-1].linear > 0.0  # the person is farther than the set distance
    h.send(keys.detections("pkg"), Detections(width=320, height=240, boxes=[person], stamp=0.25, frame_stamp=0.25))
    h.at(0.3)
    assert h.svc.rejects["bad Detections"] == 1


def test_bench_script_runs(capsys, depot_path, tmp_path):
    from services.plan import bench

    out_json = tmp_path / "plan.json"
    assert bench.main(["--map", str(depot_path), "--runs", "1", "--pairs", "1", "--json", str(out_json)]) == 0
    out = capsys.readouterr().out
    assert out.count(" corner ") == 2 and out.count(" random ") == 1 and "python A*" in out and "DWA step" in out
    doc = json.loads(out_json.read_text())
    assert {"costmap_ms", "plan_ms", "plan_length_m", "dwa_step_ms", "load_average"} <= set(doc)
    assert [p["kind"] for p in doc["pairs"]] == ["corner", "corner", "random"]
    for pair in doc["pairs"]:
        assert pair["status"] == "ok" and pair["waypoints"] >= 2
        assert pair["length_m"] <= pair["grid_length_m"] + 1e-3 and pair["grid_length_m"] == pair["python_length_m"]


def test_waggle_bench_plan_passes_its_options_and_a_bad_map_exits_2(capsys):
    from shared import bench

    assert bench.main(["plan", "--map", "/no/such.yaml"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("bench plan: bad map:") and "/no/such.yaml" in err[0]
    with pytest.raises(SystemExit) as info:
        bench.main(["plan", "render", "--map", "testbed"])  # options need exactly one benchmark
    assert info.value.code == 2


def test_service_sends_one_zero_command_when_it_lets_go():
    h = Harness()
    h.at(0.0)
    h.send(keys.human_command("pkg"), HumanCommand(command="follow_me", confidence=0.9, stamp=0.05))
    h.at(0.1)
    h.at(0.2)
    assert h.states[-1].state == "following_human" and len(h.cmds) == 2  # in control: a command every tick
    h.svc.behaviour._enter("idle", "test: let go", 0.25)
    h.at(0.3)
    h.at(0.4)
    h.at(0.5)
    assert len(h.cmds) == 3 and (h.cmds[-1].linear, h.cmds[-1].angular) == (0.0, 0.0)  # one zero, then silence


def test_messenger_role_never_drives_but_enforces_the_stop():
    from shared.messages import GestureProgress

    bus = InProcessBus()
    svc = PlanService(bus.transport(), "messenger", load_testbed_map(), role="messenger", worker="w")
    io = bus.transport()
    cmds, states = [], []
    io.subscribe(keys.cmd_vel("messenger"), lambda k, p: cmds.append(decode(p, CmdVel)))
    io.subscribe(keys.behaviour_state("messenger"), lambda k, p: states.append(decode(p, BehaviourState)))

    def at(t, *msgs):
        for key, msg in msgs:
            io.publish(key, encode(msg))
        io.publish(keys.clock("messenger"), encode(Clock(stamp=t)))
        svc.step()

    at(0.0)
    at(0.1, (keys.human_command("messenger"), HumanCommand(command="go_to", confidence=0.9, target_x=8.0,
                                                           target_y=2.0, stamp=0.1)))
    assert states[-1].state == "approaching"
    at(0.2, (keys.gesture_progress("messenger"), GestureProgress(shape="triangle", phase="side1", fraction=0.2)))
    assert states[-1].state == "drawing" and cmds == []  # the dance service drives, not plan
    at(0.3, (keys.human_command("messenger"), HumanCommand(command="stop", confidence=0.9, stamp=0.3)))
    at(0.4)
    assert states[-1].state == "stopped" and len(cmds) == 2 and all(c.emergency for c in cmds)
    at(0.5, (keys.gesture_progress("messenger"), GestureProgress(shape="triangle", phase="aborted", aborted=True)))
    assert states[-1].state == "stopped"
    at(0.6, (keys.human_command("messenger"), HumanCommand(command="follow_me", confidence=0.9, stamp=0.6)))
    n = len(cmds)
    at(0.7)
    assert states[-1].state == "approaching" and len(cmds) == n  # back to the dance service
    svc.close()
    assert plan_service.default_role("messenger") == "messenger"
    assert plan_service.default_role("package") == "package"
