"""The compiled planner: same search as the pure-Python reference, and line-of-sight shortening that is exact.

Properties on random grids (hypothesis): the compiled A* returns the reference's cells, cost and expansion
count; the line-of-sight walk agrees with an exact integer test of which closed cell squares a segment
touches; the shortened path keeps its endpoints, has only collision-free segments and is never longer than
the 8-connected optimum.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from services.plan.astar import AStarParams, astar_grid, cell_path_cost, plan_path
from services.plan.astar_jit import astar_compiled, line_of_sight, resample, shorten
from services.plan.costmap import CostmapParams, build_costmap
from shared.maps import OccupancyMap


def touched_cells(a: tuple[int, int], b: tuple[int, int]) -> list[tuple[int, int]]:
    """Cells (row, col) whose closed square the segment between the centres of ``a`` and ``b`` touches.

    Exact: in doubled coordinates the centres and the square corners are integers, so the side-of-line
    values are integers too (an independent check of the supercover walk).
    """
    (r0, c0), (r1, c1) = a, b
    ax, ay, bx, by = 2 * c0 + 1, 2 * r0 + 1, 2 * c1 + 1, 2 * r1 + 1
    out = []
    for r in range(min(r0, r1), max(r0, r1) + 1):  # the segment stays in its endpoints' bounding box
        for c in range(min(c0, c1), max(c0, c1) + 1):
            sides = [(bx - ax) * (y - ay) - (by - ay) * (x - ax)
                     for x in (2 * c, 2 * c + 2) for y in (2 * r, 2 * r + 2)]
            if min(sides) <= 0 <= max(sides):
                out.append((r, c))
    return out


@st.composite
def grid_and_pair(draw, max_side: int = 24):
    rows, cols = draw(st.integers(1, max_side)), draw(st.integers(2, max_side))
    density = draw(st.sampled_from([0.0, 0.1, 0.25, 0.4]))
    bits = draw(hnp.arrays(np.float64, (rows, cols), elements=st.floats(0, 1, width=16)))
    blocked = bits < density
    free = np.argwhere(~blocked)
    if len(free) == 0:
        blocked[0, 0] = False
        free = np.argwhere(~blocked)
    i, j = draw(st.integers(0, len(free) - 1)), draw(st.integers(0, len(free) - 1))
    return blocked, tuple(int(v) for v in free[i]), tuple(int(v) for v in free[j])


@settings(max_examples=300, deadline=None)
@given(case=grid_and_pair(), limit=st.sampled_from([0, 0, 0, 1, 5, 40]))
def test_compiled_search_is_the_reference_search(case, limit):
    blocked, start, goal = case
    ref = astar_grid(blocked, start, goal, max_expansions=limit)
    got = astar_compiled(blocked, start, goal, max_expansions=limit)
    assert got.cells == ref.cells
    assert got.cost_cells == ref.cost_cells or (math.isinf(got.cost_cells) and math.isinf(ref.cost_cells))
    assert (got.expanded, got.limit_hit) == (ref.expanded, ref.limit_hit)


@settings(max_examples=300, deadline=None)
@given(case=grid_and_pair(max_side=16))
def test_line_of_sight_is_exactly_the_touched_cells_being_free(case):
    blocked, a, b = case
    expected = all(not blocked[cell] for cell in touched_cells(a, b))
    assert line_of_sight(blocked, a, b) == expected
    assert line_of_sight(blocked, b, a) == expected


@settings(max_examples=200, deadline=None)
@given(case=grid_and_pair(max_side=30))
def test_shortened_path_is_collision_free_and_no_longer(case):
    blocked, start, goal = case
    found = astar_grid(blocked, start, goal)
    if not found.cells:
        return
    corners = shorten(blocked, found.cells)
    assert tuple(corners[0]) == start and tuple(corners[-1]) == goal
    assert 1 <= len(corners) <= len(found.cells)
    for a, b in zip(corners[:-1], corners[1:], strict=True):
        touched = touched_cells(tuple(a), tuple(b))
        assert not any(blocked[cell] for cell in touched), (tuple(a), tuple(b))
    length = float(np.sum(np.hypot(*np.diff(corners, axis=0).T)))
    assert length <= found.cost_cells + 1e-9
    assert length >= math.dist(start, goal) - 1e-9


def test_shortening_an_open_floor_path_leaves_one_segment():
    blocked = np.zeros((40, 70), dtype=bool)
    found = astar_compiled(blocked, (0, 0), (39, 69))
    assert shorten(blocked, found.cells).tolist() == [[0, 0], [39, 69]]


def test_line_of_sight_through_a_cell_corner_needs_both_side_cells():
    blocked = np.zeros((2, 2), dtype=bool)
    assert line_of_sight(blocked, (0, 0), (1, 1))
    blocked[0, 1] = True  # one cell beside the corner: a diagonal move would cut it
    assert not line_of_sight(blocked, (0, 0), (1, 1))
    assert touched_cells((0, 0), (1, 1)) == [(0, 0), (0, 1), (1, 0), (1, 1)]


def test_resample_keeps_vertices_and_spacing():
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 2.05], [-3.0, 5.0]])
    out = resample(pts, 0.1)
    assert np.hypot(*np.diff(out, axis=0).T).max() <= 0.1 + 1e-12
    for p in pts:  # every vertex is among the points
        assert np.min(np.hypot(*(out - p).T)) < 1e-12
    assert np.sum(np.hypot(*np.diff(out, axis=0).T)) == pytest.approx(np.sum(np.hypot(*np.diff(pts, axis=0).T)))
    assert resample(pts[:1], 0.1).tolist() == [[0.0, 0.0]]


def test_plan_path_is_the_same_with_either_search_and_shortened():
    rng = np.random.default_rng(3)
    grid = np.where(rng.random((60, 90)) < 0.02, 100, 0).astype(np.int8)
    cm = build_costmap(OccupancyMap(grid, resolution=0.05), CostmapParams(robot_radius_m=0.08, safety_margin_m=0.0))
    start, goal = (0.3, 0.3), (4.2, 2.7)
    compiled = plan_path(cm, start, goal)
    python = plan_path(cm, start, goal, AStarParams(search="python"))
    cells = plan_path(cm, start, goal, AStarParams(shorten=False))
    assert compiled.ok and python.ok and cells.ok
    np.testing.assert_array_equal(compiled.path_xy, python.path_xy)
    assert compiled.cells_expanded == python.cells_expanded == cells.cells_expanded
    assert cells.length_m == compiled.grid_length_m
    assert compiled.length_m <= compiled.grid_length_m + 1e-9
    assert len(compiled.waypoints_xy) < len(cells.path_xy) / 5
    np.testing.assert_array_equal(compiled.path_xy[[0, -1]], cells.path_xy[[0, -1]])
    assert compiled.summary()["waypoints"] == len(compiled.waypoints_xy)
    with pytest.raises(ValueError, match="search must be one of"):
        AStarParams(search="fast")


def test_compiled_search_rejects_bad_cells_like_the_reference():
    blocked = np.zeros((3, 3), dtype=bool)
    blocked[1, 1] = True
    for bad in ((1, 1), (3, 0), (-1, 2)):
        with pytest.raises(ValueError, match="off the grid or blocked"):
            astar_compiled(blocked, bad, (0, 0))
    same = astar_compiled(blocked, (0, 2), (0, 2))
    assert same.cells == [(0, 2)] and same.cost_cells == 0.0 == cell_path_cost(same.cells)
