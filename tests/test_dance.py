"""The messenger's controllers on a unicycle with odometry noise, and the dance service."""

from __future__ import annotations

import math

import numpy as np
import pytest

from services.classify.classifier import classify, load_config
from services.dance import approach
from services.dance import service as dance_service
from services.dance.approach import Approach, GestureApproachParams, gesture_approach_command
from services.dance.controller import DanceController
from services.dance.frames import target_in_package_frame
from services.dance.shapes import plan_shape
from services.dance.unicycle import Unicycle, UnicycleParams
from services.decode.decoder import fit_triangle
from shared import equations, keys
from shared.gesture_code import GestureCode
from shared.messages import CmdVel, GestureProgress, HumanCommand, LaserScan, Odometry, encode
from shared.service import InProcessBus, Service

NOISY = UnicycleParams(odom_scale_sigma=0.01, odom_turn_sigma=0.005, odom_heading_walk_rad_sqrt_s=0.002)
DT = 1.0 / 30.0
STANDOFF = 2.5  # [m] messenger in front of the observer, facing it


def run_plan(plan, params=None, seed=0, abort_at=None, stall=None):
    """Drive a plan on the unicycle. Rows: (time the command was issued, observer-frame x, y after the
    step, true speed, commanded linear, commanded angular); the observer is at the origin facing +x.

    ``stall`` = (t0, t1) [s]: the controller is not stepped then (a starved process) and the base,
    its command timed out, is told to stop, as the simulator's base does."""
    ctl = DanceController(plan)
    sim = Unicycle(params, seed=seed)
    rows, progress = [], []
    while not ctl.done and sim.t < 200:
        if abort_at is not None and sim.t >= abort_at and not ctl.aborted:
            ctl.abort()
        if ctl.aborted and sim.t >= abort_at + 1.0:
            break
        t_cmd = sim.t
        if stall is not None and stall[0] <= sim.t < stall[1]:
            sim.step(CmdVel(), DT)
            continue
        cmd, prog = ctl.step(sim.odometry(), sim.t)
        progress.append(prog)
        sim.step(cmd, DT)
        rows.append((t_cmd, STANDOFF - sim.x, -sim.y, sim.v, cmd.linear, cmd.angular))
    return np.array(rows), progress, ctl


def drawn_theta_and_duration(path):
    """Vertex direction of the triangle really drawn and the time from leaving the start vertex to
    the end of the last corner turn (true motion + the final turn's 4 s, as in eq. 1)."""
    t, x, y, v = path[:, 0], path[:, 1], path[:, 2], path[:, 3]
    fit = fit_triangle(t, x, y)
    moving = np.flatnonzero(np.abs(v) > 1e-3)
    return fit.theta_rad, t[moving[-1]] - t[moving[0]] + 4.0


@pytest.mark.parametrize("v", [0.05, 0.2])
def test_triangle_tells_theta_and_lasts_eq1(v):
    thetas = np.radians(np.arange(-150, 151, 30))
    e_theta, e_t = [], []
    for i, th in enumerate(thetas):
        path, progress, ctl = run_plan(plan_shape("triangle", th, v), NOISY, seed=i)
        theta, duration = drawn_theta_and_duration(path)
        e_theta.append(float(equations.angle_errors_deg(theta, th)))
        e_t.append(duration - float(equations.triangle_duration_s(v)))
        assert progress[-1].done and progress[-1].fraction == 1.0
        assert np.all(np.diff([p.fraction for p in progress]) >= -1e-12)
        assert np.max(np.abs(path[:, 4])) <= 0.22 + 1e-9
    # odometry error bends the drawn triangle a little; the intended direction is kept
    assert np.max(np.abs(e_theta)) < 4.0 and equations.rmse(e_theta) < 2.5
    # eq. 1 durations, within the acceleration ramps
    assert np.max(np.abs(e_t)) < 0.25


def test_noise_free_triangle_is_exact():
    for th in np.radians([-150, -30, 0, 30, 120]):
        path, _, _ = run_plan(plan_shape("triangle", th, 0.1))
        theta, duration = drawn_theta_and_duration(path)
        assert float(equations.angle_errors_deg(theta, th)) == pytest.approx(0.0, abs=0.3)
        assert duration == pytest.approx(24.0, abs=0.25)


