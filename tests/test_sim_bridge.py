"""The bridge: output schedule, commands over a transport, bad input, and zenoh domain isolation."""

from __future__ import annotations

import json
import threading
import time

import pytest

from shared import keys
from shared.messages import CmdVel, Detections, Image, Odometry, PoseLandmarks, SimPoses, decode, encode
from shared.service import InProcessBus
from sim_bridge.bridge import TRUTH_DOMAIN, Bridge, CoreParams, SimCore, domain_endpoints
from sim_bridge.world import World
from tests.conftest import pick_free_port

SMALL_CAM = {"width": 160, "height": 120}
SCENARIO = {
    "seed": 5,
    # the package robot's camera at its full 640x480: at 160x120 a person 5 m away is too few pixels for MediaPipe
    # (sim_bridge.landmark_envelope), and it is to see alice's landmarks
    "robots": [{"name": "package", "kind": "package", "pose": [3.0, 3.0, 0]},
               {"name": "messenger", "kind": "messenger", "pose": [5.5, 3.0, 180], "camera": SMALL_CAM}],
    "humans": [{"name": "alice", "pose": [8.0, 3.3, 180], "body": "follow_messenger"}],
}


def test_core_schedule_and_domains():
    core = SimCore(World.from_scenario(SCENARIO))
    out = []
    for _ in range(100):  # 1 s of sim time
        out += core.advance()
    by = {}
    for domain, key, msg in out:
        if 0 < msg.stamp <= 1.0:  # (the first call also sends what is due at t = 0)
            by.setdefault((domain, key), []).append(msg)
    assert {k for d, k, m in out if m.stamp == 0} >= {keys.odom("package"), keys.clock("package"),
                                                      keys.camera_info("package")}
    assert len(by[("package", keys.odom("package"))]) == 50
    assert len(by[("messenger", keys.clock("messenger"))]) == 50
    assert len(by[("package", keys.rgb("package"))]) == 30
    assert len(by[("package", keys.depth("package"))]) == 30
    assert len(by[("messenger", keys.rgb("messenger"))]) == 10
    assert ("messenger", keys.depth("messenger")) not in by  # RGB-only camera
    assert len(by[("package", keys.camera_info("package"))]) == 1  # at t = 1.0 (and t = 0)
    assert len(by[(TRUTH_DOMAIN, keys.sim_truth_poses())]) == 20
    assert {m.name for m in by[(TRUTH_DOMAIN, keys.sim_truth_poses())][0].poses} >= {"package", "messenger", "alice"}
    # every robot key is published in that robot's domain only; ground truth only in the truth domain
    for domain, key, _ in out:
        if key.startswith("sim/"):
            assert domain == TRUTH_DOMAIN
        else:
            assert domain == key.split("/")[1]
    # RGB and depth of a frame share frame_seq and stamp; the package robot sees alice's landmarks
    rgb, depth = by[("package", keys.rgb("package"))][3], by[("package", keys.depth("package"))][3]
    assert (rgb.frame_seq, rgb.stamp) == (depth.frame_seq, depth.stamp)
    lms = by[("package", keys.sim_landmarks("package"))]
    assert lms and all(isinstance(m, PoseLandmarks) and m.human == "alice" for m in lms)
    boxes = by[(TRUTH_DOMAIN, keys.sim_truth_boxes("package"))]
    assert any(b.label == "messenger" for d in boxes for b in d.boxes)
    for _, _, msg in out:
        encode(msg)  # everything validates


def make_bridge():
    world = World.from_scenario(SCENARIO)
    buses = {d: InProcessBus() for d in ["package", "messenger", TRUTH_DOMAIN]}
    bridge = Bridge(SimCore(world, CoreParams(cameras=False)), {d: b.transport() for d, b in buses.items()}, rate=0)
    return world, buses, bridge


def test_cmd_vel_over_the_bus_moves_the_robot_and_garbage_stops_it():
    world, buses, bridge = make_bridge()
    pub = buses["package"].transport()
    got = []
    buses["package"].transport().subscribe(keys.odom("package"), lambda k, p: got.append(decode(p, Odometry)))
    for _ in range(100):
        pub.publish(keys.cmd_vel("package"), encode(CmdVel(linear=0.3, angular=0.0, stamp=world.time)))
        bridge.tick()
    assert world.true_velocity("package")[0] == pytest.approx(0.3, abs=0.01)
    assert got and got[-1].x > 0.15
    # the other robot's domain never saw it
    assert world.true_velocity("messenger") == (0.0, 0.0)
    pub.publish(keys.cmd_vel("package"), b"\x93garbage")
    pub.publish(keys.cmd_vel("package"), json.dumps({"linear": 1}).encode())
    for _ in range(40):
        bridge.tick()
    assert bridge.services["package"].rejects["bad CmdVel"] == 2
    assert world.counters("package")["rejected: bad CmdVel"] >= 1
    assert world.true_velocity("package")[0] == pytest.approx(0.0, abs=1e-6)  # stopped in 0.4 s, before any timeout
    assert world.counters("package")["timeout stops"] == 0
    bridge.close()


