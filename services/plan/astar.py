"""Global planning: A* on an inflated costmap, plus a Dijkstra reference.

:func:`plan_path` searches with the compiled twin of :func:`astar_grid`
(:func:`services.plan.astar_jit.astar_compiled`: same cells, numba speed),
then shortens the cell path by line of sight
(:func:`services.plan.astar_jit.shorten`): a few waypoints, joined by
segments that touch only free cells, never longer than the 8-connected
optimum. ``path_xy`` is that polyline resampled every cell length, because
DWA and the navigator pick their carrot and progress by the nearest path
point and arc length along it; ``waypoints_xy`` holds the corners.
:func:`astar_grid` below is the pure-Python reference.

The grid is 8-connected: straight moves cost 1 cell, diagonal moves √2
cells, and a diagonal move is only allowed when both cells it cuts past are
free (no corner cutting). The heuristic is the octile distance, which is
exact on an empty grid, so A* returns a shortest path. The open list is a
binary heap (:mod:`heapq`) keyed on (f, h): among equal f it expands the
cell nearest the goal first, which keeps open-floor searches narrow.

Speed comes from working on flat cell indices of a grid padded with one ring
of blocked cells (no bounds checks), with the free mask as ``bytes``, costs
and parents in C-filled ``array`` buffers and the heuristic computed only
for the cells pushed, so a short search on a big map costs little more than
its expansions.

Examples
--------
>>> import numpy as np
>>> blocked = np.zeros((5, 5), dtype=bool); blocked[1:4, 2] = True
>>> found = astar_grid(blocked, (2, 0), (2, 4))
>>> found.cells[0], found.cells[-1], round(found.cost_cells, 3)
((2, 0), (2, 4), 6.828)
>>> round(dijkstra_cost_grid(blocked, (2, 0), (2, 4)), 3)
6.828
"""

from __future__ import annotations

import heapq
import math
from array import array
from dataclasses import dataclass, field

import numpy as np

from .costmap import Costmap

SQRT2 = math.sqrt(2.0)
#: Integer move costs of the search (1 cell = 10000); the reported length is recomputed exactly.
STRAIGHT = 10_000
DIAGONAL = 14_142

STATUSES = ("ok", "unreachable", "invalid")
SEARCHES = ("compiled", "python")


@dataclass(frozen=True)
class AStarParams:
    """How the global planner searches."""

    start_snap_m: float = 0.3  # [m] a start inside the inflation zone moves to the nearest free cell this close
    max_expansions: int = 0  # cells expanded before giving up as unreachable; 0 = no limit
    search: str = "compiled"  # "compiled" (numba, services.plan.astar_jit) or "python" (astar_grid, the reference)
    shorten: bool = True  # line-of-sight shortening of the cell path (False: path_xy is the cell path)

    def __post_init__(self) -> None:
        if self.search not in SEARCHES:
            raise ValueError(f"search must be one of {SEARCHES}, got {self.search!r}")


@dataclass
class GridSearch:
    """Raw result of a grid search: the cell path (empty if none) and its cost."""

    cells: list[tuple[int, int]]  # (row, col) from start to goal; [] when there is no path
    cost_cells: float  # path length [cells]; inf when there is no path
    expanded: int  # cells taken off the open list and expanded
    limit_hit: bool = False


@dataclass
class PlanResult:
    """What the planner answers.

    ``status`` is ``ok`` (a path), ``unreachable`` (start and goal are valid
    but no collision-free path joins them) or ``invalid`` (start or goal is
    NaN, off the map, or inside an obstacle); ``reason`` says which.
    """

    status: str
    reason: str = ""
    path_xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # (N, 2) [m] map frame, ≤ 1 cell apart
    length_m: float = math.nan  # [m] length of path_xy; NaN unless ok
    cells_expanded: int = 0
    waypoints_xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # (K, 2) [m] corners of path_xy
    grid_length_m: float = math.nan  # [m] the 8-connected cell path's length (>= length_m); NaN unless ok

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def summary(self) -> dict:
        """The JSON-friendly fields (no path)."""
        return {"status": self.status, "reason": self.reason,
                "length_m": round(self.length_m, 4) if math.isfinite(self.length_m) else None,
                "cells_expanded": self.cells_expanded, "waypoints": len(self.waypoints_xy)}


def _padded_free(blocked: np.ndarray) -> tuple[np.ndarray, int]:
    rows, cols = blocked.shape
    padded = np.ones((rows + 2, cols + 2), dtype=bool)
    padded[1:-1, 1:-1] = blocked
    return ~padded, cols + 2


