"""DWA and the navigator: no collisions through a corridor and a doorway, with people about; limits respected."""

from __future__ import annotations

import math

import numpy as np
import pytest

from services.plan.costmap import CostmapParams, Disc, build_costmap
from services.plan.dwa import DWAParams, DWAState, RobotLimits, dwa_step, dynamic_window, rollout, unicycle_step
from services.plan.navigate import Navigator, NavParams
from shared.maps import OccupancyMap

RES = 0.05  # [m/cell]


def corridor_and_doorway() -> OccupancyMap:
    """12 m x 6 m: room A (x < 4) | wall with a 0.8 m door | 1.2 m corridor (x 4..9) | room B (x > 9)."""
    rows, cols = int(6 / RES), int(12 / RES)
    grid = np.zeros((rows, cols), dtype=np.int8)
    grid[:2, :] = grid[-2:, :] = 100
    grid[:, :2] = grid[:, -2:] = 100

    def cells(v):
        return int(round(v / RES))

    grid[:, cells(4.0): cells(4.1)] = 100  # wall between room A and the corridor
    grid[cells(2.6): cells(3.4), cells(4.0): cells(4.1)] = 0  # the doorway, 0.8 m wide
    grid[cells(2.4): cells(2.5), cells(4.1): cells(9.0)] = 100  # corridor walls
    grid[cells(3.5): cells(3.6), cells(4.1): cells(9.0)] = 100
    grid[: cells(2.4), cells(4.1): cells(9.0)] = 100  # solid blocks either side of the corridor
    grid[cells(3.6):, cells(4.1): cells(9.0)] = 100
    return OccupancyMap(grid=grid, resolution=RES)


def exact_clearance(occupancy: OccupancyMap, x: float, y: float) -> float:
    """Distance [m] from (x, y) to the nearest occupied cell's square (brute force, independent of the costmap)."""
    occ = np.argwhere(occupancy.grid != 0)
    lo_x = occ[:, 1] * RES
    lo_y = occ[:, 0] * RES
    dx = np.maximum(np.maximum(lo_x - x, x - (lo_x + RES)), 0.0)
    dy = np.maximum(np.maximum(lo_y - y, y - (lo_y + RES)), 0.0)
    return float(np.hypot(dx, dy).min())


def drive(nav: Navigator, start: DWAState, goal, people_fn, limits: RobotLimits, t_max: float = 60.0, dt: float = 0.1):
    """Closed loop: navigator -> unicycle base; returns the trajectory, statuses and the worst clearances."""
    state = start
    assert nav.set_goal(goal, state, now=0.0).ok
    worst_map, worst_people, statuses, traj = math.inf, math.inf, [], []
    t = 0.0
    while t < t_max:
        people = people_fn(t)
        dyn = np.array([[p[0], p[1], p[2], p[3], p[4]] for p in people]) if people else None
        discs = [Disc(p[0], p[1], p[2]) for p in people]
        out = nav.step(state, now=t, dynamic=dyn, discs=discs)
        statuses.append(out.status)
        if out.status in ("arrived", "unreachable"):
            break
        state = unicycle_step(state, out.v, out.w, dt, limits)
        t += dt
        traj.append((state.x, state.y, state.v, state.w))
        worst_map = min(worst_map, exact_clearance(nav.occupancy, state.x, state.y) - limits.radius_m)
        for px, py, pr, _vx, _vy in people_fn(t):
            worst_people = min(worst_people, math.hypot(state.x - px, state.y - py) - pr - limits.radius_m)
    return np.array(traj), statuses, worst_map, worst_people, t


@pytest.fixture(scope="module")
def world():
    return corridor_and_doorway()


