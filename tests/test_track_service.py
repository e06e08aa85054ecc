"""The track pipeline and service: pairing by frame_seq, out-of-order detections, bad inputs, zenoh end to end."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from services.track.ground import GroundParams
from services.track.pipeline import TrackParams, TrackPipeline
from services.track.segment import SegmentParams
from services.track.service import TrackService
from services.track.simulate import Scene, render_cylinder_depth
from shared import keys
from shared.camera import intrinsics_from_fov
from shared.messages import Box, CameraInfo, Detections, GestureTrace, Image, Odometry, TrackEstimate, encode
from shared.procs import stop_process
from shared.service import InProcessBus, Service

W, H = 160, 120
INFO = intrinsics_from_fov(W, H, 69.0, mount_height_m=0.9, tilt_down_rad=math.radians(15.0), has_depth=True)
ROBOT = "pkg"


class Recorder:
    def __init__(self) -> None:
        self.rejects: list[str] = []

    def __call__(self, reason: str, detail: str) -> None:
        self.rejects.append(reason)


def _frame(seq: int, x: float = 2.0, y: float = 0.0, rng=None, info: CameraInfo = INFO):
    mm, _, box = render_cylinder_depth(info, (x, y), 0.075, 0.2, Scene(), rng or np.random.default_rng(seq))
    depth = Image.from_array(mm, "depth_mm", frame_seq=seq, stamp=seq / 30)
    det = Detections(frame_seq=seq, frame_stamp=seq / 30, width=info.width, height=info.height,
                     boxes=[Box(label="messenger", score=0.9, x1=box[0], y1=box[1], x2=box[2], y2=box[3])])
    return depth, det


def _pipeline() -> tuple[TrackPipeline, Recorder]:
    rec = Recorder()
    pipe = TrackPipeline(TrackParams(), reject=rec)
    pipe.on_camera_info(INFO)
    return pipe, rec


def test_in_order_frames_give_estimates_at_the_target():
    pipe, rec = _pipeline()
    pipe.on_odom(Odometry(x=1.0, y=2.0, yaw=math.pi / 2))
    out = []
    for k in range(10):
        depth, det = _frame(k, 2.0, 0.3)
        pipe.on_depth(depth)
        out += pipe.on_detections(det, now_wall=100.0)
    ests = [r.estimate for r in out]
    assert [r.frame_seq for r in out] == list(range(10)) and all(e is not None for e in ests)
    assert (ests[-1].x, ests[-1].y) == pytest.approx((2.0, 0.3), abs=0.05)
    assert ests[-1].valid and ests[-1].stamp == pytest.approx(9 / 30)
    # map frame from odometry: observer at (1, 2) facing +y, target 2 m ahead and 0.3 m left
    assert (ests[-1].map_x, ests[-1].map_y) == pytest.approx((0.7, 4.0), abs=0.05)
    assert len(ests[-1].covariance) == 16
    assert rec.rejects == []


def test_a_frame_handled_late_while_the_robot_turns_is_placed_at_its_own_moments_pose():
    """The observer turns at 0.5 rad/s; each frame is handled 0.3 s late, when odometry has moved on. The
    still target must stay where it is in the map, not swing with the turn (0.37 m at 2.5 m)."""
    pipe, rec = _pipeline()
    rate, late = 0.5, 0.3  # [rad/s], [s]
    yaw = lambda t: -0.2 + rate * t  # noqa: E731
    odom_t = 0.0
    ests = []
    for k in range(24):
        t = k / 30
        c, s_ = math.cos(yaw(t)), math.sin(yaw(t))
        depth, det = _frame(k, 2.5 * c, -2.5 * s_)  # the target at (2.5, 0) in the map, seen from this yaw
        while odom_t <= t + late:  # odometry runs ahead of the frames being handled
            pipe.on_odom(Odometry(yaw=yaw(odom_t), angular=rate, stamp=odom_t))
            odom_t += 1 / 50
        pipe.on_depth(depth)
        ests += [r.estimate for r in pipe.on_detections(det, now_wall=100.0)]
    assert len(ests) == 24 and rec.rejects == []
    worst = max(math.hypot(e.map_x - 2.5, e.map_y) for e in ests[5:])
    assert worst < 0.06, worst


def test_out_of_order_detections_are_reordered():
    pipe, rec = _pipeline()
    frames = [_frame(k, 2.0 + 0.01 * k) for k in range(8)]
    for depth, _ in frames:
        pipe.on_depth(depth)
    handled = []
    for k in (0, 2, 1, 3, 5, 4, 7, 6):  # two workers finishing in turn
        handled += [r.frame_seq for r in pipe.on_detections(frames[k][1], now_wall=10.0)]
    assert handled == list(range(8))
    assert rec.rejects == []


def test_a_result_later_than_the_reorder_window_is_stale():
    pipe, rec = _pipeline()
    frames = [_frame(k) for k in range(6)]
    for depth, _ in frames:
        pipe.on_depth(depth)
    handled = []
    for k in (0, 2, 3, 4, 5):  # frame 1 is late: its result is given up after 3 newer ones
        handled += [r.frame_seq for r in pipe.on_detections(frames[k][1], now_wall=10.0)]
    assert handled == [0, 2, 3, 4, 5]
    assert pipe.on_detections(frames[1][1], now_wall=10.0) == []
    assert rec.rejects == ["stale detections"]


def test_a_gap_is_waited_for_at_most_the_reorder_wait():
    pipe, rec = _pipeline()
    frames = [_frame(k) for k in range(3)]
    for depth, _ in frames:
        pipe.on_depth(depth)
    assert [r.frame_seq for r in pipe.on_detections(frames[0][1], now_wall=0.0)] == [0]
    assert pipe.on_detections(frames[2][1], now_wall=0.0) == []  # waits: frame 1 may come
    assert pipe.poll(now_wall=0.05) == []
    assert [r.frame_seq for r in pipe.poll(now_wall=1.0)] == [2]


def test_detection_waits_for_its_depth_frame():
    pipe, rec = _pipeline()
    depth, det = _frame(0)
    assert pipe.on_detections(det, now_wall=0.0) == []
    pipe.on_depth(depth)
    out = pipe.poll(now_wall=0.01)
    assert [r.frame_seq for r in out] == [0] and out[0].estimate is not None


def _bad_cases():
    depth, det = _frame(0)
    arr = depth.to_array()
    good_box = det.boxes[0]
    cases = {}
    cases["empty box"] = (depth, Detections(frame_seq=0, width=W, height=H, boxes=[
        Box(label="messenger", x1=50, y1=50, x2=50, y2=80)]))
    cases["out-of-image box"] = (depth, Detections(frame_seq=0, width=W, height=H, boxes=[
        Box(label="messenger", x1=500, y1=300, x2=600, y2=400)]))
    cases["all-zero depth"] = (Image.from_array(np.zeros_like(arr), "depth_mm", frame_seq=0), det)
    small = Image.from_array(arr[: H // 2, : W // 2], "depth_mm", frame_seq=0)
    cases["rgb and depth sizes differ"] = (small, det)
    cases["no depth frame"] = (None, det)
    cases["rgb encoding on the depth key"] = (Image.from_array(np.zeros((H, W, 3), np.uint8), "rgb8", frame_seq=0), det)
    return cases, good_box


@pytest.mark.parametrize("case,reason", [("empty box", "empty box"), ("out-of-image box", "empty box"),
                                         ("all-zero depth", "no valid depth"),
                                         ("rgb and depth sizes differ", "size mismatch"),
                                         ("no depth frame", "no depth frame"),
                                         ("rgb encoding on the depth key", "bad depth image")])
def test_bad_inputs_give_no_estimate_and_count(case, reason):
    cases, _ = _bad_cases()
    depth, det = cases[case]
    pipe, rec = _pipeline()
    if depth is not None:
        pipe.on_depth(depth)
    out = pipe.on_detections(det, now_wall=0.0) + pipe.poll(now_wall=10.0)
    assert all(r.estimate is None for r in out)
    assert reason in rec.rejects, (case, rec.rejects)


def test_missing_camera_info_gives_no_estimate():
    rec = Recorder()
    pipe = TrackPipeline(TrackParams(), reject=rec)
    depth, det = _frame(0)
    pipe.on_depth(depth)
    out = pipe.on_detections(det, now_wall=0.0)
    assert [r.estimate for r in out] == [None]
    assert rec.rejects == ["no camera info"]


def test_camera_info_of_another_size_is_a_mismatch():
    pipe, rec = _pipeline()
    pipe.on_camera_info(intrinsics_from_fov(640, 480, 69.0, mount_height_m=0.9))
    depth, det = _frame(0)
    pipe.on_depth(depth)
    assert [r.estimate for r in pipe.on_detections(det, now_wall=0.0)] == [None]
    assert rec.rejects == ["size mismatch"]


def test_bad_frames_inside_a_track_only_coast():
    pipe, rec = _pipeline()
    for k in range(5):
        depth, det = _frame(k)
        pipe.on_depth(depth)
        pipe.on_detections(det, now_wall=0.0)
    depth, det = _frame(5)
    pipe.on_depth(Image.from_array(np.zeros(depth.shape, np.uint16), "depth_mm", frame_seq=5, stamp=5 / 30))
    (res,) = pipe.on_detections(det, now_wall=0.0)
    assert res.estimate is not None and not res.measured  # predicted, not measured
    assert res.estimate.valid  # one miss: still valid
    assert rec.rejects == ["no valid depth"]


def test_other_labels_and_low_scores_are_ignored():
    pipe, rec = _pipeline()
    depth, det = _frame(0)
    b = det.boxes[0]
    det.boxes = [Box(label="person", score=0.9, x1=b.x1, y1=b.y1, x2=b.x2, y2=b.y2),
                 Box(label="messenger", score=0.1, x1=b.x1, y1=b.y1, x2=b.x2, y2=b.y2)]
    pipe.on_depth(depth)
    assert [r.estimate for r in pipe.on_detections(det, now_wall=0.0)] == [None]


def test_service_in_process_rejects_garbage_and_publishes():
    bus = InProcessBus()
    svc = TrackService(bus.transport(), ROBOT, worker="w0")
    probe = Service(bus.transport(), ROBOT, "probe", worker="p0")
    est = probe.queue(keys.track_estimate(ROBOT), TrackEstimate, maxlen=100)
    raw = bus.transport()
    raw.publish(keys.detections(ROBOT), b"\x00garbage")
    raw.publish(keys.depth(ROBOT), b"")
    raw.publish(keys.camera_info(ROBOT), encode(Odometry()))  # wrong type on the key
    svc.step()
    assert svc.rejects["bad Detections"] == 1 and svc.rejects["bad Image"] == 1 and svc.rejects["bad CameraInfo"] == 1
    depth, det = _frame(0)
    probe.publish(keys.depth(ROBOT), depth)
    probe.publish(keys.detections(ROBOT), det)
    svc.step()
    assert est.drain() == [] and svc.rejects["no camera info"] == 1
    probe.publish(keys.camera_info(ROBOT), INFO)
    for k in range(1, 4):
        depth, det = _frame(k)
        probe.publish(keys.depth(ROBOT), depth)
        probe.publish(keys.detections(ROBOT), det)
        svc.step()
    got = est.drain()
    assert [round(e.stamp * 30) for e in got] == [1, 2, 3]
    assert got[-1].x == pytest.approx(2.0, abs=0.05)
    svc.close()
    probe.close()


def test_a_starved_step_loop_keeps_the_depth_frames_its_queued_detections_need():
    """A second of frames arrives while the service is not stepped (a loaded CPU): every queued detection
    still finds its depth frame."""
    bus = InProcessBus()
    svc = TrackService(bus.transport(), ROBOT, worker="w0")
    probe = Service(bus.transport(), ROBOT, "probe", worker="p0")
    est = probe.queue(keys.track_estimate(ROBOT), TrackEstimate, maxlen=100)
    probe.publish(keys.camera_info(ROBOT), INFO)
    frames = [_frame(k) for k in range(20)]
    for depth, _ in frames:
        probe.publish(keys.depth(ROBOT), depth)
    for _, det in frames:
        probe.publish(keys.detections(ROBOT), det)
    svc.step()
    assert svc.rejects["no depth frame"] == 0 and len(est.drain()) == 20
    svc.close()
    probe.close()


def test_a_run_set_aside_by_the_segmenter_is_logged_once_with_its_reason(caplog):
    bus = InProcessBus()
    svc = TrackService(bus.transport(), ROBOT, worker="w0")
    with caplog.at_level("INFO", logger="waggle.track"):
        svc.pipeline.segmenter.dropped["not a closed shape"] += 1  # what _finish counts for an approach
        svc.pipeline.segmenter.dropped["no still lead-in"] += 5  # every start while driving: counted only
        svc.step()
        svc.step()
    lines = [r.getMessage() for r in caplog.records if "not a gesture" in r.getMessage()]
    assert lines == ["a run of motion was not a gesture: not a closed shape (1 so far)"]
    svc.close()


def test_cli_rejects_bad_arguments():
    from services.track.service import main

    with pytest.raises(SystemExit) as exc:
        main([])  # no --robot
    assert exc.value.code == 2
    with pytest.raises(SystemExit) as exc:
        main(["--robot", "r1", "--depth-method", "median"])
    assert exc.value.code == 2
    with pytest.raises(SystemExit) as exc:
        main(["--robot", "r1", "--min-score", "3"])
    assert exc.value.code == 2


def test_zenoh_process_end_to_end(free_port):
    """`waggle track` as a process: synthetic frames in over zenoh on loopback, estimates out."""
    import zenoh

    from shared.messages import decode

    endpoint = f"tcp/127.0.0.1:{free_port}"
    env = dict(os.environ, WAGGLE_LOG_LEVEL="WARNING")
    proc = subprocess.Popen([sys.executable, "-m", "shared.cli", "track", "--robot", ROBOT, "--listen", endpoint,
                             "--no-multicast"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("connect/endpoints", f'["{endpoint}"]')
    conf.insert_json5("scouting/multicast/enabled", "false")
    got: list[TrackEstimate] = []
    try:
        with zenoh.open(conf) as session:
            session.declare_subscriber(keys.track_estimate(ROBOT),
                                       lambda s: got.append(decode(s.payload.to_bytes(), TrackEstimate)))
            deadline = time.monotonic() + 20.0
            k = 0
            while not got and time.monotonic() < deadline:
                session.put(keys.camera_info(ROBOT), encode(INFO))
                depth, det = _frame(k)
                session.put(keys.depth(ROBOT), encode(depth))
                session.put(keys.detections(ROBOT), encode(det))
                k += 1
                time.sleep(0.05)
            assert got, "no TrackEstimate within 20 s"
            assert got[0].x == pytest.approx(2.0, abs=0.05)
    finally:
        stop_process(proc, grace_s=5.0)
    assert proc.returncode == 0, proc.stderr.read().decode()[-2000:]


def test_pipeline_segments_a_gesture_from_depth_frames():
    """Depth frames of a messenger drawing a triangle at 0.2 m/s -> one GestureTrace with eq. 1's T."""
    from services.track.simulate import sample_motion, triangle_phases

    phases, (t0, t1) = triangle_phases(0.2, lead_still_s=7.0, tail_still_s=4.0)
    total = sum(p.duration_s for p in phases) + 0.5
    t = np.arange(0.0, total, 1 / 30)
    poses = sample_motion(phases, t, x0=2.0, y0=0.0, yaw0=math.pi)
    rec = Recorder()
    # the simulated profile changes speed instantly, like the paper's: no ramp correction
    ideal = SegmentParams(accel_m_s2=math.inf, decel_m_s2=math.inf)
    pipe = TrackPipeline(TrackParams(segment=ideal), reject=rec)
    pipe.on_camera_info(INFO)
    pipe.on_odom(Odometry(x=0.5, y=-1.0, yaw=0.0))
    rng = np.random.default_rng(0)
    gestures = []
    for k, (x, y, _) in enumerate(poses):
        mm, _, box = render_cylinder_depth(INFO, (x, y), 0.075, 0.2, Scene(), rng)
        pipe.on_depth(Image.from_array(mm, "depth_mm", frame_seq=k, stamp=k / 30))
        det = Detections(frame_seq=k, frame_stamp=k / 30, width=W, height=H,
                         boxes=[Box(label="messenger", score=0.9, x1=box[0], y1=box[1], x2=box[2], y2=box[3])])
        gestures += [r.gesture for r in pipe.on_detections(det, now_wall=0.0) if r.gesture is not None]
    assert len(gestures) == 1, rec.rejects
    g = gestures[0]
    assert abs(g.duration_s - (t1 - t0)) < 0.1
    assert (g.observer_x, g.observer_y) == (0.5, -1.0)
    # the trace is the triangle drawn on the ground plane: its vertices within a few cm
    pts = np.c_[g.x, g.y]
    for vx, vy in poses[np.searchsorted(t, [t0, t0 + 6.0, t0 + 12.0]), :2]:
        assert np.min(np.hypot(pts[:, 0] - vx, pts[:, 1] - vy)) < 0.05


