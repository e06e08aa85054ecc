"""The pose service over the in-process bus: sim landmarks in, landmarks and commands out, bad input rejected."""

from __future__ import annotations

import math

import msgpack
import numpy as np
import pytest

from services.pose import service as pose_service
from services.pose.service import PoseService, load_stations, parse_pose, parse_station
from services.pose.skeleton import human_landmarks
from services.pose.vocabulary import DebounceParams
from shared import keys
from shared.camera import intrinsics_from_fov
from shared.messages import HumanCommand, Image, Odometry, PoseLandmarks, decode, encode
from shared.procs import stop_process
from shared.service import InProcessBus

ROBOT = "messenger"
CAMERA = intrinsics_from_fov(640, 480, hfov_deg=69.0, mount_height_m=1.0, tilt_down_rad=0.05)


class Sink:
    """Collects decoded messages published on one key."""

    def __init__(self, bus: InProcessBus, key: str, cls) -> None:
        self.items = []
        bus.transport().subscribe(key, lambda _k, payload: self.items.append(decode(payload, cls)))


@pytest.fixture
def rig():
    bus = InProcessBus()
    svc = PoseService(bus.transport(), ROBOT, "sim", start_pose=(2.0, 1.0, 0.0), worker="test")
    pub = bus.transport()
    commands = Sink(bus, keys.human_command(ROBOT), HumanCommand)
    landmarks = Sink(bus, keys.landmarks(ROBOT), PoseLandmarks)
    pub.publish(keys.camera_info(ROBOT), encode(CAMERA))
    yield svc, pub, commands, landmarks
    svc.close()


def _feed(svc, pub, pose: str, seconds: float, t0: float = 0.0, fps: float = 30.0, human_xy=(6.0, 1.5),
          others=()):
    """Publish ``seconds`` of one person ("bob") holding ``pose``.

    ``others``: (name, pose, xy) seen in the same frames."""
    for i in range(int(seconds * fps) + 1):
        for name, body, xy in [("bob", pose, human_xy), *others]:
            heading = math.atan2(1.0 - xy[1], 2.0 - xy[0])  # each person faces the robot (at 2, 1)
            lm = human_landmarks(body, *xy, heading, svc.robot_pose(), CAMERA, human=name, stamp=t0 + i / fps)
            pub.publish(keys.sim_landmarks(ROBOT), encode(lm))
        svc.step()


def test_stop_pose_publishes_stop_with_position(rig):
    svc, pub, commands, landmarks = rig
    _feed(svc, pub, "stop", 0.8)
    assert [c.command for c in commands.items] == ["stop"]
    cmd = commands.items[0]
    assert cmd.stamp == pytest.approx(DebounceParams().stop_hold_s, abs=0.04) and cmd.human == "bob"
    assert (cmd.human_x, cmd.human_y) == pytest.approx((6.0, 1.5), abs=0.05)  # map frame, via the start pose
    assert len(landmarks.items) == svc.processed == 25
    assert svc.rejects == {}


def test_odometry_moves_the_robot_pose(rig):
    svc, pub, commands, _ = rig
    pub.publish(keys.odom(ROBOT), encode(Odometry(x=1.0, y=0.0, yaw=0.2, stamp=0.0)))
    _feed(svc, pub, "package_2", 0.6)
    assert svc.robot_pose() == pytest.approx((3.0, 1.0, 0.2))
    assert [(c.command, c.package) for c in commands.items] == [("package", 2)]
    assert (commands.items[0].human_x, commands.items[0].human_y) == pytest.approx((6.0, 1.5), abs=0.05)


def test_neutral_gives_no_command(rig):
    svc, pub, commands, landmarks = rig
    _feed(svc, pub, "neutral", 2.0)
    assert commands.items == [] and len(landmarks.items) == 61


def test_pointing_at_a_station(rig):
    svc, pub, commands, _ = rig
    _feed(svc, pub, "point_right", 0.6)
    assert commands.items and commands.items[0].command == "go_to"
    floor = (commands.items[0].target_x, commands.items[0].target_y)
    # a station 1 m beyond the floor point on the same bearing is chosen instead
    hx, hy = commands.items[0].human_x, commands.items[0].human_y
    bearing = math.atan2(floor[1] - hy, floor[0] - hx)
    dist = math.hypot(floor[0] - hx, floor[1] - hy) + 1.0
    station = pose_service.Station("bay", hx + dist * math.cos(bearing), hy + dist * math.sin(bearing))
    svc.stations = (station,)
    svc.readers.clear()  # new readers pick up the stations
    _feed(svc, pub, "neutral", 0.2, t0=1.0)
    _feed(svc, pub, "point_right", 0.6, t0=1.3)
    assert (commands.items[-1].target_x, commands.items[-1].target_y) == (station.x, station.y)


