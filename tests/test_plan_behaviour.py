"""The behaviour state machine: transitions, bad input, emergency stop, following and goals in closed loop.

The closed loops here use the unicycle base of services.plan.dwa (with the
robot's acceleration limits and its emergency deceleration) and a perfect
tracker; tests against the simulator's World are in test_plan_sim.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from services.plan.behaviour import Behaviour, BehaviourParams
from services.plan.dwa import DWAState, RobotLimits, unicycle_step
from services.plan.follow import FollowParams
from shared.camera import map_to_robot
from shared.maps import OccupancyMap
from shared.messages import BehaviourState, Classification, Goal, HumanCommand, Odometry, TrackEstimate, decode, encode

RES = 0.05


#: The 3 m person-following these scenes were laid out for. The default is 4.5 m, where the package robot's
#: camera has a tall person's face in frame (tests/test_landmark_envelope.py); the following logic is the same.
FOLLOW_HUMAN_3M = FollowParams(set_distance_m=3.0, max_reverse_m_s=0.2)


def open_hall(width_m: float = 20.0, height_m: float = 10.0) -> OccupancyMap:
    grid = np.zeros((int(height_m / RES), int(width_m / RES)), dtype=np.int8)
    grid[:2, :] = grid[-2:, :] = 100
    grid[:, :2] = grid[:, -2:] = 100
    return OccupancyMap(grid=grid, resolution=RES)


class Loop:
    """A robot in a world: behaviour -> base (unicycle) -> odometry, plus perfectly tracked targets."""

    def __init__(self, behaviour: Behaviour, start: DWAState, limits: RobotLimits | None = None, dt: float = 0.05):
        self.b = behaviour
        self.robot = start
        self.start = start
        self.limits = limits or RobotLimits()
        self.dt = dt
        self.t = 0.0
        self.last = None

    def odometry(self) -> Odometry:
        sx, sy, syaw = self.start.x, self.start.y, self.start.yaw
        ox, oy = map_to_robot(np.array([self.robot.x]), np.array([self.robot.y]), sx, sy, syaw)
        return Odometry(x=float(ox[0]), y=float(oy[0]), yaw=math.remainder(self.robot.yaw - syaw, 2 * math.pi),
                        linear=self.robot.v, angular=self.robot.w, stamp=self.t)

    def track(self, label: str, x: float, y: float, vx: float = 0.0, vy: float = 0.0) -> TrackEstimate:
        rx, ry = map_to_robot(np.array([x]), np.array([y]), self.robot.x, self.robot.y, self.robot.yaw)
        c, s = math.cos(-self.robot.yaw), math.sin(-self.robot.yaw)
        return TrackEstimate(label=label, x=float(rx[0]), y=float(ry[0]), vx=c * vx - s * vy, vy=s * vx + c * vy,
                             map_x=x, map_y=y, range_m=math.hypot(rx[0], ry[0]), stamp=self.t)

    def step(self, targets=()):
        self.b.on_odometry(self.odometry(), self.t)
        for label, x, y, vx, vy in targets:
            self.b.on_track(self.track(label, x, y, vx, vy), self.t)
        out = self.b.tick(self.t)
        # Everything published must survive the wire.
        assert decode(encode(out.cmd), type(out.cmd)) == out.cmd
        assert decode(encode(out.state), BehaviourState) == out.state
        self.robot = unicycle_step(self.robot, out.cmd.linear, out.cmd.angular, self.dt, self.limits,
                                   emergency=out.cmd.emergency)
        self.t += self.dt
        self.last = out
        return out


def behaviour_at(start: DWAState, occupancy: OccupancyMap | None = None, **kw) -> Behaviour:
    return Behaviour(occupancy if occupancy is not None else open_hall(),
                     BehaviourParams(start_pose=(start.x, start.y, start.yaw), **kw))


def test_gesture_sequence_to_goal():
    start = DWAState(2.0, 5.0, 0.0)
    loop = Loop(behaviour_at(start), start)
    assert loop.step().state.state == "idle"
    loop.step([("messenger", 4.0, 5.0, 0.0, 0.0)])
    assert loop.b.state == "watching"
    loop.step([("messenger", 4.0, 5.0, 0.1, 0.0)])  # it starts drawing
    assert loop.b.state == "receiving_gesture"
    assert loop.b.on_classification(Classification(shape="triangle", confidence=0.9), loop.t)
    out = loop.step()
    assert out.state.state == "receiving_gesture" and "waiting for its goal" in out.state.detail
    assert out.cmd.linear == 0.0 and out.cmd.angular == 0.0
    assert loop.b.on_goal(Goal(x=8.0, y=5.0), loop.t)
    assert loop.b.state == "going_to_goal"
    for _ in range(400):
        if loop.step().state.state != "going_to_goal":
            break
    # arrived: it turns to face where it last saw the messenger, so the next gesture is in view
    assert loop.b.state == "watching" and "reached" in loop.b.detail
    assert math.hypot(loop.robot.x - 8.0, loop.robot.y - 5.0) < 0.15
    for _ in range(200):
        out = loop.step()
        if out.cmd.angular == 0.0 and loop.b.detail.startswith("facing"):
            break
    assert abs(math.remainder(loop.robot.yaw - math.pi, 2 * math.pi)) < math.radians(12)
    assert loop.step().cmd.angular == 0.0 and loop.b.state == "watching"
    for _ in range(int(6.0 / loop.dt)):  # no messenger in view: back to idle after the watch timeout
        loop.step()
    assert loop.b.state == "idle"


def test_without_face_messenger_arrival_is_idle():
    start = DWAState(2.0, 5.0, 0.0)
    loop = Loop(behaviour_at(start, face_messenger=False), start)
    loop.step([("messenger", 4.0, 5.0, 0.0, 0.0)])
    loop.b.on_goal(Goal(x=6.0, y=5.0), loop.t)
    for _ in range(400):
        if loop.step().state.state != "going_to_goal":
            break
    assert loop.b.state == "idle" and "reached" in loop.b.detail


def test_human_commands_can_be_limited_but_stop_always_works():
    b = behaviour_at(DWAState(2.0, 5.0, 0.0), human_commands=("follow_me",))
    assert not b.on_command(HumanCommand(command="go_to", confidence=0.9, target_x=6.0, target_y=5.0), 0.0)
    assert not b.on_command(HumanCommand(command="follow_messenger", confidence=0.9), 0.1)
    assert b.state == "idle"
    assert b.on_command(HumanCommand(command="follow_me", confidence=0.9), 0.2)
    assert b.on_command(HumanCommand(command="stop", confidence=0.9), 0.3)
    assert b.state == "stopped"


def test_circle_and_square_select_the_follow_target():
    b = behaviour_at(DWAState(2.0, 5.0, 0.0))
    b.on_classification(Classification(shape="circle", confidence=0.8), 0.0)
    assert b.state == "following_messenger"
    b.on_classification(Classification(shape="square", confidence=0.8), 1.0)
    assert b.state == "following_human"


@pytest.mark.parametrize("shape, confidence", [("unknown", 0.9), ("circle", 0.1), ("triangle", 0.2)])
def test_unknown_or_unsure_shapes_cause_no_motion(shape, confidence):
    start = DWAState(2.0, 5.0, 0.0)
    loop = Loop(behaviour_at(start), start)
    loop.step([("messenger", 4.0, 5.0, 0.0, 0.0)])
    before = loop.b.state
    assert not loop.b.on_classification(Classification(shape=shape, confidence=confidence), loop.t)
    for _ in range(10):
        out = loop.step([("messenger", 4.0, 5.0, 0.0, 0.0)])
        assert (out.cmd.linear, out.cmd.angular) == (0.0, 0.0)
    assert loop.b.state == before
    assert "ignored" in loop.b.detail


def test_an_unknown_shape_says_the_classifiers_reason():
    b = behaviour_at(DWAState(2.0, 5.0, 0.0))
    b.on_classification(Classification(shape="unknown", reason="not closed (ends 0.20 m apart)"), 0.0)
    assert "not closed (ends 0.20 m apart)" in b.detail and "no motion" in b.detail


def walled_box() -> OccupancyMap:
    m = open_hall()
    m.grid[:, 200] = 100  # a full-height wall at x = 10 m: the east half is unreachable
    return m


@pytest.mark.parametrize("goal, words", [
    ((15.0, 5.0), "unreachable"),
    ((50.0, 5.0), "off the map"),
    ((10.02, 5.0), "inside an obstacle"),
])
def test_bad_goals_give_no_motion_and_a_clear_status(goal, words):
    start = DWAState(2.0, 5.0, 0.0)
    loop = Loop(behaviour_at(start, walled_box()), start)
    loop.step()
    assert not loop.b.on_goal(Goal(x=goal[0], y=goal[1]), loop.t)
    for _ in range(5):
        out = loop.step()
        assert (out.cmd.linear, out.cmd.angular) == (0.0, 0.0)
    assert out.state.state == "idle"
    assert words in out.state.detail and "no motion" in out.state.detail


def test_nan_go_to_target_is_refused():
    start = DWAState(2.0, 5.0, 0.0)
    loop = Loop(behaviour_at(start), start)
    loop.step()
    cmd = HumanCommand(command="go_to", confidence=0.9, target_x=math.nan, target_y=3.0)
    assert not loop.b.on_command(cmd, loop.t)
    out = loop.step()
    assert out.cmd.linear == 0.0 and "not finite" in out.state.detail


def test_no_odometry_means_no_motion():
    b = behaviour_at(DWAState(2.0, 5.0, 0.0))
    assert not b.on_goal(Goal(x=5.0, y=5.0), 0.0)
    assert "no fresh odometry" in b.detail
    assert not b.on_odometry(Odometry(x=math.nan), 0.0)


def drive_to_full_speed(loop: Loop, goal=(18.0, 5.0)) -> None:
    loop.step()
    assert loop.b.on_goal(Goal(x=goal[0], y=goal[1]), loop.t)
    for _ in range(200):
        loop.step()
        if loop.robot.v >= loop.limits.max_linear_m_s - 1e-6:
            return
    raise AssertionError(f"never reached full speed (v = {loop.robot.v})")


@pytest.mark.parametrize("state", ["going_to_goal", "following_human", "following_messenger", "watching",
                                   "receiving_gesture", "idle"])
def test_stop_from_any_state(state):
    start = DWAState(1.0, 5.0, 0.0)
    loop = Loop(behaviour_at(start), start)
    loop.step()
    b = loop.b
    if state == "going_to_goal":
        b.on_goal(Goal(x=15.0, y=5.0), loop.t)
    elif state == "following_human":
        b.on_command(HumanCommand(command="follow_me", confidence=0.9), loop.t)
    elif state == "following_messenger":
        b.on_classification(Classification(shape="circle", confidence=0.9), loop.t)
    elif state == "watching":
        b.on_track(loop.track("messenger", 3.0, 5.0), loop.t)
    elif state == "receiving_gesture":
        b.on_track(loop.track("messenger", 3.0, 5.0), loop.t)
        b.on_track(loop.track("messenger", 3.0, 5.0, 0.2, 0.0), loop.t)
    assert b.state == state
    assert b.on_command(HumanCommand(command="stop", confidence=0.6, human="alice"), loop.t)
    out = loop.step()
    assert out.state.state == "stopped" and out.cmd.emergency
    assert (out.cmd.linear, out.cmd.angular) == (0.0, 0.0)
    # Gestures and goals do not resume; an explicit human command does.
    assert not b.on_classification(Classification(shape="circle", confidence=0.9), loop.t)
    assert not b.on_goal(Goal(x=5.0, y=5.0), loop.t)
    assert loop.step().state.state == "stopped"
    assert b.on_command(HumanCommand(command="follow_me", confidence=0.9), loop.t)
    assert loop.step().state.state == "following_human"


def test_stop_halts_from_full_speed_within_0_2_s_of_sim_time():
    start = DWAState(1.0, 5.0, 0.0)
    loop = Loop(behaviour_at(start), start, dt=0.01)
    drive_to_full_speed(loop)
    t_stop = loop.t
    loop.b.on_command(HumanCommand(command="stop", confidence=0.9), loop.t)
    while loop.robot.v > 1e-9:
        loop.step()
        assert loop.t - t_stop < 1.0
    assert loop.t - t_stop <= 0.2 + 1e-9
    assert loop.last.state.state == "stopped"


def target_path(t: float, speed: float = 0.3, x_start: float = 3.0) -> tuple[float, float, float, float]:
    """A target walking east for 15 s, then a quarter circle north: position [m] and velocity [m/s] at time t [s]."""
    x0 = x_start + speed * 15.0  # where the straight part ends and the curve (radius 3 m, centre (x0, 6)) begins
    if t < 15.0:
        return x_start + speed * t, 3.0, speed, 0.0
    phi = min((t - 15.0) * speed / 3.0 - math.pi / 2, 0.0)
    moving = phi < 0.0
    return (x0 + 3.0 * math.cos(phi), 6.0 + 3.0 * math.sin(phi),
            -speed * math.sin(phi) if moving else 0.0, speed * math.cos(phi) if moving else 0.0)


@pytest.mark.parametrize("label, command", [("person", "follow_me"), ("messenger", "follow_messenger")])
def test_following_holds_the_set_distance(label, command):
    start = DWAState(1.5, 3.0, 0.0)
    loop = Loop(behaviour_at(start), start, dt=0.05)
    loop.step()
    assert loop.b.on_command(HumanCommand(command=command, confidence=0.9), loop.t)
    fparams = loop.b.params.follow_human if label == "person" else loop.b.params.follow_messenger
    # a person starts 1.5 m nearer than its set distance (it backs off); the messenger 1 m (it waits)
    x_start = start.x + fparams.set_distance_m - 1.5 if label == "person" else 3.0
    errors = []
    while loop.t < 40.0:
        x, y, vx, vy = target_path(loop.t, x_start=x_start)
        loop.step([(label, x, y, vx, vy)])
        if loop.t > 5.0:  # after closing the initial gap
            errors.append(math.hypot(x - loop.robot.x, y - loop.robot.y) - fparams.set_distance_m)
    errors = np.abs(errors)
    assert errors.max() <= 0.2, f"max distance error {errors.max():.3f} m"
    assert loop.b.state == ("following_human" if label == "person" else "following_messenger")


def test_following_holds_still_when_the_target_is_lost():
    start = DWAState(1.5, 3.0, 0.0)
    loop = Loop(behaviour_at(start, follow_lost_s=2.0, follow_human=FOLLOW_HUMAN_3M), start)
    loop.step()
    loop.b.on_command(HumanCommand(command="follow_me", confidence=0.9), loop.t)
    for _ in range(20):
        loop.step([("person", 5.0, 3.0, 0.0, 0.0)])
    assert loop.robot.v > 0.1
    for _ in range(20):
        out = loop.step()
    assert out.cmd.linear == 0.0 and "target lost" in out.state.detail
    for _ in range(40):
        out = loop.step()
    assert out.state.state == "watching"


def test_a_follow_target_inside_a_mapped_shelf_is_not_followed():
    """The detector's false person on a shelf's face, tracked on depth inside the shelf (development seed depot
    476): not followed; the real person beside it is."""
    grid = open_hall().grid.copy()
    grid[50:70, 140:160] = 100  # a shelf, x 7-8 m, y 2.5-3.5 m
    start = DWAState(2.0, 3.0, 0.0)
    loop = Loop(behaviour_at(start, OccupancyMap(grid=grid, resolution=RES), follow_lost_s=2.0,
                             follow_human=FOLLOW_HUMAN_3M), start)
    loop.step()
    loop.b.on_command(HumanCommand(command="follow_me", confidence=0.9), loop.t)
    for _ in range(20):  # only the false one, 0.05 m inside the shelf's face
        out = loop.step([("person", 7.05, 3.0, 0.0, 0.0)])
    assert loop.robot.v == 0.0 and "target lost" in out.state.detail
    for _ in range(40):  # she stands in front of the shelf
        out = loop.step([("person", 7.05, 3.0, 0.0, 0.0), ("person", 6.0, 4.5, 0.0, 0.0)])
    assert loop.robot.v > 0.1 and out.state.state == "following_human" and "depth" in out.state.detail
    bearing = math.atan2(4.5 - loop.robot.y, 6.0 - loop.robot.x) - loop.robot.yaw
    assert abs(math.degrees(math.remainder(bearing, 2 * math.pi))) < 10.0


def test_a_lost_follow_target_is_looked_for_where_it_was_last_seen():
    from shared.camera import intrinsics_from_fov

    info = intrinsics_from_fov(640, 480, 69.4, mount_height_m=0.9, tilt_down_rad=math.radians(15), mount_x_m=0.1)
    start = DWAState(1.5, 3.0, 0.0)
    loop = Loop(behaviour_at(start), start)
    loop.step()
    loop.b.on_command(HumanCommand(command="follow_me", confidence=0.9), loop.t)
    her = (4.5, 4.3)  # 23 deg to its left, 3.3 m away
    loop.b.on_detections(boxes_of(loop, info, "person", *her, 1.75, 0.12), info, loop.t)
    loop.step()
    # it turned away meanwhile (after the messenger, say): she is out of its view, 57 deg to its left
    loop.robot = DWAState(loop.robot.x, loop.robot.y, -0.6)
    for _ in range(15):  # its box is stale after track_timeout_s (0.5 s)
        out = loop.step()
    assert "turning to where it was seen" in out.state.detail and out.cmd.angular > 0.0 and out.cmd.linear == 0.0
    for _ in range(80):
        out = loop.step()
    assert "holding still" in out.state.detail  # facing where it saw her, it waits for her there
    seen_at = math.atan2(her[1] - loop.robot.y, her[0] - loop.robot.x)
    assert abs(math.remainder(loop.robot.yaw - seen_at, 2 * math.pi)) <= math.radians(12.0)


def test_following_steers_round_a_robot_standing_in_the_way():
    # the messenger that just drew stands between it and the person it is to follow
    start = DWAState(1.5, 3.0, 0.0)
    loop = Loop(behaviour_at(start, open_hall(), follow_human=FOLLOW_HUMAN_3M), start)
    loop.step()
    loop.b.on_command(HumanCommand(command="follow_me", confidence=0.9), loop.t)
    her, messenger = (8.0, 3.0), (3.8, 3.0)
    nearest = math.inf
    details = set()
    for _ in range(400):
        out = loop.step([("person", *her, 0.0, 0.0), ("messenger", *messenger, 0.0, 0.0)])
        nearest = min(nearest, math.dist((loop.robot.x, loop.robot.y), messenger))
        details.add(out.state.detail.split("; ")[-1])
    assert "following the route round an obstacle" in details
    assert math.dist((loop.robot.x, loop.robot.y), her) == pytest.approx(3.0, abs=0.3)  # past it, at the set distance
    assert nearest > loop.limits.radius_m + 0.1  # never touching it


def test_following_goes_round_a_messenger_standing_just_in_front_of_it():
    """The messenger that stepped aside after its square stands 0.5 m in front of it, just off the line to her
    (development seed testbed 364, where DWA aimed past it alone stalled 4.4 m behind her)."""
    start = DWAState(6.87, 2.6, -0.08)
    loop = Loop(behaviour_at(start, open_hall(), follow_human=FOLLOW_HUMAN_3M), start)
    loop.step()
    loop.b.on_command(HumanCommand(command="follow_me", confidence=0.9), loop.t)
    her, messenger = (11.24, 2.24), (7.36, 2.46)
    nearest = math.inf
    for _ in range(400):
        loop.step([("person", *her, 0.0, 0.0), ("messenger", *messenger, 0.0, 0.0)])
        nearest = min(nearest, math.dist((loop.robot.x, loop.robot.y), messenger))
    assert math.dist((loop.robot.x, loop.robot.y), her) == pytest.approx(3.0, abs=0.4)
    assert nearest > loop.limits.radius_m + 0.1  # never touching it


def test_following_does_not_drive_into_a_wall():
    # The person stands behind a wall segment; the robot must stop short of it.
    occupancy = open_hall()
    occupancy.grid[40:80, 100] = 100  # wall at x = 5 m, y = 2..4 m
    start = DWAState(2.0, 3.0, 0.0)
    loop = Loop(behaviour_at(start, occupancy, follow_human=FOLLOW_HUMAN_3M), start)
    loop.step()
    loop.b.on_command(HumanCommand(command="follow_me", confidence=0.9), loop.t)
    for _ in range(200):
        out = loop.step([("person", 7.0, 3.0, 0.0, 0.0)])
    assert loop.robot.x < 5.0 - loop.limits.radius_m
    assert "obstacle" in out.state.detail or out.cmd.linear == 0.0


def test_following_a_human_round_a_shelf_corner_takes_the_route_round_it():
    """She walked on past a shelf's corner: the straight line to her runs into the shelf, where the P-law alone
    stands still (development: 3.9 m behind her, short of a corner). It follows her along the planner's route and
    comes to the set distance, never nearer the shelf than its radius."""
    occupancy = open_hall()
    occupancy.grid[2:64, 100:140] = 100  # a shelf, x 5-7 m, from the wall up to y = 3.2 m
    start = DWAState(3.0, 2.0, 0.0)
    loop = Loop(behaviour_at(start, occupancy, follow_human=FOLLOW_HUMAN_3M), start)
    loop.step()
    loop.b.on_command(HumanCommand(command="follow_me", confidence=0.9), loop.t)
    her = (8.5, 4.0)
    shelf_x, shelf_y = (5.0, 7.0), 3.2
    nearest_shelf = math.inf
    details = set()
    for _ in range(1200):
        out = loop.step([("person", *her, 0.0, 0.0)])
        dx = max(shelf_x[0] - loop.robot.x, 0.0, loop.robot.x - shelf_x[1])
        nearest_shelf = min(nearest_shelf, math.hypot(dx, max(0.0, loop.robot.y - shelf_y)))
        details.add(out.state.detail.split("; ")[-1])
    assert "following the route round an obstacle" in details
    assert math.dist((loop.robot.x, loop.robot.y), her) == pytest.approx(3.0, abs=0.4)
    assert nearest_shelf > loop.limits.radius_m
    assert loop.b.state == "following_human"


def boxes_of(loop: Loop, info, label: str, x: float, y: float, height_m: float, half_width_m: float = 0.2):
    """The detection box of an upright target (a square prism) seen by the robot's camera, clipped to the image."""
    from shared.camera import project
    from shared.messages import Box, Detections

    rx, ry = map_to_robot(np.array([x]), np.array([y]), loop.robot.x, loop.robot.y, loop.robot.yaw)
    corners = np.array([[rx[0] + dx, ry[0] + dy, z] for dx in (-half_width_m, half_width_m)
                        for dy in (-half_width_m, half_width_m) for z in (0.0, height_m)])
    u, v, z = project(corners, info)
    if np.any(z <= 0):
        return Detections(width=info.width, height=info.height, stamp=loop.t, frame_stamp=loop.t)
    x1, x2 = np.clip([u.min(), u.max()], 0, info.width - 1)
    y1, y2 = np.clip([v.min(), v.max()], 0, info.height - 1)
    box = Box(label=label, score=0.9, x1=float(x1), y1=float(y1), x2=float(x2), y2=float(y2))
    return Detections(width=info.width, height=info.height, boxes=[box], stamp=loop.t, frame_stamp=loop.t)