def test_triangle_turns_the_shorter_way():
    for th_deg in range(-180, 180, 10):
        plan = plan_shape("triangle", math.radians(th_deg), 0.1)
        align = [s for s in plan.segments if s.phase == "align"]
        assert not align or abs(align[0].amount) <= math.radians(150) + 1e-9
    assert not [s for s in plan_shape("triangle", math.radians(30), 0.1).segments if s.phase == "align"]
    assert plan_shape("triangle", math.radians(30), 0.1).ccw and not plan_shape("triangle", math.radians(-30), 0.1).ccw


@pytest.mark.parametrize("shape", ["square", "circle"])
def test_square_and_circle_are_closed_comparable_and_recognised(shape):
    cfg = load_config()
    for rot in (0.0, 0.7, -2.0):
        path, _, _ = run_plan(plan_shape(shape, rot), NOISY, seed=3)
        t, x, y = path[:, 0], path[:, 1], path[:, 2]
        size = max(np.ptp(x), np.ptp(y))
        assert 0.3 < size < 0.6
        assert math.hypot(x[-1] - x[0], y[-1] - y[0]) < 0.05
        assert classify(t, x, y, cfg).shape == shape


@pytest.mark.parametrize("shape", ["circle", "square", "triangle"])
@pytest.mark.parametrize("stall_s", [0.5, 1.0])
def test_a_shape_stalled_midway_is_still_drawn_whole(shape, stall_s):
    """A messenger whose process is starved for a moment (its base stops on the command timeout) still
    draws the whole shape, on time: it catches up along the shape's own path, not across it, and the
    segments after a late one keep the planned schedule."""
    cfg = load_config()
    plan = plan_shape(shape, 0.7)
    moving = [seg for seg in plan.segments if seg.kind in ("arc", "line")]
    begin = sum(seg.duration_s for seg in plan.segments[:plan.segments.index(moving[0])])
    for frac in (0.3, 0.6):  # into the first moving segment, and well into the shape
        t0 = begin + frac * (plan.total_s - begin)
        path, progress, _ = run_plan(plan, NOISY, seed=4, stall=(t0, t0 + stall_s))
        t, x, y = path[:, 0], path[:, 1], path[:, 2]
        assert progress[-1].done
        assert math.hypot(x[-1] - x[0], y[-1] - y[0]) < 0.05, (frac, x[-1] - x[0], y[-1] - y[0])
        assert 0.3 < max(np.ptp(x), np.ptp(y)) < 0.6
        assert classify(t, x, y, cfg).shape == shape
        if shape == "triangle":  # and on time: T carries the distance (0.28 m per second with the paper's code)
            _, duration = drawn_theta_and_duration(path)
            assert duration == pytest.approx(float(equations.triangle_duration_s(0.1)), abs=0.25)


def test_stop_aborts_at_once():
    path, progress, ctl = run_plan(plan_shape("square", 0.0), abort_at=10.0)
    after = path[path[:, 0] >= 10.0]
    assert ctl.aborted and progress[-1].aborted and not progress[-1].done
    assert np.all(after[:, 4] == 0.0) and np.all(after[:, 5] == 0.0)
    cmd, prog = ctl.step(Odometry(stamp=12.0), 12.0)
    assert (cmd.linear, cmd.angular, prog.phase) == (0.0, 0.0, "aborted")


def _box_of(sim, target, info, height_m=1.45, half_width_m=0.15):
    """The package robot's box in the messenger's camera (pinhole projection of its front face), or None."""
    from shared.camera import project

    dx, dy = target[0] - sim.x, target[1] - sim.y
    fwd = math.cos(sim.yaw) * dx + math.sin(sim.yaw) * dy
    left = -math.sin(sim.yaw) * dx + math.cos(sim.yaw) * dy
    rng = math.hypot(fwd, left)
    # the face toward the messenger, half_width_m either side of the centre line
    ux, uy = fwd / rng, left / rng
    face = [(fwd - 0.12 * ux + s * -uy * half_width_m, left - 0.12 * uy + s * ux * half_width_m, z)
            for s in (-1, 1) for z in (0.0, height_m)]
    if fwd < 0.3:
        return None
    u, v, z = project(np.array(face), info)
    x1, x2 = float(np.min(u)), float(np.max(u))
    y1, y2 = float(np.min(v)), float(np.max(v))
    if x2 < 0 or x1 > info.width:
        return None
    return max(0.0, x1), max(0.0, y1), min(float(info.width), x2), min(float(info.height), y2)