def test_service_with_two_workers_out_of_order():
    """Two detect workers: results of frames 0..5 arrive as 0, 2, 1, 4, 3, 5; estimates go out in frame order.

    (The very first result is handled at once, whatever its number.)
    """
    bus = InProcessBus()
    svc = TrackService(bus.transport(), ROBOT, worker="w0")
    probe = Service(bus.transport(), ROBOT, "probe", worker="p0")
    est = probe.queue(keys.track_estimate(ROBOT), TrackEstimate, maxlen=100)
    probe.publish(keys.camera_info(ROBOT), INFO)
    frames = [_frame(k, 2.0 + 0.01 * k) for k in range(6)]
    for depth, _ in frames:
        probe.publish(keys.depth(ROBOT), depth)
        svc.step()
    for k in (0, 2, 1, 4, 3, 5):
        det = frames[k][1]
        det.worker = "a" if k % 2 == 0 else "b"
        probe.publish(keys.detections(ROBOT), det)
        svc.step()
    assert [round(e.stamp * 30) for e in est.drain()] == [0, 1, 2, 3, 4, 5]
    assert svc.rejects["stale detections"] == 0
    svc.close()
    probe.close()


def test_camera_restart_is_not_stale_forever():
    pipe, rec = _pipeline()
    for k in range(200, 205):
        depth, det = _frame(k)
        pipe.on_depth(depth)
        pipe.on_detections(det, now_wall=0.0)
    depth, det = _frame(0)  # the camera (or simulator) restarted: frame numbers and stamps begin again
    pipe.on_depth(depth)
    out = pipe.on_detections(det, now_wall=0.0)
    assert [r.frame_seq for r in out] == [0] and out[0].estimate is not None
    assert "camera restarted" in rec.rejects and "stale detections" not in rec.rejects