def test_through_corridor_and_doorway_without_collision(world):
    limits = RobotLimits()
    nav = Navigator(world, NavParams(limits=limits))
    start = DWAState(x=1.0, y=1.0, yaw=0.0)
    goal = (11.0, 5.0)

    def people(t):
        # One person stands in the corridor near its wall; another walks across room B.
        walker_y = 1.0 + 0.4 * t if t < 10 else 5.0
        return [(6.5, 3.22, 0.2, 0.0, 0.0), (10.0, walker_y, 0.25, 0.0, 0.4 if t < 10 else 0.0)]

    traj, statuses, worst_map, worst_people, t = drive(nav, start, goal, people, limits)
    assert statuses[-1] == "arrived", (statuses[-5:], t)
    assert worst_map > 0.0, f"touched a wall: clearance {worst_map:.3f} m"
    assert worst_people > 0.0, f"touched a person: clearance {worst_people:.3f} m"
    assert traj[:, 0].max() > 9.0  # really went through the corridor
    assert np.all(traj[:, 2] <= limits.max_linear_m_s + 1e-9)
    assert np.all(np.abs(np.diff(traj[:, 2])) <= limits.linear_accel_m_s2 * 0.1 + 1e-9)


def test_person_blocking_the_doorway_means_waiting_not_collision(world):
    limits = RobotLimits()
    nav = Navigator(world, NavParams(limits=limits, give_up_blocked_s=4.0))
    start = DWAState(x=2.5, y=3.0, yaw=0.0, v=0.0)

    def people(t):
        return [(4.05, 3.0, 0.3, 0.0, 0.0)]  # standing right in the door

    traj, statuses, worst_map, worst_people, t = drive(nav, start, (7.0, 3.0), people, limits, t_max=20.0)
    assert worst_people > 0.0 and worst_map > 0.0
    assert statuses[-1] == "unreachable"  # gave up after being blocked, with a clear status
    assert traj[-1][0] < 4.0  # never passed the person


def test_dwa_stays_in_the_dynamic_window():
    limits, params = RobotLimits(), DWAParams()
    vs, ws = dynamic_window(0.3, 0.5, limits, params)
    assert vs.min() >= 0.3 - limits.linear_accel_m_s2 * params.period_s - 1e-12
    assert vs.max() <= 0.3 + limits.linear_accel_m_s2 * params.period_s + 1e-12
    assert ws.min() >= 0.5 - limits.angular_accel_rad_s2 * params.period_s - 1e-12
    assert (0.3, 0.5) in set(zip(vs.round(12), ws.round(12), strict=True))
    vs, _ = dynamic_window(0.69, 0.0, limits, params)
    assert vs.max() <= limits.max_linear_m_s


def test_rollout_is_an_exact_arc():
    xs, ys, yaws = rollout(0.0, 0.0, 0.0, np.array([1.0, 1.0]), np.array([0.0, 1.0]), np.array([math.pi]))
    assert (xs[0, 0], ys[0, 0]) == pytest.approx((math.pi, 0.0))
    assert (xs[1, 0], ys[1, 0]) == pytest.approx((0.0, 2.0), abs=1e-9)  # half a circle of radius 1


def test_dwa_brakes_when_boxed_in():
    grid = np.zeros((40, 40), dtype=np.int8)
    grid[:, 24:] = 100  # wall 0.4 m ahead of the robot at x = 0.8..1.2
    cm = build_costmap(OccupancyMap(grid, resolution=RES), CostmapParams(robot_radius_m=0.18))
    state = DWAState(x=0.5, y=1.0, yaw=0.0, v=0.7, w=0.0)
    people = np.array([[0.5, 1.6, 0.3], [0.5, 0.4, 0.3]])  # and people on both sides
    out = dwa_step(state, (3.0, 1.0), None, cm, people)
    assert out.status == "blocked"
    assert out.v < state.v and out.w == 0.0


def test_dwa_ignores_non_finite_obstacles_and_rejects_bad_shapes():
    cm = build_costmap(OccupancyMap(np.zeros((40, 80), dtype=np.int8), resolution=RES))
    state = DWAState(x=0.5, y=1.0, yaw=0.0, v=0.3)
    out = dwa_step(state, (3.5, 1.0), None, cm, np.array([[math.nan, 1.0, 0.3]]))
    assert out.status == "ok"
    with pytest.raises(ValueError):
        dwa_step(state, (3.5, 1.0), None, cm, np.zeros((2, 4)))


