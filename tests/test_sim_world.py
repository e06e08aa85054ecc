"""The simulated world: kinematics, cmd_vel handling, odometry error model, collisions, humans."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim_bridge.world import CMD_TIMEOUT_S, ROBOT_KINDS, OdometryParams, World

PERFECT = {"scale_error": 0.0, "heading_drift_deg_per_m": 0.0, "turn_scale_error": 0.0, "slip_std": 0.0,
           "noise_dist_m_per_sqrt_m": 0.0, "noise_yaw_deg_per_sqrt_m": 0.0, "noise_yaw_deg_per_sqrt_rad": 0.0}


def make_world(robots=None, humans=None, odometry=None, seed=1) -> World:
    sc = {"robots": robots or [{"name": "package", "kind": "package", "pose": [3.0, 3.0, 0]}],
          "humans": humans or []}
    if odometry is not None:
        sc["odometry"] = odometry
    return World.from_scenario(sc, seed=seed)


def drive(world: World, robot: str, v: float, w: float, seconds: float, every: float = 0.1) -> None:
    """Send the same command every ``every`` seconds for ``seconds``."""
    for _ in range(int(round(seconds / every))):
        world.set_cmd_vel(robot, v, w)
        world.step(every)


def unicycle_reference(x, y, yaw, v, w, seconds, acc_v, acc_w, dt=1e-4):
    """Independent integration of the ideal unicycle with the same acceleration-limited ramps."""
    t = 0.0
    while t < seconds - 1e-12:
        vt, wt = min(acc_v * (t + dt / 2), v), min(acc_w * (t + dt / 2), w)
        mid = yaw + wt * dt / 2
        x += vt * dt * math.cos(mid)
        y += vt * dt * math.sin(mid)
        yaw += wt * dt
        t += dt
    return x, y, yaw


def test_commanded_arc_ends_at_the_expected_pose():
    world = make_world(odometry=PERFECT)
    spec = ROBOT_KINDS["package"]
    drive(world, "package", 0.3, 0.5, 6.0)
    x, y, yaw = world.true_pose("package")
    ex, ey, eyaw = unicycle_reference(3.0, 3.0, 0.0, 0.3, 0.5, 6.0, spec.max_linear_acc_mps2, spec.max_angular_acc_rps2)
    assert math.hypot(x - ex, y - ey) < 0.01
    assert abs(math.remainder(yaw - eyaw, 2 * math.pi)) < math.radians(0.5)
    # on the circle of radius v/w = 0.6 m (within the ramp's small shift): this is an arc, not a line
    assert math.hypot(x - 3.0, y - 3.6) == pytest.approx(0.6, abs=0.02)
    # perfect odometry = the true motion, in the odom frame that starts at the spawn pose
    odo = world.odometry("package")
    assert math.hypot(odo.x - (x - 3.0), odo.y - (y - 3.0)) < 0.003
    assert abs(math.remainder(odo.yaw - yaw, 2 * math.pi)) < math.radians(0.2)


def test_odometry_frame_starts_at_zero_at_the_spawn_pose():
    world = make_world(robots=[{"name": "messenger", "kind": "messenger", "pose": [5.0, 2.0, 90]}])
    odo = world.odometry("messenger")
    assert (odo.x, odo.y, odo.yaw) == (0.0, 0.0, 0.0)
    drive(world, "messenger", 0.2, 0.0, 3.0)
    odo = world.odometry("messenger")
    x, y, _ = world.true_pose("messenger")
    assert odo.x == pytest.approx(y - 2.0, rel=0.05)  # the robot faces map +y: odom +x is map +y
    assert abs(odo.y) < 0.05


def test_a_command_older_than_the_timeout_stops_the_robot():
    world = make_world(odometry=PERFECT)
    assert world.set_cmd_vel("package", 0.3, 0.0)
    world.step(0.4)
    assert world.true_velocity("package")[0] > 0.25
    world.step(CMD_TIMEOUT_S - 0.4 + 0.35)  # timeout at 0.5 s, then 0.3 s to brake at 1 m/s^2
    assert abs(world.true_velocity("package")[0]) < 1e-6
    x_stopped = world.true_pose("package")[0]
    world.step(1.0)
    assert world.true_pose("package")[0] == pytest.approx(x_stopped, abs=1e-6)
    assert world.counters("package")["timeout stops"] == 1
    # a steady stream of commands keeps it going well past the timeout
    drive(world, "package", 0.3, 0.0, 2.0)
    assert world.true_velocity("package")[0] == pytest.approx(0.3, abs=0.01)


def test_stale_stamp_is_not_obeyed():
    world = make_world()
    world.step(2.0)
    assert not world.set_cmd_vel("package", 0.3, 0.0, stamp=world.time - 0.8)
    assert world.counters("package")["stale"] == 1
    world.step(0.5)
    assert world.true_velocity("package")[0] == 0.0
    assert world.set_cmd_vel("package", 0.3, 0.0, stamp=world.time - 0.1)


@pytest.mark.parametrize("kind, v_max, w_max", [("package", 0.7, math.pi), ("messenger", 0.22, 2.84)])
def test_commands_above_the_limits_are_clamped(kind, v_max, w_max):
    world = make_world(robots=[{"name": "r", "kind": kind, "pose": [7.0, 3.0, 0]}], odometry=PERFECT)
    drive(world, "r", 5.0, 0.0, 2.0)
    assert world.true_velocity("r")[0] == pytest.approx(v_max, rel=1e-3)
    drive(world, "r", 0.0, -15.0, 2.0)
    assert world.true_velocity("r")[1] == pytest.approx(-w_max, rel=1e-3)
    assert world.counters("r")["clamped"] == 40


@pytest.mark.parametrize("bad, reason", [
    ((float("nan"), 0.0), "rejected: not finite"),
    ((0.1, float("inf")), "rejected: not finite"),
    (("fast", 0.0), "rejected: not a number"),
    ((None, 0.0), "rejected: not a number"),
    ((True, 0.0), "rejected: not a number"),
    ((1e6, 0.0), "rejected: implausible"),
    ((0.0, -50.0), "rejected: implausible"),
])
def test_a_bad_command_is_rejected_counted_and_stops_the_robot(bad, reason):
    world = make_world(odometry=PERFECT)
    drive(world, "package", 0.4, 0.0, 1.0)
    assert world.true_velocity("package")[0] == pytest.approx(0.4, abs=0.01)
    assert world.set_cmd_vel("package", *bad) is False
    assert world.counters("package")[reason] == 1
    world.step(0.45)  # braking from 0.4 m/s at 1 m/s^2 takes 0.4 s, well before the 0.5 s timeout
    assert abs(world.true_velocity("package")[0]) < 1e-6
    assert world.counters("package")["timeout stops"] == 0


def test_emergency_stop_brakes_harder():
    world = make_world(odometry=PERFECT)
    drive(world, "package", 0.7, 0.0, 1.5)
    assert world.set_cmd_vel("package", 0.0, 0.0, emergency=True)
    world.step(0.15)
    assert world.true_velocity("package")[0] > 0.05  # still braking ...
    world.step(0.035)
    assert abs(world.true_velocity("package")[0]) < 1e-6  # ... stopped within 0.185 s (0.7 m/s at 4 m/s^2)


def test_default_odometry_errors_are_turtlebot_like_and_seeded():
    for seed in range(5):
        p = make_world(seed=seed).odometry_params("package")
        assert 0.01 <= abs(p.scale_error) <= 0.02
        assert 0.7 <= abs(p.heading_drift_deg_per_m) <= 1.3
    a, b, c = make_world(seed=3), make_world(seed=3), make_world(seed=4)
    for w in (a, b, c):
        drive(w, "package", 0.4, 0.1, 5.0)
    assert a.odometry("package") == b.odometry("package")
    assert a.true_pose("package") == b.true_pose("package")
    assert a.odometry("package") != c.odometry("package")


def test_systematic_errors_show_in_odometry():
    # 2 % scale error and 1 deg/m drift, no random parts: drive 3 m straight
    odo = dict(PERFECT, scale_error=0.02, heading_drift_deg_per_m=1.0)
    world = make_world(odometry=odo)
    drive(world, "package", 0.5, 0.0, 6.0)
    x, y, yaw = world.true_pose("package")
    travelled = x - 3.0
    o = world.odometry("package")
    assert abs(y - 3.0) < 1e-6 and abs(yaw) < 1e-6  # the robot went straight
    assert math.hypot(o.x, o.y) == pytest.approx(travelled * 1.02, rel=1e-3)
    assert math.degrees(o.yaw) == pytest.approx(travelled * 1.0, rel=0.01)


def test_collision_is_physical_reported_and_wheels_keep_counting():
    # the package robot drives into the east wall of the testbed (x = 15 m)
    world = make_world(robots=[{"name": "package", "kind": "package", "pose": [14.0, 1.0, 0]}], odometry=PERFECT)
    drive(world, "package", 0.5, 0.0, 5.0)
    x, _, _ = world.true_pose("package")
    assert x < 15.0 - ROBOT_KINDS["package"].radius_m + 0.02
    events = world.pop_collisions("package")
    assert events and events[0].a == "package" and events[0].b.startswith("wall:east")
    assert world.pop_collisions("package") == []
    assert world.odometry("package").x > (x - 14.0) + 1.0  # encoders count the spinning wheels


def test_robots_collide_with_each_other_and_with_people():
    world = make_world(robots=[{"name": "package", "kind": "package", "pose": [3.0, 3.0, 0]},
                               {"name": "messenger", "kind": "messenger", "pose": [4.0, 3.0, 180]}],
                       humans=[{"name": "h", "pose": [5.5, 3.0, 0]}])
    drive(world, "package", 0.5, 0.0, 5.0)  # pushes the messenger on into the person
    events = world.pop_collisions("package")
    names = {c.b for c in events}
    assert "messenger" in names
    # one report per first touch: the handler runs for both orderings of two robots, each robot hears it once
    touches = [(c.b, c.stamp) for c in events]
    assert len(touches) == len(set(touches))
    assert {c.b for c in world.pop_collisions("messenger")} >= {"package", "h"}


def test_humans_follow_their_script():
    world = make_world(humans=[{"name": "h", "pose": [6.0, 2.0, 0], "body": "neutral", "script": [
        {"t": 2.0, "body": "follow_messenger"}, {"t": 4.0, "x": 8.0, "y": 2.0}, {"t": 5.0, "heading": 90}]}])
    world.step(1.0)
    assert world.true_pose("h")[:2] == pytest.approx((6.0, 2.0))  # walking starts at the previous keyframe (t=2)
    lm_neutral = world.human_landmarks("h")
    world.step(2.0)  # t = 3: arms out, halfway along the walk
    assert world.true_pose("h")[0] == pytest.approx(7.0, abs=0.01)
    lm = world.human_landmarks("h")
    assert lm[15, 1] - lm[11, 1] > 0.4 and lm_neutral[15, 1] - lm_neutral[11, 1] < 0.1  # left wrist out to +y
    world.step(2.5)
    x, y, hd = world.true_pose("h")
    assert (x, y) == pytest.approx((8.0, 2.0)) and hd == pytest.approx(math.pi / 2)


def test_odometry_params_validate():
    with pytest.raises(ValueError):
        OdometryParams(slip_std=-1.0)
    with pytest.raises(ValueError):
        OdometryParams(scale_error=float("nan"))
    assert OdometryParams.perfect().resolve(np.random.default_rng(0)).scale_error == 0.0