@pytest.mark.parametrize("start, standoff", [((0.0, 0.0, 0.4), 2.0), ((3.2, -0.5, 0.2), 1.5)])
def test_approach_converges_head_on_from_detections(start, standoff):
    """Closed loop: unicycle + projected boxes (bottom edge on the floor; top cut when close)."""
    from shared.camera import intrinsics_from_fov

    info = intrinsics_from_fov(640, 480, 62.2, mount_height_m=0.22, tilt_down_rad=math.radians(-12), mount_x_m=0.05)
    params = GestureApproachParams(standoff_m=standoff)
    sim = Unicycle(UnicycleParams(), seed=0, x=start[0], y=start[1], yaw=start[2])
    target = (4.0, -1.0)
    ap = Approach(params)
    while not ap.done and sim.t < 60:
        box = _box_of(sim, target, info)
        b, r = approach.target_from_box(*box, info, params.target_height_m) if box else (None, None)
        sim.step(ap.step(b, r, sim.t), DT)
    assert ap.done
    dist = math.hypot(target[0] - sim.x, target[1] - sim.y)
    bearing = equations.wrap_angle(math.atan2(target[1] - sim.y, target[0] - sim.x) - sim.yaw)
    # range is to the near face (0.12 m in front of the centre)
    assert dist - 0.12 == pytest.approx(standoff, abs=0.12) and abs(float(bearing)) < math.radians(2)


def test_range_from_box_edges():
    from shared.camera import intrinsics_from_fov, project

    info = intrinsics_from_fov(640, 480, 62.2, mount_height_m=0.22, tilt_down_rad=math.radians(-12))
    u, v, _ = project(np.array([[3.0, 0.5, 0.0], [3.0, 0.5, 1.45]]), info)
    b, r = approach.target_from_box(float(u[0]) - 20, float(v[1]), float(u[0]) + 20, float(v[0]), info, 1.45)
    assert r == pytest.approx(math.hypot(3.0, 0.5), abs=1e-6) and b == pytest.approx(math.atan2(0.5, 3.0), abs=0.01)
    # the top cut by the image edge does not matter (the foot gives the range); the bottom cut: no range
    assert approach.target_from_box(300, 0.0, 340, float(v[0]), info, 1.45)[1] == pytest.approx(3.0, abs=0.01)
    assert approach.target_from_box(300, float(v[1]), 340, float(info.height), info, 1.45)[1] is None


def test_approach_searches_when_blind():
    v, w, ok = gesture_approach_command(None, None)
    assert v == 0.0 and w > 0 and not ok


def test_target_in_package_frame_head_on():
    # messenger at (3, 0) facing -x; package robot at the origin facing +x (head-on)
    r, th = target_in_package_frame(-1.0, -1.0, (3.0, 0.0, math.pi), 3.0)
    assert r == pytest.approx(math.sqrt(2)) and math.degrees(th) == pytest.approx(-135.0)



# --------------------------------------------------------------------------
# the service
# --------------------------------------------------------------------------


def _drive(svc, feed, sim, seconds, cmd_inbox):
    """Feed odometry, apply the last cmd_vel to the unicycle, for ``seconds`` of sim time."""
    end = sim.t + seconds
    last = CmdVel()
    while sim.t < end:
        feed.publish(keys.odom("messenger"), encode(sim.odometry()))
        svc.step()
        cmds = cmd_inbox.drain()
        if cmds:
            last = cmds[-1]
        sim.step(last, DT)
    return last


def test_service_draws_on_command_and_stops_on_stop():
    bus = InProcessBus()
    code = GestureCode(name="full_range")
    settings = dance_service.DanceServiceParams(approach=False, odom_origin=(2.5, 0.0, math.pi))  # standoff 2.5 m
    svc = dance_service.DanceService(bus.transport(), "messenger", code, settings, worker="w0")
    probe = Service(bus.transport(), "messenger", "probe", worker="p0")
    cmd_inbox = probe.queue(keys.cmd_vel("messenger"), CmdVel, maxlen=10_000)
    prog_inbox = probe.queue(keys.gesture_progress("messenger"), GestureProgress, maxlen=10_000)
    feed = bus.transport()
    sim = Unicycle(UnicycleParams(), seed=0)
    feed.publish(keys.human_command("messenger"), b"junk")
    # a go_to without target is refused
    feed.publish(keys.human_command("messenger"), encode(HumanCommand(command="go_to", confidence=0.9)))
    _drive(svc, feed, sim, 0.5, cmd_inbox)
    assert svc.mode == "idle" and svc.rejects["go_to without target"] == 1 and svc.rejects["bad HumanCommand"] == 1
    # go_to a map target 2 m left of the package robot, which stands at the origin facing +x
    feed.publish(keys.human_command("messenger"),
                 encode(HumanCommand(command="go_to", confidence=0.9, target_x=0.0, target_y=2.0)))
    _drive(svc, feed, sim, 1.0, cmd_inbox)
    assert svc.mode == "drawing"
    plan = svc.controller.plan
    assert math.degrees(plan.theta_rad) == pytest.approx(90.0, abs=1e-6)
    assert plan.speed_m_s == pytest.approx(code.speed_for_distance(2.0))
    _drive(svc, feed, sim, 15.0, cmd_inbox)
    assert prog_inbox.drain()[-1].phase.startswith(("side", "corner", "align"))
    feed.publish(keys.human_command("messenger"), encode(HumanCommand(command="stop", confidence=1.0)))
    last = _drive(svc, feed, sim, 0.5, cmd_inbox)
    assert (last.linear, last.angular) == (0.0, 0.0) and svc.mode == "idle"
    assert any(p.aborted for p in prog_inbox.drain())
    svc.close()
    probe.close()