def test_several_humans_on_one_key_are_read_apart(rig):
    svc, pub, commands, landmarks = rig
    _feed(svc, pub, "neutral", 1.0, others=[("alice", "stop", (5.0, -0.5)), ("carol", "package_1", (7.0, 3.0))])
    got = sorted((c.human, c.command, c.package) for c in commands.items)
    assert got == [("alice", "stop", 0), ("carol", "package", 1)]
    alice = next(c for c in commands.items if c.human == "alice")
    assert (alice.human_x, alice.human_y) == pytest.approx((5.0, -0.5), abs=0.05)
    assert set(svc.readers) == {"alice", "bob", "carol"} and len(landmarks.items) == 3 * 31


def test_humans_beyond_the_limit_are_forgotten_oldest_first(rig):
    svc, *_ = rig
    svc.max_humans = 2
    for name in ("a", "b", "a", "c"):
        svc.reader(name)
    assert list(svc.readers) == ["a", "c"]


def test_wrong_landmark_count_is_rejected_and_counted(rig):
    svc, pub, commands, landmarks = rig
    good = human_landmarks("stop", 6.0, 1.5, math.pi, svc.robot_pose(), CAMERA)
    body = msgpack.unpackb(encode(good))
    for i in range(30):  # one second of bad frames holding a stop pose
        body["points"] = good.points[:25]
        body["stamp"] = i / 30
        pub.publish(keys.sim_landmarks(ROBOT), msgpack.packb(body))
        svc.step()
    assert commands.items == [] and landmarks.items == []
    assert svc.rejects["bad PoseLandmarks"] == 30
    status = svc.status()
    assert status.rejected["bad PoseLandmarks"] == 30 and status.processed == 0
    pub.publish(keys.sim_landmarks(ROBOT), b"\x00garbage")
    svc.step()
    assert svc.rejects["bad PoseLandmarks"] == 31


def test_landmark_stamps_going_backwards_are_counted(rig):
    svc, pub, commands, _ = rig
    _feed(svc, pub, "stop", 0.15, t0=5.0)  # shorter than the stop's hold: nothing may count
    _feed(svc, pub, "stop", 0.15, t0=1.0)  # int(0.15 * 30) + 1 = 5 frames, every one older than the first batch
    assert svc.rejects["stamp went backwards"] == 5
    assert commands.items == []


def test_mediapipe_service_rejects_non_rgb_images():
    pytest.importorskip("mediapipe", reason="the MediaPipe backend needs the 'human' extra")
    bus = InProcessBus()
    svc = PoseService(bus.transport(), ROBOT, "mediapipe", worker="test")
    try:
        depth = Image.from_array(np.zeros((48, 64), np.uint16), "depth_mm")
        bus.transport().publish(keys.rgb(ROBOT), encode(depth))
        svc.step()
        assert svc.rejects["image not rgb8"] == 1 and svc.processed == 0
    finally:
        svc.close()


def test_cli_errors_are_one_line_and_exit_2(capsys, tmp_path):
    assert pose_service.main(["--robot", "r1", "--pose", "1,2"]) == 2
    assert "--pose" in capsys.readouterr().err
    assert pose_service.main(["--robot", "r1", "--station", "dock"]) == 2
    assert "NAME=X,Y" in capsys.readouterr().err
    bad = tmp_path / "stations.yaml"
    bad.write_text("stations:\n  dock: [1, nan]\n")
    assert pose_service.main(["--robot", "r1", "--stations", str(bad)]) == 2
    assert "stations.dock" in capsys.readouterr().err
    assert pose_service.main(["--robot", "r1", "--stations", str(tmp_path / "missing.yaml")]) == 2
    assert pose_service.main(["--robot", "r1", "--hold", "0"]) == 2


def test_cli_parsers():
    assert parse_pose("1,2,3") == (1.0, 2.0, 3.0)
    with pytest.raises(ValueError):
        parse_pose("1,2,inf")
    assert parse_station("a=1,2") == pose_service.Station("a", 1.0, 2.0)
    with pytest.raises(ValueError):
        parse_station("=1,2")


def test_load_stations(tmp_path):
    good = tmp_path / "robot.yaml"
    good.write_text("stations:\n  dock: [1.0, 2]\n  shelf: [-3, 4.5, 90]\nother: 1\n")
    assert [(s.name, s.x, s.y) for s in load_stations(good)] == [("dock", 1.0, 2.0), ("shelf", -3.0, 4.5)]
    for text in ("stations: [1, 2]\n", "- 1\n", "stations:\n  a: [1]\n", "stations:\n  a: [true, 1]\n", "a: [\n"):
        good.write_text(text)
        with pytest.raises(ValueError, match=str(good)):
            load_stations(good)