@pytest.mark.parametrize("label, command, height", [("person", "follow_me", 1.75),
                                                     ("messenger", "follow_messenger", 0.26)])
def test_following_from_box_size_without_depth(label, command, height):
    from shared.camera import intrinsics_from_fov

    info = intrinsics_from_fov(640, 480, 69.4, mount_height_m=0.9, tilt_down_rad=math.radians(15), mount_x_m=0.1)
    start = DWAState(1.5, 3.0, 0.0)
    loop = Loop(behaviour_at(start), start, dt=0.05)
    loop.step()
    assert loop.b.on_command(HumanCommand(command=command, confidence=0.9), loop.t)
    set_d = (loop.b.params.follow_human if label == "person" else loop.b.params.follow_messenger).set_distance_m
    x_start = start.x + set_d - 1.5 if label == "person" else 3.0  # as in test_following_holds_the_set_distance
    errors = []
    while loop.t < 40.0:
        x, y, _, _ = target_path(loop.t, speed=0.2 if label == "messenger" else 0.3, x_start=x_start)
        half_width = loop.b.params.near_surface_m[label]
        assert loop.b.on_detections(boxes_of(loop, info, label, x, y, height, half_width), info, loop.t)
        out = loop.step()
        if loop.t > 6.0:
            errors.append(math.hypot(x - loop.robot.x, y - loop.robot.y) - set_d)
    assert "(box;" in out.state.detail
    errors = np.abs(errors)
    assert errors.max() <= 0.2, f"max distance error {errors.max():.3f} m"