def test_e_stop_from_full_speed_within_0_2_s():
    limits = RobotLimits()
    assert limits.stop_time_s() <= 0.2  # 0.7 m/s at 4 m/s^2: 0.175 s
    state = DWAState(x=0.0, y=0.0, yaw=0.0, v=limits.max_linear_m_s, w=1.0)
    t, dt = 0.0, 0.01
    while state.v > 1e-9 or abs(state.w) > 1e-9:
        state = unicycle_step(state, 0.0, 0.0, dt, limits, emergency=True)
        t += dt
        assert t < 1.0
    assert t <= 0.2 + 1e-9
    # The normal limits alone would not stop in time: the emergency decel matters.
    state = DWAState(x=0.0, y=0.0, yaw=0.0, v=limits.max_linear_m_s)
    for _ in range(20):
        state = unicycle_step(state, 0.0, 0.0, dt, limits)
    assert state.v > 0.1


def test_person_next_to_the_goal_is_never_touched(world):
    # The goal is free on the map, but a person stands 0.35 m from it: the robot cannot get within 0.1 m.
    limits = RobotLimits()
    nav = Navigator(world, NavParams(limits=limits, give_up_blocked_s=4.0))

    def people(t):
        return [(3.0, 4.85, 0.25, 0.0, 0.0)]

    traj, statuses, worst_map, worst_people, t = drive(nav, DWAState(1.0, 1.0, 0.0), (3.0, 4.5), people, limits,
                                                       t_max=40.0)
    assert worst_people > 0.0 and worst_map > 0.0
    assert "blocked" in statuses
    assert statuses[-1] == "unreachable"


def pillar_hall(gap_m: float | None = None) -> OccupancyMap:
    """10 m x 6 m with a round pillar (0.8 m radius) at (5, 3.4); with ``gap_m``, a wall across x = 5 with only a
    gap that wide at y = 1.5 (and the pillar gone)."""
    rows, cols = int(6 / RES), int(10 / RES)
    grid = np.zeros((rows, cols), dtype=np.int8)
    grid[:2, :] = grid[-2:, :] = 100
    grid[:, :2] = grid[:, -2:] = 100
    yy, xx = np.mgrid[0:rows, 0:cols]
    cx, cy = (xx + 0.5) * RES, (yy + 0.5) * RES
    if gap_m is None:
        grid[np.hypot(cx - 5.0, cy - 3.4) <= 0.8] = 100
    else:
        wall = (cx >= 4.95) & (cx <= 5.05) & (np.abs(cy - 1.5) > gap_m / 2)
        grid[wall] = 100
    return OccupancyMap(grid=grid, resolution=RES)


def test_a_route_keeps_room_from_obstacles_where_there_is_room():
    """A shortest route runs along the inflation's edge, where DWA, keeping its own clearance besides, finds no
    forward speed; the navigator's route keeps route_room_m more where the room allows."""
    hall = pillar_hall()
    start, goal = DWAState(1.0, 2.4, 0.0), (9.0, 2.4)  # the straight line grazes the pillar
    tight = Navigator(hall, NavParams(route_room_m=0.0))
    nav = Navigator(hall)
    for n in (tight, nav):
        assert n.set_goal(goal, start, 0.0).ok
    inflation = nav.static.params.inflation_m
    tight_clear = tight.static.clearance_at(tight.path[:, 0], tight.path[:, 1]).min()
    room_clear = nav.static.clearance_at(nav.path[:, 0], nav.path[:, 1]).min()
    assert tight_clear < inflation + 0.05
    assert room_clear >= inflation + nav.params.route_room_m - 1e-6
    _, statuses, worst_map, _, t = drive(nav, start, goal, lambda t: [], nav.params.limits)
    assert statuses[-1] == "arrived" and worst_map > 0.0, (statuses[-3:], t)


def test_a_gap_too_narrow_for_the_room_is_still_driven_through():
    hall = pillar_hall(gap_m=0.5)  # the robot's centre has 0.1 m to pass in; none with the extra room
    nav = Navigator(hall)
    result = nav.set_goal((8.0, 1.5), DWAState(2.0, 1.5, 0.0), 0.0)
    assert result.ok
    assert nav.static.clearance_at(nav.path[:, 0], nav.path[:, 1]).min() < nav.static.params.inflation_m + 0.1
    assert nav.path[:, 0].max() > 5.5  # through the gap, not round it (there is no way round)