def test_zenoh_process_end_to_end(free_port):
    """`waggle pose` as a process over zenoh on loopback: a bad landmark message is counted in the
    status, a held stop pose comes out as a stop command; SIGTERM stops it cleanly."""
    import os
    import subprocess
    import sys
    import time

    import zenoh

    from shared.messages import ServiceStatus

    endpoint = f"tcp/127.0.0.1:{free_port}"
    env = dict(os.environ, WAGGLE_LOG_LEVEL="WARNING")
    proc = subprocess.Popen([sys.executable, "-m", "shared.cli", "pose", "--robot", ROBOT, "--listen", endpoint,
                             "--no-multicast", "--pose", "2,1,0"], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("connect/endpoints", f'["{endpoint}"]')
    conf.insert_json5("scouting/multicast/enabled", "false")
    got: list[HumanCommand] = []
    statuses: list[ServiceStatus] = []
    try:
        with zenoh.open(conf) as session:
            session.declare_subscriber(keys.human_command(ROBOT),
                                       lambda s: got.append(decode(s.payload.to_bytes(), HumanCommand)))
            session.declare_subscriber(f"waggle/{ROBOT}/status/pose/*",
                                       lambda s: statuses.append(decode(s.payload.to_bytes(), ServiceStatus)))
            good = human_landmarks("stop", 6.0, 1.5, math.pi, (2.0, 1.0, 0.0), CAMERA, human="bob")
            bad = msgpack.unpackb(encode(good))
            bad["points"] = bad["points"][:17]
            deadline = time.monotonic() + 20.0
            k = 0
            while not got and time.monotonic() < deadline:
                session.put(keys.camera_info(ROBOT), encode(CAMERA))
                session.put(keys.sim_landmarks(ROBOT), msgpack.packb(bad))
                good.stamp = k / 30
                session.put(keys.sim_landmarks(ROBOT), encode(good))
                k += 1
                time.sleep(0.02)
            assert got, "no HumanCommand within 20 s"
            assert got[0].command == "stop" and got[0].human == "bob"
            assert (got[0].human_x, got[0].human_y) == pytest.approx((6.0, 1.5), abs=0.05)
            deadline = time.monotonic() + 5.0
            while not any(s.rejected.get("bad PoseLandmarks", 0) for s in statuses) and time.monotonic() < deadline:
                time.sleep(0.05)
            assert any(s.rejected.get("bad PoseLandmarks", 0) >= 1 for s in statuses), "bad landmarks not in the status"
    finally:
        stop_process(proc, grace_s=5.0)
    assert proc.returncode == 0, proc.stderr.read().decode()[-2000:]


def test_mediapipe_backend_without_the_human_extra_is_a_clear_error(capsys, monkeypatch):
    monkeypatch.setattr(pose_service, "mediapipe_available", lambda: False)
    assert pose_service.main(["--robot", "r1", "--backend", "mediapipe"]) == 2
    err = capsys.readouterr().err
    assert "human" in err and "mediapipe==0.10.14" in err and len(err.strip().splitlines()) == 1


def test_building_the_mediapipe_backend_without_mediapipe_raises_human_extra_missing(monkeypatch):
    import builtins

    from services.pose import backends

    real_import = builtins.__import__

    def no_mediapipe(name, *args, **kwargs):
        if name == "mediapipe" or name.startswith("mediapipe."):
            raise ImportError("No module named 'mediapipe'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_mediapipe)
    with pytest.raises(backends.HumanExtraMissing, match=r"pip install -e '\.\[human\]'"):
        backends.MediaPipeBackend()


class _RecordingBackend:
    """Stands in for MediaPipe: records whether it was given the whole frame or a box, and finds nobody."""

    name = "mediapipe"

    def __init__(self) -> None:
        self.calls: list[tuple] = []

    def process_image(self, image):
        self.calls.append(("frame",))

    def process_box(self, rgb, box, stamp=0.0, human="human"):
        self.calls.append(("box", tuple(box), stamp))

    def close(self) -> None:
        pass


def test_mediapipe_gets_the_largest_person_box_of_its_frame():
    from shared.messages import Box, Detections

    bus = InProcessBus()
    fake = _RecordingBackend()
    svc = PoseService(bus.transport(), "messenger", "mediapipe", worker="test", mediapipe_backend=fake)
    frame = np.zeros((480, 640, 3), np.uint8)
    pub = bus.transport().publish
    try:
        pub(keys.rgb("messenger"), encode(Image.from_array(frame, "rgb8", stamp=1.0)))
        svc.step()  # no detections yet: the whole frame
        boxes = [Box(label="person", x1=10, y1=10, x2=40, y2=90), Box(label="package", x1=0, y1=0, x2=600, y2=400),
                 Box(label="person", x1=300, y1=100, x2=360, y2=300)]
        pub(keys.detections("messenger"), encode(Detections(frame_stamp=2.0, width=640, height=480, boxes=boxes)))
        pub(keys.rgb("messenger"), encode(Image.from_array(frame, "rgb8", stamp=2.05)))
        svc.step()  # the larger of the two people, not the larger box of another class
        pub(keys.rgb("messenger"), encode(Image.from_array(frame, "rgb8", stamp=3.0)))
        svc.step()  # those boxes are a second old: the whole frame again
        pub(keys.detections("messenger"), encode(Detections(frame_stamp=4.0, width=640, height=480, boxes=boxes)))
        pub(keys.rgb("messenger"), encode(Image.from_array(np.zeros((480, 640), np.uint16), "depth_mm", stamp=4.0)))
        svc.step()  # a depth image on the colour key: rejected, with a box or without
    finally:
        svc.close()
    assert fake.calls == [("frame",), ("box", (300.0, 100.0, 360.0, 300.0), 2.05), ("frame",)]
    assert svc.rejects["image not rgb8"] == 1