def test_service_square_runs_to_done():
    bus = InProcessBus()
    settings = dance_service.DanceServiceParams(approach=False)
    svc = dance_service.DanceService(bus.transport(), "messenger", GestureCode(), settings, worker="w0")
    probe = Service(bus.transport(), "messenger", "probe", worker="p0")
    cmd_inbox = probe.queue(keys.cmd_vel("messenger"), CmdVel, maxlen=10_000)
    prog_inbox = probe.queue(keys.gesture_progress("messenger"), GestureProgress, maxlen=10_000)
    feed = bus.transport()
    sim = Unicycle(UnicycleParams(), seed=0)
    feed.publish(keys.human_command("messenger"), encode(HumanCommand(command="follow_me", confidence=0.9)))
    _drive(svc, feed, sim, 40.0, cmd_inbox)
    progress = prog_inbox.drain()
    assert progress[-1].done and progress[-1].shape == "square" and svc.mode == "idle"
    svc.close()
    probe.close()


def test_service_approaches_from_detections_then_draws():
    from shared.camera import intrinsics_from_fov
    from shared.messages import Box, Detections

    bus = InProcessBus()
    settings = dance_service.DanceServiceParams(approach=True)
    svc = dance_service.DanceService(bus.transport(), "messenger", GestureCode(), settings,
                                     approach=GestureApproachParams(standoff_m=2.0), worker="w0")
    probe = Service(bus.transport(), "messenger", "probe", worker="p0")
    cmd_inbox = probe.queue(keys.cmd_vel("messenger"), CmdVel, maxlen=10_000)
    feed = bus.transport()
    info = intrinsics_from_fov(640, 480, 62.2, mount_height_m=0.22, tilt_down_rad=math.radians(-12), mount_x_m=0.05)
    feed.publish(keys.camera_info("messenger"), encode(info))
    sim = Unicycle(UnicycleParams(), seed=0, yaw=0.3)
    target = (3.5, -0.5)
    feed.publish(keys.human_command("messenger"), encode(HumanCommand(command="follow_messenger", confidence=0.9)))
    last = CmdVel()
    for i in range(int(40 / DT)):
        box = _box_of(sim, target, info)
        boxes = [Box(label="package_robot", score=0.9, x1=box[0], y1=box[1], x2=box[2], y2=box[3])] if box else []
        boxes.append(Box(label="person", score=0.9, x1=0, y1=0, x2=50, y2=200))  # not the target
        feed.publish(keys.detections("messenger"), encode(Detections(frame_seq=i, frame_stamp=sim.t, width=640,
                                                                       height=480, boxes=boxes)))
        feed.publish(keys.odom("messenger"), encode(sim.odometry()))
        svc.step()
        cmds = cmd_inbox.drain()
        last = cmds[-1] if cmds else last
        sim.step(last, DT)
        if svc.mode == "drawing":
            break
    assert svc.mode == "drawing" and svc.controller.plan.shape == "circle"
    assert math.hypot(target[0] - sim.x, target[1] - sim.y) - 0.12 == pytest.approx(2.0, abs=0.15)
    svc.close()
    probe.close()


def test_a_package_robot_box_that_mostly_covers_a_person_is_taken_for_her():
    from services.dance.sighting import PERSON_OVERLAP
    from services.dance.sighting import overlap as _overlap
    from shared.messages import Box

    her = Box(label="person", x1=100, y1=50, x2=160, y2=300)
    inside = Box(label="package_robot", x1=105, y1=60, x2=155, y2=290)
    beside = Box(label="package_robot", x1=300, y1=80, x2=360, y2=280)
    assert _overlap(inside, her) > PERSON_OVERLAP and _overlap(beside, her) == 0.0


