"""The planner's compiled kernels: A* on the grid and line-of-sight path shortening, compiled by numba.

:func:`astar_compiled` is :func:`services.plan.astar.astar_grid` statement for
statement (8-connected, integer octile costs, no corner cutting, the same
(f, h, cell) order off the open list), so it returns the same cells, cost and
expansion count. Only the heap is written out: two parallel int64 arrays,
f and h * cells + cell, compared in that order (the reference packs all three
into one Python int, which would overflow int64 on a large map).
:func:`astar_grid` stays the pure-Python reference that the tests hold it to.

Why numba: in a one-off comparison while choosing (corner to corner on a
1000 x 1700-cell map; that script is not kept, so no figures here), this
kernel was faster than tcod's C ``Pathfinder`` with a
no-corner-cutting ``CustomGraph`` and than scikit-image's
``MCP_Geometric``, which is Dijkstra and cuts corners; tcod also has no
expansion limit or count and int32 distances. numba keeps the reference's
exact semantics. ``waggle bench plan --map FILE`` measures this kernel beside
the pure-Python A* on any map. The price: the first call in a fresh
environment compiles (seconds, then cached in ``__pycache__`` or the user
cache).

:func:`shorten` is greedy string pulling: from each kept cell it jumps to the
farthest later cell of the path that it sees, where "sees" is
:func:`line_of_sight`, a supercover walk of the segment between the two cell
centres that visits every cell the segment touches and, where the segment
runs exactly through a cell corner, both cells beside that corner (the
no-corner-cutting rule of a diagonal move). Each jump replaces a stretch of
the path by a straight segment no longer than it, so the shortened path is
never longer than the 8-connected optimum.

Examples
--------
>>> import numpy as np
>>> blocked = np.zeros((5, 5), dtype=bool); blocked[1:4, 2] = True
>>> found = astar_compiled(blocked, (2, 0), (2, 4))
>>> found.cells[0], found.cells[-1], round(found.cost_cells, 3), found.expanded
((2, 0), (2, 4), 6.828, 12)
>>> shorten(blocked, found.cells).tolist()
[[2, 0], [0, 1], [0, 3], [2, 4]]
"""

from __future__ import annotations

import numba
import numpy as np

from .astar import DIAGONAL, STRAIGHT, GridSearch, cell_path_cost


def _jit(fn):
    """``numba.njit`` with an on-disk cache, or without one where no cache folder is writable."""
    try:
        return numba.njit(cache=True, nogil=True)(fn)
    except RuntimeError:  # numba: "cannot cache function ...: no locator available"
        return numba.njit(nogil=True)(fn)


@_jit
def _sift_up(key, cell, i):
    """Move heap entry ``i`` up to its place; entries order by (key, cell)."""
    k, c = key[i], cell[i]
    while i > 0:
        p = (i - 1) >> 1
        if key[p] < k or (key[p] == k and cell[p] < c):
            break
        key[i] = key[p]
        cell[i] = cell[p]
        i = p
    key[i] = k
    cell[i] = c


@_jit
def _sift_down(key, cell, size):
    """After the root was taken: put entry ``size`` (the old last one) at the root and sift it down."""
    k, c = key[size], cell[size]
    i = 0
    while True:
        m = 2 * i + 1
        if m >= size:
            break
        r = m + 1
        if r < size and (key[r] < key[m] or (key[r] == key[m] and cell[r] < cell[m])):
            m = r
        if k < key[m] or (k == key[m] and c < cell[m]):
            break
        key[i] = key[m]
        cell[i] = cell[m]
        i = m
    key[i] = k
    cell[i] = c


