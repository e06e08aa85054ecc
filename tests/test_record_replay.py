"""waggle record / replay: waggle's messages as ROS 2 types in rosbag2 MCAP, read back by independent readers,
and a recorded mission replayed into fresh services that decode the same goal."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from services.record.recorder import BagRecorder
from services.replay.player import INPUTS, groups, read_recording, select
from services.replay.service import plan, play
from shared import keys
from shared.messages import (
    BehaviourState,
    Box,
    CameraInfo,
    Classification,
    CmdVel,
    Detections,
    GestureTrace,
    Goal,
    Image,
    LaserScan,
    Odometry,
    Pose2D,
    SimPoses,
    encode,
)
from shared.ros.mapping import FromRos, to_ros
from shared.ros.types import typestore

REPO = Path(__file__).resolve().parent.parent
RNG = np.random.default_rng(3)
RGB = RNG.integers(0, 255, (48, 64, 3), dtype=np.uint8)
DEPTH = RNG.integers(0, 9000, (48, 64), dtype=np.uint16)

MESSAGES = [
    (keys.camera_info("package"), CameraInfo(width=64, height=48, fx=50.0, fy=51.0, cx=32.0, cy=24.0,
                                             mount_height_m=0.9,
                                             tilt_down_rad=0.26, mount_x_m=0.1, has_depth=True, stamp=1.5)),
    (keys.rgb("package"), Image.from_array(RGB, "rgb8", frame_seq=1, stamp=1.5)),
    (keys.depth("package"), Image.from_array(DEPTH, "depth_mm", frame_seq=1, stamp=1.5)),
    (keys.odom("package"), Odometry(x=1.0, y=-2.0, yaw=3.0, linear=0.3, angular=-0.2, stamp=1.52)),
    (keys.scan("package"), LaserScan(angle_min_rad=-0.6, angle_increment_rad=0.01, range_min_m=0.1, range_max_m=8.0,
                                     ranges=[1.0 + 0.01 * i for i in range(121)], stamp=1.6)),
    (keys.cmd_vel("package"), CmdVel(linear=0.2, angular=0.1, stamp=1.7)),
    (keys.map_to_odom("package"), Pose2D(x=-3.0, y=4.0, yaw=-2.5, name="package", stamp=1.8)),
    (keys.detections("package"), Detections(frame_seq=1, frame_stamp=1.5, width=64, height=48, stamp=1.55, boxes=[
        Box(label="messenger_robot", score=0.8, x1=1.0, y1=2.0, x2=30.0, y2=40.0, stamp=1.5)])),
    (keys.behaviour_state("package"), BehaviourState(state="receiving_gesture", detail="reading", stamp=2.0)),
    (keys.goal("package"), Goal(x=1.0, y=2.0, r_m=3.0, theta_rad=0.4, duration_s=12.0, stamp=3.0)),
    (keys.shape("package"), Classification(shape="triangle", confidence=0.9, stamp=3.0, trace=GestureTrace(
        t=[0.0, 1.0], x=[2.5, 2.6], y=[0.0, 0.1], observer_x=1.0, observer_y=2.0, observer_yaw=0.3))),
    (keys.sim_truth_poses(), SimPoses(poses=[Pose2D(x=1.0, y=2.0, yaw=0.0, name="package")], stamp=5.0)),
]


def _same(a, b) -> bool:
    if type(a) is not type(b):
        return False
    for name, va in a.__dict__.items():
        vb = b.__dict__[name]
        if name in ("seq", "frame_seq") or (isinstance(a, Detections) and name in ("width", "height", "worker")):
            continue  # what the ROS types have no field for (shared/ros/mapping.py says so)
        # sensor_msgs/LaserScan holds float32: a scan comes back to float32's precision
        if isinstance(va, float) and not (va == pytest.approx(vb, rel=1e-6, abs=1e-6)
                                          or (math.isnan(va) and math.isnan(vb))):
            return False
        if isinstance(va, list) and va and isinstance(va[0], float):
            if va != pytest.approx(vb, rel=1e-6):
                return False
        elif isinstance(va, list) and va and hasattr(va[0], "__dict__"):
            if len(va) != len(vb) or not all(_same(x, y) for x, y in zip(va, vb, strict=True)):
                return False
        elif not isinstance(va, float) and va != vb:
            return False
    return True


@pytest.mark.parametrize("compress", ["none", "png"])
def test_every_mapped_message_comes_back_whole_through_cdr(compress):
    store, back = typestore(), FromRos(has_depth={"package"})
    for key, msg in MESSAGES:
        returned = []
        for ros in to_ros(key, msg, compress):
            raw = store.serialize_cdr(ros.msg, ros.msgtype)  # rosbags' CDR, as in the file
            returned += back.convert(ros.topic, ros.msgtype, store.deserialize_cdr(raw, ros.msgtype))
        assert [k for k, _ in returned] == [key], key
        assert _same(msg, returned[0][1]), (key, msg, returned[0][1])


def test_jpeg_keeps_the_picture_and_depth_stays_lossless():
    smooth = np.dstack([np.tile(np.linspace(0, 255, 64, dtype=np.uint8), (48, 1))] * 3)
    back = FromRos()
    for key, img in ((keys.rgb("p"), Image.from_array(smooth, "rgb8", stamp=1.0)),
                     (keys.depth("p"), Image.from_array(DEPTH, "depth_mm", stamp=1.0))):
        (ros,) = to_ros(key, img, "jpeg")
        assert ros.msgtype == "sensor_msgs/msg/CompressedImage"
        (_, got), = back.convert(ros.topic, ros.msgtype, ros.msg)
        diff = np.abs(got.to_array().astype(int) - img.to_array().astype(int)).max()
        assert diff <= (8 if img.encoding == "rgb8" else 0), (key, diff)
    # RGB and depth of one stamp share a frame number again; the next stamp is the next frame
    assert [back._frame_seq("p", t) for t in (1.0, 1.0, 2.0)] == [1, 1, 2]


def test_a_recording_is_read_back_by_mcap_and_by_rosbags(tmp_path):
    out = tmp_path / "run.mcap"
    rec = BagRecorder(out, compress="jpeg")
    for key, msg in MESSAGES:
        rec.add(key, msg)
    rec.close()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.mcap"]  # no bag folder or temp left

    from mcap.reader import make_reader

    with out.open("rb") as f:
        reader = make_reader(f)
        schemas = {c.topic: reader.get_summary().schemas[c.schema_id].name
                   for c in reader.get_summary().channels.values()}
        counts: dict[str, int] = {}
        for _schema, channel, message in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            assert message.log_time >= 1_500_000_000
    assert schemas["/package/camera/color/image_raw/compressed"] == "sensor_msgs/msg/CompressedImage"
    assert schemas["/package/odom"] == "nav_msgs/msg/Odometry"
    assert schemas["/package/cmd_vel"] == "geometry_msgs/msg/TwistStamped"
    assert schemas["/package/detect/detections"] == "vision_msgs/msg/Detection2DArray"
    assert schemas["/package/detect/annotations"] == "foxglove_msgs/msg/ImageAnnotations"
    assert schemas["/package/plan/state"] == "std_msgs/msg/String"
    assert counts["/tf"] == 2 and counts["/tf_static"] == 1 and counts["/package/odom"] == 1

    from rosbags.highlevel import AnyReader

    with AnyReader([out], default_typestore=typestore()) as reader:  # the schemas come from the file
        topics = {c.topic: c.msgtype for c in reader.connections}
        state = next(reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()
                     if c.topic == "/package/plan/state")
    assert topics["/package/scan"] == "sensor_msgs/msg/LaserScan"
    assert json.loads(state.data)["state"] == "receiving_gesture"

    items = read_recording(out)
    assert [k for _, k, _ in items][:3] == [keys.camera_info("package"), keys.rgb("package"), keys.depth("package")]
    assert {k for _, k, _ in select(items)} == {k for k, _ in MESSAGES if "/".join(k.split("/")[2:4]) in INPUTS}
    info = items[0][2]
    assert (info.mount_height_m, info.has_depth) == (pytest.approx(0.9), True)


def test_a_thinned_camera_keeps_its_rate_and_everything_else(tmp_path):
    rec = BagRecorder(tmp_path / "t.mcap", image_hz=2.0, depth_hz=0.0)
    kept = [rec.add(keys.rgb("p"), Image.from_array(RGB, "rgb8", stamp=0.1 * i)) for i in range(20)]
    assert sum(kept) == 4  # 2 s of frames at 10 Hz: 0.0, 0.5, 1.0, 1.5
    assert rec.add(keys.odom("p"), Odometry(stamp=0.15)) == 2
    rec.close()


def test_the_replay_plan_leaves_out_cmd_vel_unless_asked_and_renames():
    items = [(m.stamp, k, m) for k, m in MESSAGES]
    assert not any(k.endswith("cmd_vel") for _, k, _ in plan(items, everything=True, with_cmd_vel=False, robot=None))
    assert any(k.endswith("cmd_vel") for _, k, _ in plan(items, everything=False, with_cmd_vel=True, robot=None))
    renamed = plan(items, everything=False, with_cmd_vel=False, robot="robot2")
    assert all(k.startswith("waggle/robot2/") for _, k, _ in renamed)
    assert next(m for _, k, m in renamed if k.endswith("map_to_odom")).name == "robot2"


def test_play_keeps_the_timing_and_loops_forward_in_time():
    now = [0.0]
    sent = []
    items = [(1.0, keys.odom("p"), Odometry(stamp=1.0)), (1.0, keys.odom("p"), Odometry(stamp=1.0)),
             (3.0, keys.odom("p"), Odometry(stamp=3.0))]

    def sleep(s):
        now[0] += s

    n = play(lambda key, payload: sent.append((now[0], payload)), items, rate=2.0, rounds=2, sleep=sleep,
             clock=lambda: now[0])
    assert n == 6 and [len(g) for g in groups(items)] == [2, 1]
    assert [round(t, 3) for t, _ in sent] == [0.0, 0.0, 1.0, 1.0, 1.0, 2.0]  # 2 s of stamps at 2x: 1 s
    from shared.messages import decode

    stamps = [decode(p, Odometry).stamp for _, p in sent]
    assert stamps[3] > stamps[2] and stamps[3] == pytest.approx(1.0 + 2.0 + 0.1)  # after the span, 0.1 s on


def test_the_record_service_rejects_what_does_not_decode_and_records_the_rest(tmp_path):
    from services.record.service import RecordService
    from shared.service import InProcessBus

    bus = InProcessBus()
    rec = BagRecorder(tmp_path / "r.mcap")
    svc = RecordService(bus.transport(), "package", rec, ["waggle/package/**"])
    pub = bus.transport()
    pub.publish(keys.odom("package"), encode(Odometry(x=1.0, stamp=1.0)))
    pub.publish(keys.odom("package"), b"\x93not msgpack map")
    pub.publish(keys.goal("package"), b"\x81\xa2_t\xa4Nope")
    svc.step()
    svc.close()
    assert svc.rejects["bad message"] == 2 and svc.processed == 1
    assert [k for _, k, _ in read_recording(tmp_path / "r.mcap")] == [keys.odom("package")]


def test_bad_options_exit_2_with_one_line(tmp_path):
    cases = [(["record", "--robot", "package"], "--out"),
             (["record", "--robot", "package", "--out", str(tmp_path / "no" / "x.mcap")], "no such folder"),
             (["replay", str(tmp_path / "missing.mcap")], "no such file")]
    (tmp_path / "junk.mcap").write_bytes(b"not an mcap file")
    cases.append((["replay", str(tmp_path / "junk.mcap")], "not a readable recording"))
    for argv, needle in cases:
        zenoh = ["--connect", "tcp/127.0.0.1:1", "--no-multicast"] if argv[0] == "record" else []
        proc = subprocess.run([sys.executable, "-m", "shared.cli", *argv, *zenoh], cwd=REPO, capture_output=True,
                              text=True, timeout=60)
        assert proc.returncode == 2, (argv, proc.stdout, proc.stderr)
        assert needle in proc.stderr and "Traceback" not in proc.stderr, (argv, proc.stderr)


def test_a_recorded_mission_replayed_into_fresh_services_decodes_the_same_goal(tmp_path):
    """The package robot's camera, odometry and localisation frame from a recorded mission, replayed into
    fresh detect, track, classify and decode services, give back the goal the mission decoded (within 5 cm)."""
    from shared.service import InProcessBus
    from shared.supervisor import load_stack
    from sim_bridge.lockstep import build_from_spec
    from sim_bridge.mission.inprocess import run_mission

    data = yaml.safe_load((REPO / "sim_bridge" / "scenarios" / "mission.yaml").read_text())
    data["mission"]["stop_after"] = "decode"
    scenario = tmp_path / "mission.yaml"
    scenario.write_text(yaml.safe_dump(data))
    report = run_mission(scenario, tmp_path / "run", wall_timeout_s=900.0, record=True)
    assert report["goal"], report.get("failure")
    recorded = report["goal"]["decoded"]
    files = sorted(p.name for p in (tmp_path / "run" / "record").iterdir())
    assert files == ["messenger.mcap", "package.mcap", "truth.mcap"]

    bus = InProcessBus()
    env = {"WAGGLE_CONFIG": str(tmp_path / "run" / "config" / "package.yaml"), "WAGGLE_MAP": "testbed",
           "WAGGLE_LOG_LEVEL": "WARNING"}
    specs = load_stack(None, robot="package", names=("detect", "track", "classify", "decode"), environ=env).services
    services = [build_from_spec(spec, bus.transport()) for spec in specs]
    goals = []
    bus.transport().subscribe(keys.goal("package"), lambda _k, payload: goals.append(payload))
    feed = bus.transport()
    items = select(read_recording(tmp_path / "run" / "record" / "package.mcap"))
    for group in groups(items):
        for _stamp, key, msg in group:
            feed.publish(key, encode(msg))
        for svc in services:  # in pipeline order after each tick's inputs, as the lock-step steps them
            svc.step()
    for svc in services:
        svc.close()
    from shared.messages import decode

    assert goals, "the replay decoded no goal"
    replayed = decode(goals[0], Goal)
    assert math.dist((replayed.x, replayed.y), recorded) <= 0.05, (replayed, recorded)


def test_waggle_replay_publishes_the_inputs_over_zenoh_with_their_order(tmp_path, free_port):
    import threading
    import time

    from shared.service import open_session
    from shared.zenoh_config import ZenohSettings

    rec = BagRecorder(tmp_path / "r.mcap", compress="png")
    for key, msg in MESSAGES:
        rec.add(key, msg)
    rec.close()
    endpoint = f"tcp/127.0.0.1:{free_port}"
    got: list[str] = []
    lock = threading.Lock()
    with open_session(ZenohSettings(listen=[endpoint], multicast=False)) as session:
        def on_sample(sample):
            with lock:
                got.append(str(sample.key_expr))

        sub = session.declare_subscriber("waggle/**", on_sample)
        proc = subprocess.run([sys.executable, "-m", "shared.cli", "replay", str(tmp_path / "r.mcap"), "--rate", "0",
                               "--robot", "robot2", "--connect", endpoint, "--no-multicast"], cwd=REPO,
                              capture_output=True, text=True, timeout=60)
        deadline = time.monotonic() + 5.0
        want = [k.replace("/package/", "/robot2/") for k, _ in MESSAGES if "/".join(k.split("/")[2:4]) in INPUTS
                and not k.endswith("cmd_vel")]
        while time.monotonic() < deadline and len(got) < len(want):
            time.sleep(0.05)
        sub.undeclare()
    assert proc.returncode == 0, proc.stderr
    assert f"published {len(want)} messages" in proc.stdout
    assert got == want  # the robot's inputs, renamed, in the order recorded; no cmd_vel, no service outputs


def test_the_foxglove_layouts_are_current_and_name_topics_the_recorder_writes(tmp_path):
    proc = subprocess.run([sys.executable, str(REPO / "tools" / "foxglove_layout.py"), "--check"], cwd=REPO,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    layout = json.loads((REPO / "docs" / "foxglove" / "package.json").read_text())
    image = layout["content"]["items"][0]["content"]["config"]["imageMode"]
    rec = BagRecorder(tmp_path / "p.mcap")
    for key, msg in MESSAGES:
        rec.add(key, msg)
    rec.close()
    assert {image["imageTopic"], *image["annotations"]} <= set(rec.topics)


def test_the_record_service_stops_after_its_duration_of_robot_time(tmp_path):
    from services.record.service import RecordService
    from shared.service import InProcessBus

    bus = InProcessBus()
    svc = RecordService(bus.transport(), "package", BagRecorder(tmp_path / "d.mcap"), ["waggle/package/**"],
                        duration_s=1.0)
    pub = bus.transport()
    for i in range(40):  # 4 s of odometry at 10 Hz
        pub.publish(keys.odom("package"), encode(Odometry(x=0.01 * i, stamp=10.0 + 0.1 * i)))
        svc.step()
    assert svc.stopping
    svc.close()
    stamps = [t for t, _, _ in read_recording(tmp_path / "d.mcap")]
    assert stamps[0] == pytest.approx(10.0) and stamps[-1] == pytest.approx(11.0)