def test_a_package_robot_box_the_lidar_sees_through_is_not_followed():
    from shared.camera import intrinsics_from_fov
    from shared.messages import Box, Detections, LaserScan

    bus = InProcessBus()
    svc = dance_service.DanceService(bus.transport(), "messenger", GestureCode(), dance_service.DanceServiceParams(),
                                     worker="w0")
    info = intrinsics_from_fov(640, 480, 62.2, mount_height_m=0.22, tilt_down_rad=math.radians(-12), mount_x_m=0.05)
    sim = Unicycle(UnicycleParams(), seed=0, yaw=0.0)
    box = _box_of(sim, (sim.x + 2.5, sim.y), info)  # a package robot's box 2.5 m straight ahead
    svc.camera_info = info
    svc.last_detections = Detections(frame_seq=1, frame_stamp=1.0, width=640, height=480,
                                     boxes=[Box(label="package_robot", score=0.9, x1=box[0], y1=box[1], x2=box[2],
                                                y2=box[3])])

    def scan(ahead_m: float) -> LaserScan:  # 360 beams, a return at ahead_m within 10 deg of straight ahead
        ranges = [ahead_m if abs(i - 180) <= 10 else 0.0 for i in range(360)]
        return LaserScan(angle_min_rad=-math.pi, angle_increment_rad=2 * math.pi / 360, range_min_m=0.12,
                         range_max_m=3.5, ranges=ranges, stamp=1.0)

    svc.last_scan = scan(2.33)  # its face: the lidar ranges it
    bearing, rng = svc._target_bearing_range(1.0)
    assert abs(bearing) < math.radians(2.0) and rng == pytest.approx(2.33 + 0.177, abs=0.01)
    svc.last_scan = scan(3.4)  # the beams pass where the box puts it and hit a wall behind: nothing is there
    assert svc._target_bearing_range(1.0) == (None, None) and svc.false_boxes == 1
    svc.close()


def test_a_package_robot_nearer_than_its_box_reads_is_ranged_by_the_lidar():
    """The detector draws the box of a robot 0.7-2 m away as if it stood ~2 m off (it never marks the box cut by
    the image's edge; ``dance_ranging_bench --near``): the lidar's nearer face at its bearing is believed then,
    and only then (a box that reads the stand-off keeps the lidar's gate)."""
    from shared.camera import intrinsics_from_fov
    from shared.messages import Box, Detections, LaserScan

    bus = InProcessBus()
    svc = dance_service.DanceService(bus.transport(), "messenger", GestureCode(), dance_service.DanceServiceParams(),
                                     worker="w0")
    info = intrinsics_from_fov(640, 480, 62.2, mount_height_m=0.22, tilt_down_rad=math.radians(-12), mount_x_m=0.05)
    sim = Unicycle(UnicycleParams(), seed=0, yaw=0.0)
    svc.camera_info = info
    face_m = 0.6  # [m] its face, 0.78 m centre to centre
    svc.last_scan = LaserScan(angle_min_rad=-math.pi, angle_increment_rad=2 * math.pi / 360, range_min_m=0.12,
                              range_max_m=3.5, ranges=[face_m if abs(i - 180) <= 20 else 0.0 for i in range(360)],
                              stamp=1.0)
    ranged = {}
    for reads_m in (2.0, 2.6):
        box = _box_of(sim, (sim.x + reads_m, sim.y), info)
        svc.last_detections = Detections(frame_seq=1, frame_stamp=1.0, width=640, height=480,
                                         boxes=[Box(label="package_robot", score=0.9, x1=box[0], y1=box[1],
                                                    x2=box[2], y2=box[3])])
        ranged[reads_m] = svc._target_bearing_range(1.0)[1]
    assert svc.approach_params.near_box_m < 2.5
    assert ranged[2.0] == pytest.approx(face_m + 0.177, abs=0.01)
    # beyond near_box_m the gate holds: a return 1.8 m nearer than the box is something else, the box's range stands
    assert ranged[2.6] > svc.approach_params.near_box_m
    svc.close()


