"""services/dance/room.py: the path a shape sweeps, and a square or circle turned to keep clear of walls."""

from __future__ import annotations

import math

import numpy as np
import pytest

from services.dance.room import path_clearance_m, roomiest_plan, shape_path
from services.dance.shapes import plan_shape
from services.plan.costmap import CostmapParams, build_costmap
from shared.maps import OccupancyMap
from tests.test_dance import NOISY, run_plan


def _costmap(post_xy=None, wall_x=None):
    grid = np.zeros((80, 80), dtype=np.int8)  # 4 m x 4 m at 0.05 m
    if wall_x is not None:
        grid[:, int(wall_x / 0.05):] = 100
    if post_xy is not None:  # a 0.2 m square post
        c, r = int(post_xy[0] / 0.05), int(post_xy[1] / 0.05)
        grid[r - 2:r + 2, c - 2:c + 2] = 100
    return build_costmap(OccupancyMap(grid, resolution=0.05), CostmapParams(robot_radius_m=0.12))


@pytest.mark.parametrize("shape", ["square", "circle", "triangle"])
def test_the_nominal_path_is_the_shape_the_unicycle_draws(shape):
    plan = plan_shape(shape, 0.5, 0.1)
    path, _, _ = run_plan(plan, NOISY, seed=2)  # observer frame: x = 2.5 - x_robot, y = -y_robot
    drawn = np.column_stack([2.5 - path[:, 1], -path[:, 2]])
    nominal = shape_path(plan, (0.0, 0.0, 0.0))
    # every drawn point lies near the nominal path, and the nominal path is all drawn
    gap = lambda a, b: np.min(np.hypot(a[:, None, 0] - b[None, :, 0], a[:, None, 1] - b[None, :, 1]), axis=1)  # noqa: E731
    assert gap(drawn[::10], nominal).max() < 0.04 and gap(nominal, drawn).max() < 0.04


@pytest.mark.parametrize("shape", ["square", "circle"])
def test_a_shape_that_would_run_into_a_post_is_turned_away_from_it(shape):
    pose = (2.0, 2.0, 0.0)
    costmap = _costmap(post_xy=(2.35, 2.25))  # right where the plain shape's first side and turn go
    assert path_clearance_m(costmap, plan_shape(shape, 0.0, 0.0), pose) < 0.17
    plan, room = roomiest_plan(shape, costmap, pose, need_m=0.17)
    assert room >= 0.17 and path_clearance_m(costmap, plan, pose) == pytest.approx(room)
    # in open floor the plain shape is kept
    plain, _ = roomiest_plan(shape, _costmap(), pose, need_m=0.17)
    assert plain.segments == plan_shape(shape, 0.0, 0.0).segments


def test_with_no_room_anywhere_the_roomiest_shape_is_given():
    pose = (2.0, 2.0, math.pi / 2)
    costmap = _costmap(wall_x=2.25)  # 0.25 m to a wall: no 0.4 m square fits beside it with 0.17 m to spare
    plan, room = roomiest_plan("square", costmap, pose, need_m=0.5)
    assert room < 0.5
    assert room == max(path_clearance_m(costmap, plan_shape("square", math.radians(a), 0.0, ccw=ccw), pose)
                       for a in range(-150, 181, 30) for ccw in (True, False))