def test_plan_config_section(tmp_path):
    from services.plan.service import plan_config

    good = tmp_path / "robot.yaml"
    good.write_text("plan:\n  human_commands: [stop, follow_me]\n  face_messenger: false\n")
    assert plan_config(str(good)) == {"human_commands": ("follow_me",), "face_messenger": False}
    assert plan_config(None) == {}
    bad = tmp_path / "bad.yaml"
    bad.write_text("plan:\n  human_commands: [dance]\n")
    with pytest.raises(ValueError, match="plan.human_commands"):
        plan_config(str(bad))
    bad.write_text("plan:\n  speed: 3\n")
    with pytest.raises(ValueError, match="plan.speed"):
        plan_config(str(bad))


def test_watching_keeps_the_messenger_in_view():
    start = DWAState(2.0, 5.0, 0.0)
    loop = Loop(behaviour_at(start), start)
    out = loop.step([("messenger", 4.0, 6.7, 0.0, 0.0)])  # 40 deg to the left
    assert loop.b.state == "watching"
    out = loop.step([("messenger", 4.0, 6.7, 0.0, 0.0)])
    assert out.cmd.angular > 0.0 and out.cmd.linear == 0.0 and out.in_control
    for _ in range(100):
        out = loop.step([("messenger", 4.0, 6.7, 0.0, 0.0)])
        if out.cmd.angular == 0.0:
            break
    bearing = math.atan2(6.7 - loop.robot.y, 4.0 - loop.robot.x) - loop.robot.yaw
    assert abs(bearing) <= math.radians(16)
    out = loop.step([("messenger", 4.0, 6.7, 0.0, 0.0)])
    assert out.cmd.angular == 0.0  # within view: no more turning (a drawing messenger never makes it turn)