def astar_grid(blocked: np.ndarray, start: tuple[int, int], goal: tuple[int, int],
               max_expansions: int = 0) -> GridSearch:
    """A* from ``start`` to ``goal`` (row, col) over the cells where ``blocked`` is False.

    Parameters
    ----------
    blocked : bool ndarray (rows, cols)
    start, goal : (row, col)
        Must be in bounds and unblocked (checked; ValueError otherwise).
    max_expansions : int
        Give up after this many expansions (0 = never).

    Returns
    -------
    GridSearch
        ``cells`` is empty and ``cost_cells`` is inf when the goal cannot be reached.
    """
    blocked = np.asarray(blocked, dtype=bool)
    rows, cols = blocked.shape
    # plain ints: numpy's fixed-width ones overflow in the packed heap keys on a large map (no path found)
    start, goal = (int(start[0]), int(start[1])), (int(goal[0]), int(goal[1]))
    for name, (r, c) in (("start", start), ("goal", goal)):
        if not (0 <= r < rows and 0 <= c < cols) or blocked[r, c]:
            raise ValueError(f"{name} cell {(r, c)} is off the grid or blocked")
    free_np, width = _padded_free(blocked)
    s = (start[0] + 1) * width + start[1] + 1
    t = (goal[0] + 1) * width + goal[1] + 1
    if s == t:
        return GridSearch(cells=[tuple(start)], cost_cells=0.0, expanded=0)

    # Plain bytes / C arrays in the inner loop: nothing proportional to the grid is built per search
    # beyond the padded mask, so short searches on big maps stay cheap.
    free = free_np.ravel().tobytes()  # 1 = free, per flat index
    n = len(free)
    w = width
    gr, gc = goal[0] + 1, goal[1] + 1
    a, b = STRAIGHT, DIAGONAL
    # (offset, cost, orthogonal offsets that must be free for a diagonal; 0 = straight move)
    moves = ((1, a, 0, 0), (-1, a, 0, 0), (w, a, 0, 0), (-w, a, 0, 0),
             (w + 1, b, w, 1), (w - 1, b, w, -1), (-w + 1, b, -w, 1), (-w - 1, b, -w, -1))
    inf = math.inf
    big = 1 << 62
    g = array("q", [big]) * n  # C-level fill: cheap even for big grids
    parent = array("q", [-1]) * n
    g[s] = 0
    closed = bytearray(n)

    def octile(v: int) -> int:
        """Octile distance to the goal in integer cost units (exact on an empty grid)."""
        r, c = divmod(v, w)
        dr, dc = abs(r - gr), abs(c - gc)
        return b * dc + a * (dr - dc) if dr > dc else b * dr + a * (dc - dr)

    h0 = octile(s)
    # Integer costs make equal-f ties exact, so the (f, h) tie-break really prefers cells near the goal.
    # The heap holds plain ints (f, h, cell) packed as ((f * hspan) + h) * n + cell: cheaper than tuples.
    hspan = octile(0) + octile(n - 1) + 1  # > any h on this grid
    heap = [(h0 * hspan + h0) * n + s]
    push, pop = heapq.heappush, heapq.heappop
    expanded = 0
    limit_hit = False
    found = False
    while heap:
        u = pop(heap) % n
        if closed[u]:
            continue
        if u == t:
            found = True
            break
        closed[u] = 1
        expanded += 1
        if max_expansions and expanded >= max_expansions:
            limit_hit = True
            break
        gu = g[u]
        for d, cost, o1, o2 in moves:
            v = u + d
            if not free[v] or closed[v]:
                continue
            if o1 and not (free[u + o1] and free[u + o2]):
                continue
            ng = gu + cost
            if ng < g[v]:
                g[v] = ng
                parent[v] = u
                r, c = divmod(v, w)
                dr, dc = abs(r - gr), abs(c - gc)
                hv = b * dc + a * (dr - dc) if dr > dc else b * dr + a * (dc - dr)
                push(heap, ((ng + hv) * hspan + hv) * n + v)
    if not found:
        return GridSearch(cells=[], cost_cells=inf, expanded=expanded, limit_hit=limit_hit)
    cells = []
    v = t
    while v != -1:
        r, c = divmod(v, w)
        cells.append((r - 1, c - 1))
        v = parent[v]
    cells.reverse()
    return GridSearch(cells=cells, cost_cells=cell_path_cost(cells), expanded=expanded)