def _messenger_seeing_a_box_on_a_map(grid: np.ndarray, box_ahead_m: float, score: float):
    """A dance service on an 8 x 5 m map (``grid`` at 0.05 m) with the messenger at (1, 2.5) facing +x, and a
    package robot's box as one ``box_ahead_m`` straight ahead would look (lidar scans: the test's)."""
    from shared.camera import intrinsics_from_fov
    from shared.maps import OccupancyMap
    from shared.messages import Box, Detections

    bus = InProcessBus()
    svc = dance_service.DanceService(bus.transport(), "messenger", GestureCode(),
                                     dance_service.DanceServiceParams(odom_origin=(1.0, 2.5, 0.0)), worker="w0",
                                     occupancy=OccupancyMap(grid, resolution=0.05))
    info = intrinsics_from_fov(640, 480, 62.2, mount_height_m=0.22, tilt_down_rad=math.radians(-12), mount_x_m=0.05)
    sim = Unicycle(UnicycleParams(), seed=0, yaw=0.0)
    box = _box_of(sim, (sim.x + box_ahead_m, sim.y), info)
    svc.camera_info, svc.last_odom = info, Odometry(stamp=1.0)
    svc.last_detections = Detections(frame_seq=1, frame_stamp=1.0, width=640, height=480,
                                     boxes=[Box(label="package_robot", score=score, x1=box[0], y1=box[1], x2=box[2],
                                                y2=box[3])])
    return svc


def _scan(ranges) -> LaserScan:
    return LaserScan(angle_min_rad=-math.pi, angle_increment_rad=2 * math.pi / 360, range_min_m=0.12,
                     range_max_m=3.5, ranges=list(ranges), stamp=1.0)


def test_a_lidar_return_from_a_mapped_pole_is_not_taken_for_the_package_robot():
    grid = np.zeros((100, 160), dtype=np.int8)
    grid[49:52, 59:62] = 100  # a pole at (3.0, 2.5): 2 m ahead, on the map
    svc = _messenger_seeing_a_box_on_a_map(grid, 3.0, 0.9)  # the package robot 3 m ahead, behind the pole
    # the pole's face 1.93 m ahead; beside it, within the lidar's 3.5 m, the package robot's face at 2.82 m
    svc.last_scan = _scan(1.93 if abs(i - 180) <= 2 else 2.82 if abs(i - 180) <= 4 else 0.0 for i in range(360))
    bearing, rng = svc._target_bearing_range(1.0)
    # not 1.93 + 0.18 m (the pole's return); the box's own range, about 3 m
    assert rng == pytest.approx(3.0, abs=0.35) and svc.false_boxes == 0
    svc.close()


def test_open_shelving_read_as_the_package_robot_is_not_taken_for_it():
    """Depot development seed 511: shelving on the map (posts with gaps between them) read as a package robot
    2 m ahead. The lidar's beams across the box end on the posts or pass through the gaps with no return: a
    robot standing there, within the lidar's reach, would have stopped them. Beyond its reach the gaps say
    nothing, and the box is believed."""
    grid = np.zeros((100, 160), dtype=np.int8)
    for row in (47, 50, 52):
        grid[row, 59:62] = 100  # three posts of shelving at x = 2.95-3.1 m (2 m ahead), 0.12 m apart
    svc = _messenger_seeing_a_box_on_a_map(grid, 2.1, 0.5)
    # beam i points -180 + i deg: the posts straight ahead and 3-4 deg to either side, gaps between
    posts = [2.0 if abs(i - 180) in (0, 3, 4) else 0.0 for i in range(360)]
    svc.last_scan = _scan(posts)
    assert svc._target_bearing_range(1.0) == (None, None) and svc.false_boxes == 1
    # a package robot 5 m ahead behind the same shelving: beyond the lidar's reach, the gaps say nothing
    far = _messenger_seeing_a_box_on_a_map(grid, 5.0, 0.5)
    far.last_scan = _scan(posts)
    bearing, rng = far._target_bearing_range(1.0)
    assert rng == pytest.approx(5.0, abs=0.5) and far.false_boxes == 0
    svc.close()
    far.close()