def test_squares_up_to_a_messenger_that_came_to_rest_then_keeps_still_while_it_draws():
    start = DWAState(2.0, 5.0, 0.0)
    loop = Loop(behaviour_at(start), start)
    bearing_deg = lambda x, y: math.degrees(math.remainder(  # noqa: E731
        math.atan2(y - loop.robot.y, x - loop.robot.x) - loop.robot.yaw, 2 * math.pi))
    rest = (4.5, 5.0 + 2.5 * math.tan(math.radians(8.0)))  # 8 deg off its heading: within view, not head-on
    for i in range(40):  # the messenger approaches...
        loop.step([("messenger", rest[0] + 2.0 - i * 0.05, rest[1], -1.0, 0.0)])
    assert loop.step([("messenger", *rest, -1.0, 0.0)]).cmd.angular == 0.0  # moving: only kept in view
    turned = False
    for _ in range(120):  # ...and stops to draw: it turns until it faces it head-on
        out = loop.step([("messenger", *rest, 0.0, 0.0)])
        turned |= out.cmd.angular != 0.0
    assert turned and abs(bearing_deg(*rest)) <= 1.0 and "head-on" in loop.b.detail
    corner = (rest[0] + 0.2, rest[1] + 0.2)  # a corner of its gesture, at rest for the turn
    loop.step([("messenger", *corner, 0.1, 0.1)])
    for _ in range(40):
        assert loop.step([("messenger", *corner, 0.0, 0.0)]).cmd.angular == 0.0  # no turning mid-gesture
    elsewhere = (rest[0] + 0.5, rest[1] - 1.2)  # it drives off (farther than any gesture reaches) and stops again
    for i in range(20):
        loop.step([("messenger", corner[0] + (elsewhere[0] - corner[0]) * i / 19,
                    corner[1] + (elsewhere[1] - corner[1]) * i / 19, 0.3, -0.7)])
    turned = False
    for _ in range(200):
        turned |= loop.step([("messenger", *elsewhere, 0.0, 0.0)]).cmd.angular != 0.0
    assert turned and abs(bearing_deg(*elsewhere)) <= 1.0  # squared up to it again