def grid_graph(blocked: np.ndarray):
    """The 8-connected, no-corner-cutting grid as a scipy CSR matrix (edge weights in cells).

    Node ``r * cols + c`` is cell (r, c); built with vectorised numpy.
    """
    from scipy.sparse import csr_matrix

    blocked = np.asarray(blocked, dtype=bool)
    rows, cols = blocked.shape
    free = ~blocked
    idx = np.arange(rows * cols).reshape(rows, cols)
    src, dst, wts = [], [], []

    def shifted(dr: int, dc: int):
        """Cells (r, c) with (r+dr, c+dc) in bounds: slices for the source and the neighbour."""
        a = (slice(max(-dr, 0), rows - max(dr, 0)), slice(max(-dc, 0), cols - max(dc, 0)))
        b = (slice(max(dr, 0), rows - max(-dr, 0)), slice(max(dc, 0), cols - max(-dc, 0)))
        return a, b

    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr == 0 and dc == 0:
                continue
            a, b = shifted(dr, dc)
            ok = free[a] & free[b]
            if dr and dc:
                # the two orthogonal cells the diagonal passes, seen from the source cell
                ok &= free[a[0].start + dr: a[0].stop + dr, a[1]] & free[a[0], a[1].start + dc: a[1].stop + dc]
            src.append(idx[a][ok])
            dst.append(idx[b][ok])
            wts.append(np.full(int(ok.sum()), SQRT2 if (dr and dc) else 1.0))
    n = rows * cols
    return csr_matrix((np.concatenate(wts), (np.concatenate(src), np.concatenate(dst))), shape=(n, n))


def dijkstra_cost_grid(blocked: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> float:
    """Reference shortest-path length [cells] by scipy's Dijkstra on :func:`grid_graph`; inf if none."""
    from scipy.sparse.csgraph import dijkstra

    blocked = np.asarray(blocked, dtype=bool)
    cols = blocked.shape[1]
    graph = grid_graph(blocked)
    dist = dijkstra(graph, directed=True, indices=start[0] * cols + start[1])
    return float(dist[goal[0] * cols + goal[1]])


def _nearest_free_cell(blocked: np.ndarray, row: int, col: int, radius_cells: int) -> tuple[int, int] | None:
    rows, cols = blocked.shape
    r0, r1 = max(row - radius_cells, 0), min(row + radius_cells + 1, rows)
    c0, c1 = max(col - radius_cells, 0), min(col + radius_cells + 1, cols)
    window = ~blocked[r0:r1, c0:c1]
    if not window.any():
        return None
    rr, cc = np.nonzero(window)
    d2 = (rr + r0 - row) ** 2 + (cc + c0 - col) ** 2
    k = int(np.argmin(d2))
    if d2[k] > radius_cells**2:
        return None
    return int(rr[k] + r0), int(cc[k] + c0)


def nearest_free_xy(costmap: Costmap, x: float, y: float, radius_m: float) -> tuple[float, float] | None:
    """The centre [m] of the free costmap cell nearest (x, y) [m] within ``radius_m``; None if there is none
    (or the point is off the map or not finite). A goal a robot cannot stand on, such as a person standing
    nearer a shelf than the robot's radius, becomes the nearest place it can.

    >>> from shared.maps import OccupancyMap
    >>> from services.plan.costmap import CostmapParams, build_costmap
    >>> grid = np.zeros((20, 20), dtype=np.int8); grid[:, 10:] = 100
    >>> params = CostmapParams(robot_radius_m=0.2, safety_margin_m=0.0)
    >>> cm = build_costmap(OccupancyMap(grid=grid, resolution=0.1), params)
    >>> x, y = nearest_free_xy(cm, 0.95, 1.0, 0.5)
    >>> x < 0.8
    True
    """
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(radius_m)):
        return None
    row, col = costmap.world_to_cell(x, y)
    if not costmap.in_bounds(row, col):
        return None
    cell = _nearest_free_cell(costmap.blocked, row, col, int(radius_m / costmap.resolution))
    return None if cell is None else costmap.cell_to_world(*cell)


def _check_point(costmap: Costmap, name: str, x: float, y: float) -> tuple[tuple[int, int] | None, str]:
    """Cell of a start/goal point, or None and the reason it is invalid."""
    try:
        x, y = float(x), float(y)
    except (TypeError, ValueError):
        return None, f"{name} ({x!r}, {y!r}) is not a number"
    if not (math.isfinite(x) and math.isfinite(y)):
        return None, f"{name} ({x}, {y}) is not finite"
    row, col = costmap.world_to_cell(x, y)
    if not costmap.in_bounds(row, col):
        x1 = costmap.origin_x + costmap.cols * costmap.resolution
        y1 = costmap.origin_y + costmap.rows * costmap.resolution
        return None, (f"{name} ({x:.3f}, {y:.3f}) is off the map "
                      f"(x {costmap.origin_x:.2f}..{x1:.2f}, y {costmap.origin_y:.2f}..{y1:.2f} m)")
    if costmap.lethal[row, col]:
        return None, f"{name} ({x:.3f}, {y:.3f}) is inside an obstacle"
    return (row, col), ""