def test_a_mapped_wall_read_as_the_package_robot_is_not_followed():
    """A box on a wall (the detector's false package robot on a depot's doorway, development seed 415): every
    lidar beam across it ends on the map, at about the box's range. Not the package robot, range or no range."""
    grid = np.zeros((100, 160), dtype=np.int8)
    grid[:, 72:74] = 100  # a wall across the hall at x = 3.6-3.7 m: 2.6 m ahead
    svc = _messenger_seeing_a_box_on_a_map(grid, 2.6, 0.5)  # what a package robot 2.6 m ahead would look like
    # the wall's face at 2.6 m straight ahead, a little farther to the sides
    ranges = [2.6 / math.cos(math.radians(i - 180)) if abs(i - 180) <= 40 else 0.0 for i in range(360)]
    svc.last_scan = _scan(ranges)
    assert svc._target_bearing_range(1.0) == (None, None) and svc.false_boxes == 1
    # the same box with the package robot truly there, in front of the wall: its face returns first
    svc.last_scan = _scan(2.42 if abs(i - 180) <= 3 else r for i, r in enumerate(ranges))
    bearing, rng = svc._target_bearing_range(1.0)
    assert rng == pytest.approx(2.42 + 0.177, abs=0.02) and svc.false_boxes == 1
    svc.close()


def test_an_idle_messenger_facing_a_wall_turns_to_open_floor_but_not_away_from_a_person():
    from shared.camera import intrinsics_from_fov
    from shared.maps import OccupancyMap
    from shared.messages import Box, Detections, LaserScan, Odometry

    # it stands at (4, 4) facing +x; a wall 1.5 m round it from 120 deg to its right to 59 deg to its left
    grid = np.zeros((160, 160), dtype=np.int8)  # 8 x 8 m at 0.05 m
    for a in np.radians(np.arange(-120.0, 60.0, 0.5)):
        for r in (1.5, 1.55):
            grid[int((4.0 + r * np.sin(a)) / 0.05), int((4.0 + r * np.cos(a)) / 0.05)] = 100
    ranges = [1.5 if 60 <= i < 240 else 0.0 for i in range(360)]  # beam i points -180 + i deg
    # a person stands 1 m ahead, before the wall: the lidar's beams across her box end on her legs
    # (with the wall's returns there instead, the box would be a fixture of the map: tests/test_dance_people.py)
    with_her = [1.0 if 176 <= i <= 184 else r for i, r in enumerate(ranges)]

    def messenger(with_map: bool):
        bus = InProcessBus()
        svc = dance_service.DanceService(bus.transport(), "messenger", GestureCode(),
                                         dance_service.DanceServiceParams(odom_origin=(4.0, 4.0, 0.0)), worker="w0",
                                         occupancy=OccupancyMap(grid if with_map else np.zeros_like(grid), 0.05))
        probe = Service(bus.transport(), "messenger", "probe", worker="p0")
        return bus, svc, probe, probe.queue(keys.cmd_vel("messenger"), CmdVel, maxlen=1000)

    def run(bus, svc, cmds, seconds: float, people: bool) -> list:
        feed = bus.transport()
        feed.publish(keys.camera_info("messenger"), encode(intrinsics_from_fov(640, 480, 62.2, mount_height_m=0.22)))
        out = []
        for i in range(int(seconds / DT)):
            t = svc.last_odom.stamp + DT if svc.last_odom is not None else 0.0
            scan = LaserScan(angle_min_rad=-math.pi, angle_increment_rad=2 * math.pi / 360, range_min_m=0.12,
                             range_max_m=3.5, ranges=with_her if people else ranges, stamp=t)
            feed.publish(keys.scan("messenger"), encode(scan))
            boxes = [Box(label="person", score=0.9, x1=300, y1=50, x2=340, y2=400)] if people else []
            feed.publish(keys.detections("messenger"), encode(Detections(frame_seq=i, frame_stamp=t, width=640,
                                                                           height=480, boxes=boxes)))
            feed.publish(keys.odom("messenger"), encode(Odometry(stamp=t)))
            svc.step()
            sent = cmds.drain()
            out.append(sent[-1].angular if sent else 0.0)  # per step: the turn it commanded (0: none sent)
        return out

    bus, svc, probe, cmds = messenger(with_map=True)
    assert not any(run(bus, svc, cmds, 8.0, people=True))  # a person in front of it: it stays facing her
    turns = run(bus, svc, cmds, 8.0, people=False)  # nobody for 5 s: it turns left, to the open floor
    assert turns[-1] > 0.0 and not any(turns[: int(4.5 / DT)])
    svc.close(), probe.close()
    # the same returns off the map (robots, people round it): nothing to turn away from
    bus, svc, probe, cmds = messenger(with_map=False)
    assert not any(run(bus, svc, cmds, 8.0, people=False))
    svc.close(), probe.close()