def test_observer_turning_in_place_is_not_target_motion():
    """The observer turns at 0.5 rad/s (odometry) while the messenger stands still: no speed, no gating."""
    from shared.camera import map_to_robot

    pipe, rec = _pipeline()
    rng = np.random.default_rng(0)
    ests = []
    for k in range(30):
        yaw = 0.5 * k / 30
        pipe.on_odom(Odometry(x=0.0, y=0.0, yaw=yaw, angular=0.5, stamp=k / 30))
        tx, ty = map_to_robot(2.0, 0.0, 0.0, 0.0, yaw)  # the still target, seen from the turning observer
        depth, det = _frame(k, float(tx), float(ty), rng)
        pipe.on_depth(depth)
        ests += [r.estimate for r in pipe.on_detections(det, now_wall=0.0)]
    last = ests[-1]
    tx, ty = map_to_robot(2.0, 0.0, 0.0, 0.0, 0.5 * 29 / 30)
    assert (last.x, last.y) == pytest.approx((float(tx), float(ty)), abs=0.05)  # in the observer's frame
    assert (last.map_x, last.map_y) == pytest.approx((2.0, 0.0), abs=0.05)
    assert math.hypot(last.vx, last.vy) < 0.1
    assert "gated measurement" not in rec.rejects


def test_pose_flag_puts_the_observer_on_the_map():
    """--pose is the odometry origin's map pose: gesture traces then carry map poses, so goals are map goals."""
    import math

    from services.track.pipeline import TrackPipeline
    from services.track.service import build_parser, params_from_args
    from shared.messages import Odometry

    args = build_parser().parse_args(["--robot", "package", "--pose", "2.5,3.0,1.5707963"])
    pipeline = TrackPipeline(params_from_args(args))
    pipeline.on_odom(Odometry(x=1.0, y=0.0, yaw=0.5))
    x, y, yaw = pipeline._observer_map_pose((1.0, 0.0, 0.5))
    assert (x, y) == pytest.approx((2.5, 4.0), abs=1e-6)
    assert yaw == pytest.approx(math.pi / 2 + 0.5, abs=1e-6)
    with pytest.raises(SystemExit):
        build_parser().parse_args(["--robot", "package", "--pose", "1,nan,0"])