def plan_path(costmap: Costmap, start_xy: tuple[float, float], goal_xy: tuple[float, float],
              params: AStarParams | None = None) -> PlanResult:
    """Plan a collision-free path for the robot's centre from ``start_xy`` to ``goal_xy`` [m, map frame].

    Parameters
    ----------
    costmap : Costmap
        Inflated by the robot's radius (see :func:`services.plan.costmap.build_costmap`).
    start_xy, goal_xy : (x, y) [m]
    params : AStarParams

    Returns
    -------
    PlanResult
        Never raises for bad points: NaN, off-map or in-obstacle points give
        ``invalid``; no path gives ``unreachable``. ``path_xy`` runs from
        the start cell's centre to the goal cell's centre through
        ``waypoints_xy`` (cell centres), points at most one cell apart.
    """
    params = params or AStarParams()
    start_cell, why = _check_point(costmap, "start", *start_xy)
    if start_cell is None:
        return PlanResult(status="invalid", reason=why)
    goal_cell, why = _check_point(costmap, "goal", *goal_xy)
    if goal_cell is None:
        return PlanResult(status="invalid", reason=why)
    if costmap.blocked[goal_cell]:
        return PlanResult(status="invalid",
                          reason=f"goal ({goal_xy[0]:.3f}, {goal_xy[1]:.3f}) is closer than the robot radius "
                                 f"{costmap.params.inflation_m:.2f} m to an obstacle")
    note = ""
    if costmap.blocked[start_cell]:
        snap = _nearest_free_cell(costmap.blocked, *start_cell, int(params.start_snap_m / costmap.resolution))
        if snap is None:
            return PlanResult(status="invalid",
                              reason=f"start ({start_xy[0]:.3f}, {start_xy[1]:.3f}) is within the robot radius of an "
                                     f"obstacle and no free cell is within {params.start_snap_m:.2f} m")
        note = f"start moved {math.dist(snap, start_cell) * costmap.resolution:.2f} m out of the inflation zone"
        start_cell = snap
    labels = costmap.components()
    if labels[start_cell] != labels[goal_cell]:  # different free regions: no search needed
        return PlanResult(status="unreachable", reason="start and goal lie in separate free regions of the map")
    if params.search == "python":
        search = astar_grid
    else:
        from .astar_jit import astar_compiled as search  # numba: imported (and compiled) on the first plan
    found = search(costmap.blocked, start_cell, goal_cell, max_expansions=params.max_expansions)
    if not found.cells:
        why = "search limit reached" if found.limit_hit else "no collision-free path joins start and goal"
        return PlanResult(status="unreachable", reason=why, cells_expanded=found.expanded)
    cells = np.asarray(found.cells)
    grid_length_m = found.cost_cells * costmap.resolution
    if not params.shorten:
        path = costmap.cells_to_world(cells[:, 0], cells[:, 1])
        return PlanResult(status="ok", reason=note, path_xy=path, length_m=grid_length_m,
                          cells_expanded=found.expanded, waypoints_xy=path, grid_length_m=grid_length_m)
    from .astar_jit import resample, shorten

    corners = shorten(costmap.blocked, cells)
    waypoints = costmap.cells_to_world(corners[:, 0], corners[:, 1])
    path = resample(waypoints, costmap.resolution)
    length_m = float(np.sum(np.hypot(*np.diff(waypoints, axis=0).T)))
    return PlanResult(status="ok", reason=note, path_xy=path, length_m=length_m,
                      cells_expanded=found.expanded, waypoints_xy=waypoints, grid_length_m=grid_length_m)


def path_is_valid(blocked: np.ndarray, cells) -> tuple[bool, str]:
    """Check a cell path: in bounds, unblocked, 8-connected steps, no corner cutting.

    Returns (ok, reason). Used by the tests as an independent check of A*'s output.
    """
    blocked = np.asarray(blocked, dtype=bool)
    rows, cols = blocked.shape
    cells = [tuple(int(v) for v in c) for c in cells]
    if not cells:
        return False, "empty path"
    for r, c in cells:
        if not (0 <= r < rows and 0 <= c < cols):
            return False, f"cell {(r, c)} off the grid"
        if blocked[r, c]:
            return False, f"cell {(r, c)} is blocked"
    for (r0, c0), (r1, c1) in zip(cells, cells[1:], strict=False):
        dr, dc = r1 - r0, c1 - c0
        if max(abs(dr), abs(dc)) != 1:
            return False, f"step {(r0, c0)} -> {(r1, c1)} is not 8-connected"
        if dr and dc and (blocked[r0 + dr, c0] or blocked[r0, c0 + dc]):
            return False, f"step {(r0, c0)} -> {(r1, c1)} cuts a corner"
    return True, ""


def cell_path_cost(cells) -> float:
    """Length [cells] of a cell path (1 per straight step, √2 per diagonal)."""
    arr = np.asarray(cells, dtype=float)
    if len(arr) < 2:
        return 0.0
    steps = np.abs(np.diff(arr, axis=0))
    return float(np.sum(np.where(steps.sum(axis=1) == 2, SQRT2, 1.0)))