def test_truth_goes_to_the_truth_domain_only():
    world, buses, bridge = make_bridge()
    seen = {d: [] for d in buses}
    for d, bus in buses.items():
        bus.transport().subscribe("**", lambda k, p, d=d: seen[d].append(k))
    for _ in range(20):
        bridge.tick()
    assert seen[TRUTH_DOMAIN] and all(k.startswith("sim/") for k in seen[TRUTH_DOMAIN])
    for r in ("package", "messenger"):
        assert seen[r] and all(k.startswith(f"waggle/{r}/") for k in seen[r])
    poses: list[SimPoses] = []
    buses[TRUTH_DOMAIN].transport().subscribe(keys.sim_truth_poses(), lambda k, p: poses.append(decode(p, SimPoses)))
    for _ in range(10):
        bridge.tick()
    assert {p.name for p in poses[-1].poses} >= {"package", "package/odom_origin", "alice"}
    bridge.close()


def _zenoh_session(connect: str):
    import zenoh

    from shared.zenoh_config import ZenohSettings

    return zenoh.open(ZenohSettings(mode="peer", connect=[connect], listen=["tcp/127.0.0.1:0"],
                                    multicast=False).to_config())


def test_zenoh_domains_are_isolated():
    from shared.service import ZenohTransport
    from sim_bridge.bridge import open_domain_sessions

    ports = {d: pick_free_port() for d in ("package", "messenger", TRUTH_DOMAIN)}
    endpoints = domain_endpoints(["package", "messenger"],
                                 overrides={d: f"tcp/127.0.0.1:{p}" for d, p in ports.items()})
    sessions = open_domain_sessions(endpoints)
    world = World.from_scenario(SCENARIO)
    bridge = Bridge(SimCore(world), {d: ZenohTransport(s) for d, s in sessions.items()}, rate=2.0)
    subs = {d: _zenoh_session(endpoints[d]) for d in endpoints}
    received = {d: set() for d in endpoints}
    lock = threading.Lock()
    handles = []
    for d, s in subs.items():
        def on_sample(sample, d=d):
            with lock:
                received[d].add(str(sample.key_expr))
        handles.append(s.declare_subscriber("**", on_sample))
    try:
        time.sleep(0.8)  # let the sessions connect
        runner = threading.Thread(target=bridge.run, kwargs={"duration_s": 4.0}, daemon=True)
        runner.start()
        # from inside the package domain, try to drive BOTH robots
        t_end = time.monotonic() + 1.8
        while time.monotonic() < t_end:
            for r in ("package", "messenger"):
                subs["package"].put(keys.cmd_vel(r), encode(CmdVel(linear=0.2, stamp=0.0)))
            time.sleep(0.05)
        runner.join(timeout=20)
        assert not runner.is_alive()
    finally:
        bridge.stop()
        for h in handles:
            h.undeclare()
        for s in subs.values():
            s.close()
        bridge.close()
        for s in sessions.values():
            s.close()
    for r in ("package", "messenger"):
        got = received[r]
        assert keys.odom(r) in got and keys.rgb(r) in got and keys.clock(r) in got
        mine = {keys.cmd_vel("messenger")} if r == "package" else set()  # what the test itself put there
        assert all(k.startswith(f"waggle/{r}/") for k in got - mine), sorted(got)
    assert keys.sim_truth_poses() in received[TRUTH_DOMAIN]
    assert all(k.startswith("sim/") for k in received[TRUTH_DOMAIN])
    # the package domain reached the package robot only
    assert world.odometry("package").x > 0.1
    assert world.odometry("messenger").x == 0.0


def test_cli_runs_in_process_and_writes_the_top_view(tmp_path):
    from sim_bridge.cli import main

    png = tmp_path / "top.png"
    assert main(["testbed", "--in-process", "--rate", "max", "--duration", "0.3", "--no-camera",
                 "--png", str(png)]) == 0
    assert png.stat().st_size > 1000
    assert main(["testbed", "--in-process", "--rate", "max"]) == 2  # needs --duration
    assert main(["testbed", "--cameras", "nobody", "--check"]) == 2
    assert main(["testbed", "--base-port", "65500", "--check"]) == 2
    assert main(["testbed", "--endpoint", "forklift=tcp/127.0.0.1:9000", "--check"]) == 2
    with pytest.raises(SystemExit) as err:
        main(["testbed", "--rate", "fast"])
    assert err.value.code == 2
    assert main(["testbed", "--check"]) == 0


def test_images_decode():
    core = SimCore(World.from_scenario(SCENARIO))
    out = core.advance()
    rgb = [m for _, k, m in out if k == keys.rgb("messenger")][0]
    img = decode(encode(rgb), Image).to_array()
    assert img.shape == (120, 160, 3)  # the scenario's small camera
    det = [m for _, k, m in out if k == keys.sim_truth_boxes("package")][0]
    assert isinstance(decode(encode(det), Detections), Detections)


def test_a_run_is_deterministic_for_a_seed():
    import hashlib

    def run(seed):
        core = SimCore(World.from_scenario(SCENARIO, seed=seed))
        digest = hashlib.sha256()
        for i in range(60):
            if i % 10 == 0:
                core.command("messenger", CmdVel(linear=0.1, angular=0.3, stamp=core.world.time))
            for domain, key, msg in core.advance():
                digest.update(f"{domain}{key}".encode())
                digest.update(encode(msg))
        return digest.hexdigest()

    assert run(4) == run(4)
    assert run(4) != run(5)