def test_idle_without_a_messenger_it_looks_round_once_then_holds_still():
    start = DWAState(5.0, 5.0, 0.0)
    loop = Loop(behaviour_at(start), start)
    p = loop.b.params
    rates = [loop.step().cmd.angular for _ in range(int((p.search_after_s + 20.0) / loop.dt))]
    turning = [i for i, w in enumerate(rates) if w != 0.0]
    assert turning and turning[0] * loop.dt >= p.search_after_s - 0.1  # not before it has been alone a while
    turned_s = (turning[-1] - turning[0]) * loop.dt
    assert turned_s == pytest.approx(2 * math.pi / p.search_rate_rad_s, rel=0.15)  # one full circle...
    assert rates[-1] == 0.0 and "looking again" in loop.b.detail  # ...then still, saying when it looks again
    out = loop.step([("messenger", 7.0, 5.0, 0.0, 0.0)])
    assert loop.b.state == "watching" and out.cmd.angular == 0.0  # seen: no more looking round


def test_following_a_human_who_stopped_it_turns_to_a_messenger_that_came_up_to_gesture():
    start = DWAState(5.0, 5.0, 0.0)
    loop = Loop(behaviour_at(start), start)
    drawn_at = (8.0, 2.0)
    loop.step([("messenger", *drawn_at, 0.0, 0.0)])
    loop.b.on_classification(Classification(shape="square", confidence=0.9), loop.t)
    assert loop.b.state == "following_human"
    human = (8.0, 5.0)
    for _ in range(40):  # she stands still, 3 m ahead; the messenger stays where it drew: keep following her
        loop.step([("person", *human, 0.0, 0.0), ("messenger", *drawn_at, 0.0, 0.0)])
    assert loop.b.state == "following_human"
    aside = (7.0, 3.2)  # right after the square it steps 1.6 m out of the way, 2.7 m from it: not coming
    for _ in range(40):
        loop.step([("person", *human, 0.0, 0.0), ("messenger", *aside, 0.0, 0.0)])
    assert loop.b.state == "following_human"
    while loop.t < loop.b.params.came_to_gesture_after_s + 1.0:  # she stands still a while
        loop.step([("person", *human, 0.0, 0.0), ("messenger", *aside, 0.0, 0.0)])
    came_to = (6.5, 7.0)  # it drove 5 m and came to rest 2.5 m from the package robot
    for _ in range(40):
        loop.step([("person", *human, 0.0, 0.0), ("messenger", *came_to, 0.0, 0.0)])
    assert loop.b.state == "watching" and "came up to gesture" in loop.b.detail