@_jit
def _octile(v, w, gr, gc, a, b):
    """Octile distance [cost units] from flat cell ``v`` to the goal (gr, gc) on a grid ``w`` wide."""
    dr, dc = abs(v // w - gr), abs(v % w - gc)
    return b * dc + a * (dr - dc) if dr > dc else b * dr + a * (dc - dr)


@_jit
def _search(free, w, s, t, max_expansions, a, b):
    """A* on the padded flat grid ``free`` (uint8, 1 = free); returns (cells (N, 2) unpadded, expanded, limit_hit)."""
    n = free.size
    gr, gc = t // w, t % w
    g = np.full(n, np.int64(1) << 62, np.int64)
    parent = np.full(n, -1, np.int64)
    closed = np.zeros(n, np.uint8)
    offs = np.array([1, -1, w, -w, w + 1, w - 1, -w + 1, -w - 1], np.int64)
    costs = np.array([a, a, a, a, b, b, b, b], np.int64)
    side1 = np.array([0, 0, 0, 0, w, w, -w, -w], np.int64)  # the orthogonal cells a diagonal passes
    side2 = np.array([0, 0, 0, 0, 1, -1, 1, -1], np.int64)
    cap = 1 << 14
    key = np.empty(cap, np.int64)  # f [cost units]
    cell = np.empty(cap, np.int64)  # h * n + cell: ties on f go to the cell nearer the goal, then the lower index
    g[s] = 0
    h0 = _octile(s, w, gr, gc, a, b)
    key[0] = h0
    cell[0] = h0 * n + s
    size = 1
    expanded = 0
    found = False
    limit_hit = False
    while size > 0:
        u = cell[0] % n
        size -= 1
        if size > 0:
            _sift_down(key, cell, size)
        if closed[u]:
            continue
        if u == t:
            found = True
            break
        closed[u] = 1
        expanded += 1
        if max_expansions > 0 and expanded >= max_expansions:
            limit_hit = True
            break
        gu = g[u]
        for k in range(8):
            v = u + offs[k]
            if free[v] == 0 or closed[v] != 0:
                continue
            if k >= 4 and (free[u + side1[k]] == 0 or free[u + side2[k]] == 0):
                continue
            ng = gu + costs[k]
            if ng < g[v]:
                g[v] = ng
                parent[v] = u
                hv = _octile(v, w, gr, gc, a, b)
                if size == cap:
                    cap *= 2
                    grown = np.empty(cap, np.int64)
                    grown[:size] = key[:size]
                    key = grown
                    grown = np.empty(cap, np.int64)
                    grown[:size] = cell[:size]
                    cell = grown
                key[size] = ng + hv
                cell[size] = hv * n + v
                _sift_up(key, cell, size)
                size += 1
    if not found:
        return np.zeros((0, 2), np.int64), expanded, limit_hit
    m = 0
    v = t
    while v != -1:
        m += 1
        v = parent[v]
    out = np.empty((m, 2), np.int64)
    v = t
    for i in range(m - 1, -1, -1):
        out[i, 0] = v // w - 1
        out[i, 1] = v % w - 1
        v = parent[v]
    return out, expanded, limit_hit


def _padded_free_u8(blocked: np.ndarray) -> np.ndarray:
    """1 = free, with one ring of blocked cells around the grid (no bounds checks in the kernels)."""
    rows, cols = blocked.shape
    free = np.zeros((rows + 2, cols + 2), dtype=np.uint8)
    free[1:-1, 1:-1] = ~blocked
    return free


def astar_compiled(blocked: np.ndarray, start: tuple[int, int], goal: tuple[int, int],
                   max_expansions: int = 0) -> GridSearch:
    """Compiled :func:`services.plan.astar.astar_grid`: same arguments, same result, same ValueError."""
    blocked = np.asarray(blocked, dtype=bool)
    rows, cols = blocked.shape
    start, goal = (int(start[0]), int(start[1])), (int(goal[0]), int(goal[1]))
    for name, (r, c) in (("start", start), ("goal", goal)):
        if not (0 <= r < rows and 0 <= c < cols) or blocked[r, c]:
            raise ValueError(f"{name} cell {(r, c)} is off the grid or blocked")
    if start == goal:
        return GridSearch(cells=[start], cost_cells=0.0, expanded=0)
    w = cols + 2
    if float(DIAGONAL) * (rows + cols + 4) * (rows + 2) * w >= 2.0**62:  # h * n + cell must fit int64
        raise ValueError(f"grid {rows} x {cols} is too large for the compiled search")
    free = _padded_free_u8(blocked).ravel()
    s = (start[0] + 1) * w + start[1] + 1
    t = (goal[0] + 1) * w + goal[1] + 1
    cells, expanded, limit_hit = _search(free, w, s, t, int(max_expansions), STRAIGHT, DIAGONAL)
    if len(cells) == 0:
        return GridSearch(cells=[], cost_cells=float("inf"), expanded=int(expanded), limit_hit=bool(limit_hit))
    path = [(int(r), int(c)) for r, c in cells.tolist()]
    return GridSearch(cells=path, cost_cells=cell_path_cost(path), expanded=int(expanded))


@_jit
def _los(free, w, r0, c0, r1, c1):
    """True if the segment between the centres of padded cells (r0, c0) and (r1, c1) touches only free cells."""
    nr, nc = abs(r1 - r0), abs(c1 - c0)
    sr = 1 if r1 > r0 else -1
    sc = 1 if c1 > c0 else -1
    r, c = r0, c0
    ir, ic = 0, 0
    while ir < nr or ic < nc:
        # next column edge at t = (ic + 1/2) / nc, next row edge at t = (ir + 1/2) / nr, compared exactly
        dec = (1 + 2 * ic) * nr - (1 + 2 * ir) * nc
        if dec == 0:  # exactly through a cell corner: both cells beside it must be free, as for a diagonal move
            if free[(r + sr) * w + c] == 0 or free[r * w + c + sc] == 0:
                return False
            r += sr
            c += sc
            ir += 1
            ic += 1
        elif dec < 0:
            c += sc
            ic += 1
        else:
            r += sr
            ir += 1
        if free[r * w + c] == 0:
            return False
    return True


@_jit
def _shorten(free, w, cells):
    """Indices into ``cells`` (padded coordinates) of the kept cells: first, each farthest visible, last."""
    m = cells.shape[0]
    keep = np.empty(m, np.int64)
    keep[0] = 0
    n = 1
    i = 0
    while i < m - 1:
        j = i + 1  # a valid grid step always sees its neighbour
        while j + 1 < m and _los(free, w, cells[i, 0], cells[i, 1], cells[j + 1, 0], cells[j + 1, 1]):
            j += 1
        keep[n] = j
        n += 1
        i = j
    return keep[:n]


def line_of_sight(blocked: np.ndarray, a: tuple[int, int], b: tuple[int, int]) -> bool:
    """True if the segment between the centres of cells ``a`` and ``b`` (row, col) touches only free cells.

    Conservative: a segment through a cell corner needs both cells beside the corner free.

    >>> blocked = np.zeros((3, 3), dtype=bool); blocked[1, 0] = True
    >>> line_of_sight(blocked, (0, 0), (2, 2)), line_of_sight(blocked, (0, 0), (1, 2))
    (False, True)
    """
    free = _padded_free_u8(np.asarray(blocked, dtype=bool)).ravel()
    w = blocked.shape[1] + 2
    return bool(_los(free, w, int(a[0]) + 1, int(a[1]) + 1, int(b[0]) + 1, int(b[1]) + 1))


def shorten(blocked: np.ndarray, cells) -> np.ndarray:
    """The waypoints (K, 2) int (row, col) of a collision-free cell path after line-of-sight shortening.

    ``cells`` is a valid 8-connected path (e.g. :func:`astar_compiled`'s);
    the first and last cells are kept, and the polyline through the
    waypoints is no longer than the cell path.
    """
    cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    if len(cells) <= 2:
        return cells.copy()
    blocked = np.asarray(blocked, dtype=bool)
    free = _padded_free_u8(blocked).ravel()
    keep = _shorten(free, blocked.shape[1] + 2, cells + 1)
    return cells[keep]


def resample(points: np.ndarray, spacing: float) -> np.ndarray:
    """Points (M, 2) along the polyline ``points`` (K, 2), the vertices kept, consecutive ones ≤ ``spacing`` apart.

    >>> resample(np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 1.0]]), 1.5).tolist()
    [[0.0, 0.0], [1.5, 0.0], [3.0, 0.0], [3.0, 1.0]]
    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(points) < 2:
        return points.copy()
    seg = np.diff(points, axis=0)
    steps = np.maximum(np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / spacing - 1e-9), 1).astype(np.int64)
    which = np.repeat(np.arange(len(seg)), steps)  # segment of each output point but the last
    frac = (np.arange(len(which)) - np.repeat(np.cumsum(steps) - steps, steps)) / np.repeat(steps, steps)
    out = points[which] + seg[which] * frac[:, None]
    return np.vstack([out, points[-1:]])


_warm = False


def warm_up() -> None:
    """Compile (or load from the cache) every kernel now, once per process.

    A robot's first plan must not wait for the compiler: in a fresh environment that takes seconds, and a
    package robot told to go stood still for 20 s (``waggle demo`` in the test suite, under load). The
    navigator calls this when it is built, at the service's start-up.

    >>> warm_up()
    """
    global _warm
    if _warm:
        return
    blocked = np.zeros((4, 4), dtype=bool)
    blocked[1:3, 1] = True
    found = astar_compiled(blocked, (0, 0), (3, 3))
    shorten(blocked, found.cells)
    line_of_sight(blocked, (0, 0), (3, 3))
    _warm = True
