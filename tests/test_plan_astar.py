"""Costmap inflation and A*: validity, optimality against Dijkstra, unreachable and invalid goals, bad maps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from services.plan.astar import (
    astar_grid,
    cell_path_cost,
    dijkstra_cost_grid,
    path_is_valid,
    plan_path,
)
from services.plan.bench import corner_cells, default_map_path
from services.plan.costmap import CostmapParams, Disc, build_costmap
from shared.maps import MapError, OccupancyMap, load_map


def random_blocked(rng: np.random.Generator, rows: int, cols: int, density: float) -> np.ndarray:
    """Random blobs and walls: a harder mix than salt-and-pepper noise."""
    blocked = rng.random((rows, cols)) < density * 0.5
    for _ in range(int(rows * cols * density / 40)):
        r, c = rng.integers(0, rows), rng.integers(0, cols)
        if rng.random() < 0.5:
            blocked[r, c: c + rng.integers(3, 15)] = True
        else:
            blocked[r: r + rng.integers(3, 15), c] = True
    return blocked


def random_free_cell(rng, blocked):
    free = np.argwhere(~blocked)
    r, c = free[rng.integers(len(free))]
    return int(r), int(c)


@pytest.mark.parametrize("seed", range(12))
def test_astar_matches_dijkstra_on_random_maps(seed):
    rng = np.random.default_rng(seed)
    rows, cols = int(rng.integers(20, 60)), int(rng.integers(20, 80))
    blocked = random_blocked(rng, rows, cols, density=float(rng.uniform(0.1, 0.35)))
    found_any = 0
    for _ in range(6):
        start, goal = random_free_cell(rng, blocked), random_free_cell(rng, blocked)
        ref = dijkstra_cost_grid(blocked, start, goal)
        got = astar_grid(blocked, start, goal)
        if math.isinf(ref):
            assert got.cells == [] and math.isinf(got.cost_cells)
            continue
        found_any += 1
        ok, why = path_is_valid(blocked, got.cells)
        assert ok, why
        assert got.cells[0] == start and got.cells[-1] == goal
        assert cell_path_cost(got.cells) == pytest.approx(got.cost_cells)
        assert got.cost_cells <= ref * 1.01 + 1e-9, (got.cost_cells, ref)
        assert got.cost_cells >= ref - 1e-6  # Dijkstra is optimal: A* can not beat it
    assert found_any > 0


def test_path_validator_rejects_bad_paths():
    blocked = np.zeros((4, 4), dtype=bool)
    blocked[1, 2] = True
    assert path_is_valid(blocked, [(2, 2), (2, 3), (1, 3)]) == (True, "")
    assert "not 8-connected" in path_is_valid(blocked, [(0, 0), (0, 2)])[1]
    assert "blocked" in path_is_valid(blocked, [(0, 0), (1, 1), (1, 2)])[1]
    assert "cuts a corner" in path_is_valid(blocked, [(2, 2), (1, 3)])[1]
    assert "off the grid" in path_is_valid(blocked, [(0, 0), (-1, 0)])[1]
    assert not path_is_valid(blocked, [])[0]


def test_unreachable_through_a_diagonal_gap_is_found_by_search():
    # Two rooms that touch only at a corner: one 8-connected region, but no path without corner cutting.
    grid = np.zeros((20, 20), dtype=np.int8)
    grid[:10, 10:] = 100
    grid[10:, :10] = 100
    cm = build_costmap(make_map(grid), CostmapParams(robot_radius_m=0.0, safety_margin_m=0.0))
    result = plan_path(cm, (-0.5, 2.5), (0.5, 3.5))
    assert result.status == "unreachable" and "no collision-free path" in result.reason
    assert result.cells_expanded == 100  # the whole first room


def test_no_corner_cutting_through_diagonal_gap():
    # Two obstacles touching only at a corner: the diagonal between them is closed.
    blocked = np.zeros((4, 4), dtype=bool)
    blocked[0:2, 2:4] = True
    blocked[2:4, 0:2] = True
    found = astar_grid(blocked, (0, 0), (3, 3))
    assert found.cells == []
    assert math.isinf(dijkstra_cost_grid(blocked, (0, 0), (3, 3)))


def make_map(grid: np.ndarray, resolution: float = 0.1) -> OccupancyMap:
    return OccupancyMap(grid=grid.astype(np.int8), resolution=resolution, origin_x=-1.0, origin_y=2.0)


def test_inflation_matches_brute_force_distance():
    rng = np.random.default_rng(7)
    grid = np.where(rng.random((30, 40)) < 0.03, 100, 0)
    grid[5, :] = -1  # unknown row counts as an obstacle
    params = CostmapParams(robot_radius_m=0.2, safety_margin_m=0.0)
    cm = build_costmap(make_map(grid), params)
    obst = np.argwhere(grid != 0)
    cells = np.argwhere(np.ones_like(grid, dtype=bool))
    d = np.sqrt(((cells[:, None, :] - obst[None, :, :]) ** 2).sum(-1)).min(1).reshape(grid.shape)
    expected = np.maximum(d - 0.5, 0) * 0.1
    np.testing.assert_allclose(cm.clearance_m, expected, atol=1e-3)
    np.testing.assert_array_equal(cm.blocked, (grid != 0) | (expected < 0.2 - 1e-6))


def test_dynamic_discs_block_the_path():
    grid = np.zeros((20, 60), dtype=np.int8)
    grid[[0, -1], :] = 100
    grid[:, [0, -1]] = 100
    occupancy = make_map(grid)
    params = CostmapParams(robot_radius_m=0.15, safety_margin_m=0.0)
    free = plan_path(build_costmap(occupancy, params), (-0.5, 3.0), (3.5, 3.0))
    assert free.ok and free.length_m == pytest.approx(4.0, abs=0.11)
    person = Disc(x=1.5, y=3.0, radius_m=0.3)
    cm = build_costmap(occupancy, params, dynamic=[person])
    around = plan_path(cm, (-0.5, 3.0), (3.5, 3.0))
    assert around.ok and around.grid_length_m > free.length_m + 0.2  # the cell path's detour
    assert free.length_m < around.length_m <= around.grid_length_m + 1e-9  # shortened, still a detour
    dist = np.hypot(around.path_xy[:, 0] - person.x, around.path_xy[:, 1] - person.y)
    assert dist.min() >= person.radius_m + params.robot_radius_m - 0.1  # within a cell of the exact clearance
    # A wall of people closes the corridor.
    wall = [Disc(x=1.5, y=2.2 + 0.3 * k, radius_m=0.2) for k in range(6)]
    blocked = plan_path(build_costmap(occupancy, params, dynamic=wall), (-0.5, 3.0), (3.5, 3.0))
    assert blocked.status == "unreachable"


def two_rooms() -> OccupancyMap:
    grid = np.zeros((30, 50), dtype=np.int8)
    grid[:, 25] = 100  # a wall with no door
    return make_map(grid)


def test_unreachable_goal_has_status_and_no_path():
    cm = build_costmap(two_rooms(), CostmapParams(robot_radius_m=0.1))
    result = plan_path(cm, (0.0, 3.5), (3.0, 3.5))
    assert result.status == "unreachable"
    assert "separate free regions" in result.reason  # found without searching
    assert len(result.path_xy) == 0 and math.isnan(result.length_m)
    # Same side: fine.
    assert plan_path(cm, (0.0, 3.5), (1.0, 4.0)).ok


@pytest.mark.parametrize("goal, words", [
    ((math.nan, 3.0), "not finite"),
    ((1.0, math.inf), "not finite"),
    ((100.0, 3.0), "off the map"),
    ((-1.2, 3.0), "off the map"),
    ((1.55, 3.5), "inside an obstacle"),
    ((1.42, 3.5), "closer than the robot radius"),
    (("a", 3.0), "not a number"),
])
def test_invalid_goals(goal, words):
    cm = build_costmap(two_rooms(), CostmapParams(robot_radius_m=0.1))
    result = plan_path(cm, (0.0, 3.5), goal)
    assert result.status == "invalid"
    assert words in result.reason
    assert result.reason.startswith("goal")
    assert len(result.path_xy) == 0


def test_invalid_start_and_start_snapping():
    cm = build_costmap(two_rooms(), CostmapParams(robot_radius_m=0.1))
    assert plan_path(cm, (math.nan, 0.0), (0.0, 3.5)).reason.startswith("start")
    snapped = plan_path(cm, (1.42, 3.5), (0.0, 3.5))  # start in the inflation zone, not in the wall
    assert snapped.ok and "start moved" in snapped.reason


def test_missing_and_malformed_map_files(tmp_path):
    with pytest.raises(MapError, match="map file not found"):
        load_map(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("image: x.pgm\norigin: [0, 0, 0]\noccupied_thresh: 0.65\nfree_thresh: 0.2\n")
    with pytest.raises(MapError) as info:
        load_map(bad)
    assert "bad.yaml" in str(info.value) and "resolution" in str(info.value)


@pytest.fixture(scope="module")
def depot():
    path = default_map_path()
    if path is None:
        pytest.skip("team map depot.yaml not found (set WAGGLE_TEAM_SHARED or put the team folder at ../shared)")
    return load_map(path)


def test_depot_corner_to_corner(depot):
    cm = build_costmap(depot)
    for start, goal in corner_cells(cm.blocked):
        result = plan_path(cm, cm.cell_to_world(*start), cm.cell_to_world(*goal))
        assert result.ok, result.reason
        assert cm.world_to_cell(*result.path_xy[0]) == start and cm.world_to_cell(*result.path_xy[-1]) == goal
        assert all(not cm.blocked[cm.world_to_cell(x, y)] for x, y in result.path_xy)
        assert np.hypot(*np.diff(result.path_xy, axis=0).T).max() <= cm.resolution + 1e-9  # dense for DWA
        assert result.length_m >= math.dist(result.path_xy[0], result.path_xy[-1]) - 1e-9
        ref = dijkstra_cost_grid(cm.blocked, start, goal) * cm.resolution
        assert result.grid_length_m == pytest.approx(ref, rel=1e-9)  # the 8-connected optimum
        assert result.length_m <= ref + 1e-9  # shortening never lengthens it
        assert len(result.waypoints_xy) <= 10


def test_numpy_cells_on_a_large_grid_still_find_the_path():
    # the heap keys pack f, h and the cell into one int: with numpy's int64 cells they overflowed on a
    # 1000 x 1700 grid and the search found nothing
    blocked = np.zeros((1000, 1700), dtype=bool)
    start, goal = np.array([0, 0]), np.array([999, 1699])
    found = astar_grid(blocked, tuple(start), tuple(goal))
    assert found.cells[0] == (0, 0) and found.cells[-1] == (999, 1699)
    assert found.cost_cells == pytest.approx(999 * math.sqrt(2) + 700)