def _scan_of_disc(robot: DWAState, cx: float, cy: float, radius: float, t: float, fov_deg: float = 360.0,
                  range_min_m: float = 0.12):
    """Beams every degree over ``fov_deg`` from ``robot`` (range 3.5 m) that hit only a disc at (cx, cy)
    (360 deg: a lidar's; 69 deg from 0.3 m: the package robot's depth camera's)."""
    from shared.messages import LaserScan

    n = int(round(fov_deg))
    first = robot.yaw - math.radians(fov_deg) / 2 if n < 360 else robot.yaw - math.pi
    ranges = []
    for i in range(n):
        a = first + math.radians(i)
        dx, dy = cx - robot.x, cy - robot.y
        along = dx * math.cos(a) + dy * math.sin(a)
        miss2 = dx * dx + dy * dy - along * along
        r = along - math.sqrt(radius * radius - miss2) if along > 0 and miss2 <= radius * radius else 0.0
        ranges.append(r if range_min_m <= r <= 3.5 else 0.0)
    return LaserScan(angle_min_rad=first - robot.yaw, angle_increment_rad=math.radians(1.0),
                     range_min_m=range_min_m, range_max_m=3.5, ranges=ranges, stamp=t)


@pytest.mark.parametrize("with_scan", [True, False])
def test_following_a_human_it_does_not_drive_into_a_robot_only_its_scan_sees(with_scan):
    """It follows her; the messenger stands in the way, in no camera track (too low and near for the camera,
    development seed 7's repeat: the package robot pushed it round while following her). Its depth camera's scan
    (69 deg, from 0.3 m) sees it, and remembers it once it is beside it, out of that view."""
    start = DWAState(2.0, 5.0, 0.0)
    loop = Loop(behaviour_at(start, follow_human=FOLLOW_HUMAN_3M), start)
    loop.step([("person", 6.8, 5.0, 0.0, 0.0)])
    loop.b.on_classification(Classification(shape="square", confidence=0.9), loop.t)
    assert loop.b.state == "following_human"
    messenger, radius = (3.3, 5.1), 0.12
    nearest = math.inf
    for _ in range(int(30.0 / loop.dt)):
        if with_scan:
            loop.b.on_scan(_scan_of_disc(loop.robot, *messenger, radius, loop.t, fov_deg=69.0, range_min_m=0.3),
                           loop.t)
        loop.step([("person", 6.8, 5.0, 0.0, 0.0)])
        nearest = min(nearest, math.hypot(loop.robot.x - messenger[0], loop.robot.y - messenger[1]) - radius)
    robot_radius = loop.b.params.nav.limits.radius_m
    if with_scan:
        assert nearest > robot_radius
    else:
        assert nearest < robot_radius  # it drives through it: what the scan is for