def test_service_tracks_a_followed_person_on_depth_and_never_cuts_her_walk_into_gestures():
    """``follow=("person",)``: her own depth track goes out under her label beside the messenger's; her walk gives
    no gesture trace, and the messenger's track is the same as without her."""
    bus = InProcessBus()
    svc = TrackService(bus.transport(), ROBOT, worker="w0", follow=("person",))
    plain = TrackService(bus.transport(), ROBOT + "2", worker="w1")
    probe = Service(bus.transport(), ROBOT, "probe", worker="p0")
    est = probe.queue(keys.track_estimate(ROBOT), TrackEstimate, maxlen=200)
    plain_est = probe.queue(keys.track_estimate(ROBOT + "2"), TrackEstimate, maxlen=200)
    traces = probe.queue(keys.gesture_trace(ROBOT), GestureTrace, maxlen=10)
    for robot in (ROBOT, ROBOT + "2"):
        probe.publish(keys.camera_info(robot), INFO)
    torso = GroundParams().radius_for("person")  # [m] the depth reading's offset to her centre
    for k in range(60):  # she walks away at 0.6 m/s, 0.8 m to the messenger's right
        rng = np.random.default_rng(k)
        m_mm, _, m_box = render_cylinder_depth(INFO, (2.0, 0.3), 0.075, 0.2, Scene(), rng)
        p_mm, _, p_box = render_cylinder_depth(INFO, (2.5 + 0.02 * k, -0.8), torso, 1.75, Scene(), rng)
        mm = np.where((p_mm > 0) & ((m_mm == 0) | (p_mm < m_mm)), p_mm, m_mm)
        boxes = [Box(label="messenger", score=0.9, x1=m_box[0], y1=m_box[1], x2=m_box[2], y2=m_box[3]),
                 Box(label="person", score=0.8, x1=p_box[0], y1=p_box[1], x2=p_box[2], y2=p_box[3])]
        for robot in (ROBOT, ROBOT + "2"):
            probe.publish(keys.depth(robot), Image.from_array(mm, "depth_mm", frame_seq=k, stamp=k / 30))
            probe.publish(keys.detections(robot), Detections(frame_seq=k, frame_stamp=k / 30, width=W, height=H,
                                                            boxes=[Box(**vars(b)) for b in boxes]))
        svc.step()
        plain.step()
    got = est.drain()
    person = [e for e in got if e.label == "person"]
    messenger = [e for e in got if e.label == "messenger"]
    assert len(person) == 60 and len(messenger) == 60
    assert (person[-1].x, person[-1].y) == pytest.approx((2.5 + 0.02 * 59, -0.8), abs=0.1)
    assert person[-1].vx == pytest.approx(0.6, abs=0.2)
    assert [(e.x, e.y) for e in messenger] == [(e.x, e.y) for e in plain_est.drain()]
    assert traces.drain() == []
    svc.close()
    plain.close()
    probe.close()


def test_cli_follow_labels():
    from services.track.service import build_parser

    assert build_parser().parse_args(["--robot", "r"]).follow == ("person",)
    assert build_parser().parse_args(["--robot", "r", "--follow", ""]).follow == ()
    assert build_parser().parse_args(["--robot", "r", "--follow", "person,cart"]).follow == ("person", "cart")
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args(["--robot", "r", "--follow", "a b"])
    assert exc.value.code == 2