def test_a_box_whose_beams_pass_it_onto_mapped_walls_is_a_false_detection():
    """Development seed 413: a box on a depot's wall corner ranges 2.4 m by its height; across it the lidar's
    beams return nothing within reach, or end on the map's walls 3.3 m away, past where a robot's face would
    stop them. Those mapped returns say the place is empty as surely as the beams that returned nothing."""
    grid = np.zeros((100, 160), dtype=np.int8)
    grid[46:54, 86:88] = 100  # a stretch of wall at x = 4.3 m, y 2.3-2.7 m: 3.3 m straight ahead
    svc = _messenger_seeing_a_box_on_a_map(grid, 2.4, 0.45)
    ranges = [0.0] * 360
    for i in range(177, 184):  # the wall, 3 deg either side of straight ahead; beyond it nothing within reach
        ranges[i] = 3.3 / math.cos(math.radians(180 - i))
    svc.last_scan = _scan(ranges)
    assert svc._target_bearing_range(1.0) == (None, None) and svc.false_boxes == 1
    # a package robot there after all: its face returns first
    svc.last_scan = _scan(2.22 if abs(i - 180) <= 4 else r for i, r in enumerate(ranges))
    bearing, rng = svc._target_bearing_range(1.0)
    assert rng == pytest.approx(2.22 + 0.177, abs=0.02) and svc.lidar_ranged


def test_after_a_square_the_person_whose_command_it_carries_out_is_the_one_the_package_robot_follows():
    """follow_messenger after a square: she stands where her command says; the messenger's rendezvous draws towards
    her from the start (development seed 341: by the time it chose its spot it no longer saw her, and drew its
    circle behind the package robot)."""
    grid = np.zeros((100, 160), dtype=np.int8)
    svc = _messenger_seeing_a_box_on_a_map(grid, 3.0, 0.9)
    svc.last_drawn = "square"
    svc.on_command(HumanCommand(command="follow_messenger", confidence=0.9, human="alice", human_x=6.5, human_y=2.0,
                                stamp=1.0))
    assert svc.mode == "approaching" and svc.approacher.follows_person
    svc.approacher.package_xy = (4.0, 2.5)
    assert svc.approacher._toward() == pytest.approx((6.5, 2.0))
    svc.close()


def test_an_idle_messenger_backs_off_from_a_person_whose_face_the_image_cuts_off():
    """MediaPipe finds nobody without a face (docs/pose/envelope.json): she stands so near that her box reaches
    the top of the image, and it backs off slowly, only while nothing is close behind it, at most 1 m."""
    from shared.camera import intrinsics_from_fov
    from shared.messages import Box, Detections

    def run(top_px: float, behind_m: float, seconds: float) -> list[float]:
        bus = InProcessBus()
        svc = dance_service.DanceService(bus.transport(), "messenger", GestureCode(),
                                         dance_service.DanceServiceParams(), worker="w0")
        probe = Service(bus.transport(), "messenger", "probe", worker="p0")
        cmds = probe.queue(keys.cmd_vel("messenger"), CmdVel, maxlen=1000)
        feed = bus.transport()
        feed.publish(keys.camera_info("messenger"), encode(intrinsics_from_fov(640, 480, 62.2, mount_height_m=0.22)))
        x, out = 0.0, []
        for i in range(int(seconds / DT)):
            t = i * DT
            ranges = [behind_m if abs(b - 180) > 60 else 3.0 for b in range(360)]  # beam b points -180 + b deg
            feed.publish(keys.scan("messenger"), encode(_scan(ranges)))
            box = Box(label="person", score=0.9, x1=290, y1=top_px, x2=350, y2=479)
            feed.publish(keys.detections("messenger"), encode(Detections(frame_seq=i, frame_stamp=t, width=640,
                                                                           height=480, boxes=[box])))
            feed.publish(keys.odom("messenger"), encode(Odometry(x=x, stamp=t)))
            svc.step()
            sent = cmds.drain()
            v = sent[-1].linear if sent else (out[-1] if out else 0.0)
            out.append(v)
            x += v * DT  # it moves as it is told
        svc.close(), probe.close()
        return out

    cut = run(0.0, 2.0, 20.0)
    assert min(cut) == pytest.approx(-approach.FacePersonParams().backoff_m_s)
    backed = -sum(cut) * DT
    assert backed == pytest.approx(approach.FacePersonParams().max_backoff_m, abs=0.05) and cut[-1] == 0.0
    assert not any(run(40.0, 2.0, 3.0))  # her head in view: it stays
    assert not any(run(0.0, 0.4, 3.0))  # something 0.4 m behind it: it does not back into it