@pytest.mark.parametrize("with_scan", [True, False])
def test_going_to_a_goal_it_steers_round_what_only_its_lidar_sees(with_scan):
    """The messenger that just drew stands between it and its goal, untracked (no camera track of it): the
    lidar's returns off the map keep it clear (development seed 313: it drove into the messenger and spun it).
    Without the scan it drives straight through, which is what the scan is for."""
    start = DWAState(2.0, 5.0, 0.0)
    loop = Loop(behaviour_at(start), start)
    loop.step([("messenger", 4.5, 5.0, 0.0, 0.0)])
    loop.b.on_classification(Classification(shape="triangle", confidence=0.9), loop.t)
    loop.b._tracks.clear()  # its track dropped: the camera no longer reports it
    assert loop.b.on_goal(Goal(x=8.0, y=5.0), loop.t) and loop.b.state == "going_to_goal"
    obstacle, radius = (4.5, 5.0), 0.15
    nearest = math.inf
    for _ in range(800):
        if with_scan:
            loop.b.on_scan(_scan_of_disc(loop.robot, *obstacle, radius, loop.t), loop.t)
        if loop.step().state.state != "going_to_goal":
            break
        nearest = min(nearest, math.hypot(loop.robot.x - obstacle[0], loop.robot.y - obstacle[1]) - radius)
    robot_radius = loop.b.params.nav.limits.radius_m
    if with_scan:
        assert nearest > robot_radius and math.hypot(loop.robot.x - 8.0, loop.robot.y - 5.0) < 0.2
    else:
        assert nearest < robot_radius


