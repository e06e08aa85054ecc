"""The messenger's step aside after a square (services.dance.clear_way), driven on a unicycle."""

from __future__ import annotations

import math

import numpy as np
import pytest

from services.dance.clear_way import ClearWay, ClearWayParams
from services.dance.rendezvous import MESSENGER_LIMITS
from services.plan.dwa import DWAState
from services.plan.navigate import Navigator, NavParams
from shared.maps import OccupancyMap

RES = 0.05  # [m/cell]


def hall(corridor: bool = False) -> OccupancyMap:
    """An 8 x 5 m hall; with ``corridor``, walls 0.45 m either side of y = 2.5 m."""
    grid = np.zeros((100, 160), dtype=np.int8)
    grid[0, :] = grid[-1, :] = grid[:, 0] = grid[:, -1] = 100
    if corridor:
        grid[:41, :] = grid[59:, :] = 100
    return OccupancyMap(grid, resolution=RES)


def run(way: ClearWay, pose, seconds=30.0, dt=0.1):
    x, y, yaw = pose
    v = w = 0.0
    status = ""
    for i in range(int(seconds / dt)):
        cmd, status = way.step(DWAState(x, y, yaw, v, w), i * dt)
        if way.done:
            break
        v, w = cmd.linear, cmd.angular
        x, y, yaw = x + v * math.cos(yaw) * dt, y + v * math.sin(yaw) * dt, yaw + w * dt
    return (x, y, yaw), status


def test_it_steps_aside_away_from_the_person_and_stops():
    nav = Navigator(hall(), NavParams(limits=MESSENGER_LIMITS))
    way = ClearWay(nav, ClearWayParams())
    start = (3.5, 2.5, math.pi)  # it drew facing the package robot at (1.0, 2.5); she stands at (4.5, 3.2)
    said = way.start(DWAState(*start), (1.0, 2.5), [(4.5, 3.2)], 0.0)
    assert said.startswith("clearing the way: moving aside to (3.50, 1.70)")
    (x, y, yaw), status = run(way, start)
    assert way.done and status == "out of the package robot's way"
    assert (x, y) == pytest.approx((3.5, 1.7), abs=0.2)
    assert math.dist((x, y), start[:2]) < 1.0  # never as far as the package robot's "came up to gesture" 1 m
    assert abs(math.remainder(yaw - start[2], 2 * math.pi)) < math.radians(5.0)  # facing as it drew again


@pytest.mark.parametrize("her_y, expected_y", [(3.2, 1.7), (1.8, 3.3)])
def test_with_nobody_in_view_it_steps_away_from_where_it_saw_her_last(her_y, expected_y):
    """Drawing, it faced the package robot and she stood behind it out of view; the side is chosen from where
    the approach saw her (the nearest remembered person), not by default."""
    nav = Navigator(hall(), NavParams(limits=MESSENGER_LIMITS))
    way = ClearWay(nav, ClearWayParams())
    remembered = [(4.4, her_y), (7.5, 2.5 + (2.5 - her_y))]  # latest first; the farther one is not the nearest
    said = way.start(DWAState(3.5, 2.5, math.pi), (1.0, 2.5), [], 0.0, remembered=remembered)
    assert said.startswith(f"clearing the way: moving aside to (3.50, {expected_y:.2f})")
    # someone in view now outweighs the memory
    way = ClearWay(nav, ClearWayParams())
    said = way.start(DWAState(3.5, 2.5, math.pi), (1.0, 2.5), [(4.4, 5.0 - her_y)], 0.0, remembered=remembered)
    assert said.startswith(f"clearing the way: moving aside to (3.50, {5.0 - expected_y:.2f})")


def test_with_no_room_either_side_it_stays_and_says_so():
    nav = Navigator(hall(corridor=True), NavParams(limits=MESSENGER_LIMITS))
    way = ClearWay(nav, ClearWayParams())
    said = way.start(DWAState(3.5, 2.5, math.pi), (1.0, 2.5), [], 0.0)
    assert way.done and "no free spot" in said
    cmd, _ = way.step(DWAState(3.5, 2.5, math.pi), 0.1)
    assert cmd.linear == 0.0 and cmd.angular == 0.0