def test_a_robot_that_left_its_camera_scan_s_view_is_remembered_a_while_and_one_still_in_view_is_not():
    start = DWAState(2.0, 5.0, 0.0)
    loop = Loop(behaviour_at(start), start)
    loop.step()
    messenger = (2.8, 5.0)
    loop.b.on_scan(_scan_of_disc(loop.robot, *messenger, 0.12, loop.t, fov_deg=69.0, range_min_m=0.3), loop.t)
    seen_ahead = loop.b._with_scan(loop.t, np.zeros((0, 5)), [])[0]
    assert len(seen_ahead) and np.hypot(*(seen_ahead[:, :2] - messenger).T).max() < 0.15
    loop.robot = DWAState(2.0, 5.0, math.pi / 2)  # it turned left: the messenger is now beside it, out of view
    loop.t += 1.0
    loop.step()
    loop.b.on_scan(_scan_of_disc(loop.robot, *messenger, 0.12, loop.t, fov_deg=69.0, range_min_m=0.3), loop.t)
    beside = loop.b._with_scan(loop.t, np.zeros((0, 5)), [])[0]
    assert len(beside) == len(seen_ahead)
    loop.robot = DWAState(2.0, 5.0, 0.0)  # facing it again, and it has gone: the scan in view clears it
    loop.t += 1.0
    loop.step()
    loop.b.on_scan(_scan_of_disc(loop.robot, 9.0, 9.0, 0.12, loop.t, fov_deg=69.0, range_min_m=0.3), loop.t)
    assert len(loop.b._with_scan(loop.t, np.zeros((0, 5)), [])[0]) == 0
    loop.b.on_scan(_scan_of_disc(loop.robot, *messenger, 0.12, loop.t, fov_deg=69.0, range_min_m=0.3), loop.t)
    assert len(loop.b._with_scan(loop.t, np.zeros((0, 5)), [])[0])  # back, in view
    loop.robot = DWAState(2.0, 5.0, math.pi / 2)
    loop.t += loop.b.params.scan_obstacles.memory_s + 1.0
    loop.step()
    loop.b.on_scan(_scan_of_disc(loop.robot, *messenger, 0.12, loop.t, fov_deg=69.0, range_min_m=0.3), loop.t)
    assert len(loop.b._with_scan(loop.t, np.zeros((0, 5)), [])[0]) == 0  # out of view too long: forgotten


def test_receiving_times_out_from_the_messengers_last_motion_not_from_when_it_began():
    """A long approach does not use up the wait for a shape: the package robot keeps receiving while the
    messenger moves, and goes back to watching gesture_timeout_s after it last moved."""
    start = DWAState(2.0, 5.0, 0.0)
    loop = Loop(behaviour_at(start), start, dt=0.5)
    timeout = loop.b.params.gesture_timeout_s
    loop.step([("messenger", 5.0, 5.0, 0.0, 0.0)])
    while loop.t < timeout + 30.0:  # it drives about in front of it, slowly, for longer than the timeout
        out = loop.step([("messenger", 5.0, 5.0 + 0.3 * math.sin(0.05 * loop.t), 0.0, 0.1)])
        assert loop.b.state == "receiving_gesture", (loop.t, loop.b.detail)
        assert out.cmd.linear == 0.0  # it holds its ground (it may turn to keep facing the messenger)
    moved = loop.t
    while loop.b.state == "receiving_gesture" and loop.t < moved + timeout + 10.0:
        loop.step([("messenger", 5.0, 5.0, 0.0, 0.0)])
    assert loop.b.state == "watching" and "no gesture classified" in loop.b.detail
    assert loop.t - moved == pytest.approx(timeout, abs=1.5)
