"""Speed benchmark of the planners: ``waggle bench plan [--map FILE|testbed] [--pairs N] [--runs N] [--json OUT]``.

On a costmap already built (its build time is reported once, apart), times
:func:`plan_path` (compiled A* and line-of-sight shortening) on
corner-to-corner pairs and ``--pairs`` random free pairs, and beside it the
pure-Python reference search (``AStarParams(search="python")``, no
shortening) on the same pairs. Per pair it prints the plan time [ms] (median
and max over the runs), the route length [m] with the 8-connected optimum it
came from, and the waypoint count; then one DWA step. ``--json`` writes the
same figures as one object. The map defaults to the team's ``depot.yaml``.

"Corner to corner" is from the free cell of the largest free region nearest
the map's lower-left corner to the one nearest its upper-right corner (and
the other diagonal), with the robot radius of :class:`CostmapParams`.
"""

from __future__ import annotations

import json
import math
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from shared.args import ArgumentParser

#: at most this long [s] on the slow reference per pair (it takes ~1.5 s a plan on a 1000 x 1700-cell map)
PYTHON_BUDGET_S = 3.0


def default_map_path() -> Path | None:
    """``depot.yaml`` from ``$WAGGLE_TEAM_SHARED/maps`` or ``<repo>/../shared/maps``; None if absent."""
    candidates = []
    if os.environ.get("WAGGLE_TEAM_SHARED"):
        candidates.append(Path(os.environ["WAGGLE_TEAM_SHARED"]) / "maps" / "depot.yaml")
    repo = Path(__file__).resolve().parents[2]
    candidates.append(repo.parent / "shared" / "maps" / "depot.yaml")
    for path in candidates:
        if path.is_file():
            return path
    return None


def corner_cells(blocked: np.ndarray) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    """Start/goal cells for both diagonals, inside the largest 8-connected free region.

    Returns [(lower-left, upper-right), (lower-right, upper-left)] as (row, col) pairs.
    """
    import cv2

    _, labels = cv2.connectedComponents((~blocked).astype(np.uint8), connectivity=8)
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0  # label 0 is the blocked background
    cells = np.argwhere(labels == int(np.argmax(sizes)))
    s, d = cells.sum(axis=1), cells[:, 0] - cells[:, 1]

    def cell(i):
        return int(cells[i, 0]), int(cells[i, 1])

    return [(cell(np.argmin(s)), cell(np.argmax(s))), (cell(np.argmin(d)), cell(np.argmax(d)))]


def random_pairs(blocked: np.ndarray, labels: np.ndarray, n: int, seed: int = 0):
    """``n`` (start, goal) cell pairs drawn uniformly from the largest free region (labels as Costmap.components)."""
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    cells = np.argwhere(labels == int(np.argmax(sizes)))
    rng = np.random.default_rng(seed)
    picks = rng.integers(0, len(cells), size=(n, 2))
    return [(tuple(int(v) for v in cells[i]), tuple(int(v) for v in cells[j])) for i, j in picks]


def _times_ms(fn, runs: int) -> list[float]:
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) * 1e3)
    return times


def _median_ms(fn, runs: int) -> float:
    return statistics.median(_times_ms(fn, runs))


def bench_pair(costmap, kind: str, start, goal, runs: int) -> dict:
    """Time the compiled planner and the Python reference on one pair; returns the figures as a dict."""
    from .astar import AStarParams, plan_path

    sxy, gxy = costmap.cell_to_world(*start), costmap.cell_to_world(*goal)
    result = plan_path(costmap, sxy, gxy)
    times = _times_ms(lambda: plan_path(costmap, sxy, gxy), runs)
    reference = AStarParams(search="python", shorten=False)
    t0 = time.perf_counter()
    slow = plan_path(costmap, sxy, gxy, reference)
    first = time.perf_counter() - t0
    py_runs = max(1, min(runs, int(PYTHON_BUDGET_S / max(first, 1e-6))))
    py_times = [first * 1e3] + _times_ms(lambda: plan_path(costmap, sxy, gxy, reference), py_runs - 1)

    def rounded(v: float, nd: int) -> float | None:
        return round(v, nd) if math.isfinite(v) else None

    return {"kind": kind, "start_xy": [round(v, 3) for v in sxy], "goal_xy": [round(v, 3) for v in gxy],
            "status": result.status, "plan_ms": round(statistics.median(times), 3), "plan_ms_max": round(max(times), 3),
            "runs": runs, "length_m": rounded(result.length_m, 3), "grid_length_m": rounded(result.grid_length_m, 3),
            "waypoints": len(result.waypoints_xy), "cells_expanded": result.cells_expanded,
            "python_ms": round(statistics.median(py_times), 3), "python_ms_max": round(max(py_times), 3),
            "python_runs": py_runs, "python_length_m": rounded(slow.length_m, 3),
            "python_cells": len(slow.path_xy), "_times": times}


def _pair_line(i: int, fig: dict) -> str:
    (sx, sy), (gx, gy) = fig["start_xy"], fig["goal_xy"]
    head = f"  {i}. {fig['kind']:<6} ({sx:.2f}, {sy:.2f}) -> ({gx:.2f}, {gy:.2f}): "
    if fig["status"] != "ok":
        return head + f"status {fig['status']}, {fig['plan_ms']:.1f} ms, python {fig['python_ms']:.1f} ms"
    return (head + f"{fig['plan_ms']:.1f} ms (max {fig['plan_ms_max']:.1f}, {fig['runs']} runs), "
            f"length {fig['length_m']:.2f} m (8-connected {fig['grid_length_m']:.2f}), {fig['waypoints']} waypoints"
            f" | python A* {fig['python_ms']:.1f} ms (max {fig['python_ms_max']:.1f}, {fig['python_runs']} runs), "
            f"length {fig['python_length_m']:.2f} m, {fig['python_cells']} cells, "
            f"{fig['python_ms'] / max(fig['plan_ms'], 1e-6):.0f}x")


def main(argv: list[str] | None = None) -> int:
    from shared.maps import MapError, load_any_map

    from .astar import plan_path
    from .costmap import build_costmap

    parser = ArgumentParser(prog="waggle bench plan", description=__doc__.splitlines()[0])
    parser.add_argument("--map", help="map_server YAML, or 'testbed' (default: the team's depot.yaml)")
    parser.add_argument("--runs", type=int, default=15, help="timed runs per figure (median and max reported)")
    parser.add_argument("--pairs", type=int, default=2, help="random free start/goal pairs beside the corners")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random pairs")
    parser.add_argument("--json", dest="json_path", metavar="OUT", help="also write the figures as JSON")
    args = parser.parse_args(argv)
    if args.runs < 1 or args.pairs < 0:
        print("bench plan: --runs must be >= 1 and --pairs >= 0", file=sys.stderr)
        return 2
    spec = args.map or default_map_path()
    if spec is None:
        print("bench plan: depot.yaml not found; set WAGGLE_TEAM_SHARED or pass --map", file=sys.stderr)
        return 2
    try:
        occupancy = load_any_map(spec)
        costmap = build_costmap(occupancy)
    except (MapError, ValueError) as exc:  # missing or malformed file, rotated map
        print(f"bench plan: bad map: {exc}".replace("\n", " "), file=sys.stderr)
        return 2
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else math.nan
    print(f"map {spec}: {occupancy.cols}x{occupancy.rows} cells at {occupancy.resolution} m, "
          f"robot radius {costmap.params.robot_radius_m} m", flush=True)
    print(f"machine: {os.cpu_count()} CPUs, load average {load:.1f}", flush=True)  # timings on a shared machine
    build_runs = max(1, min(args.runs, 5))
    costmap_ms = _median_ms(lambda: build_costmap(occupancy), build_runs)
    print(f"costmap build: {costmap_ms:.2f} ms (median of {build_runs}; not in the plan times)", flush=True)
    t0 = time.perf_counter()
    start, goal = corner_cells(costmap.blocked)[0]
    plan_path(costmap, costmap.cell_to_world(*start), costmap.cell_to_world(*goal))
    compile_s = time.perf_counter() - t0
    print(f"first plan (imports, numba compile or cache load): {compile_s:.2f} s", flush=True)
    pairs = [("corner", s, g) for s, g in corner_cells(costmap.blocked)]
    pairs += [("random", s, g) for s, g in random_pairs(costmap.blocked, costmap.components(), args.pairs, args.seed)]
    if args.map is None:  # a harder query on the depot: into the aisle between the shelf rows
        pairs.append(("aisle", costmap.world_to_cell(4.0, 7.5), costmap.world_to_cell(24.5, 4.1)))
    print(f"A* (compiled + line-of-sight shortening) | python A* (the reference), {len(pairs)} pairs:", flush=True)
    figures = []
    for i, (kind, s, g) in enumerate(pairs, 1):
        fig = bench_pair(costmap, kind, s, g, args.runs)
        figures.append(fig)
        print(_pair_line(i, fig), flush=True)
    corner_times = [t for f in figures if f["kind"] == "corner" and f["status"] == "ok" for t in f["_times"]]
    ok_path = next((f for f in figures if f["status"] == "ok" and f["kind"] == "corner"), None)
    dwa_ms = math.nan
    if ok_path is not None:
        result = plan_path(costmap, tuple(ok_path["start_xy"]), tuple(ok_path["goal_xy"]))
        dwa_ms, dwa_line = _dwa_ms(result.path_xy, costmap, max(args.runs, 50))
        print(dwa_line, flush=True)
    if args.json_path:
        doc = {"map": str(spec), "cells": [occupancy.cols, occupancy.rows], "resolution_m": occupancy.resolution,
               "cpus": os.cpu_count(), "load_average": round(load, 2), "costmap_ms": round(costmap_ms, 3),
               "first_plan_s": round(compile_s, 3),
               "plan_ms": round(statistics.median(corner_times), 3) if corner_times else None,
               "plan_ms_max": round(max(corner_times), 3) if corner_times else None,
               "plan_length_m": [f["length_m"] for f in figures if f["kind"] == "corner"],
               "dwa_step_ms": round(dwa_ms, 3) if math.isfinite(dwa_ms) else None,
               "pairs": [{k: v for k, v in f.items() if not k.startswith("_")} for f in figures]}
        try:
            Path(args.json_path).write_text(json.dumps(doc, indent=1) + "\n")
        except OSError as exc:
            print(f"bench plan: cannot write {args.json_path}: {exc}", file=sys.stderr)
            return 2
    if ok_path is None:
        print("bench plan: no corner-to-corner path; skipped DWA", file=sys.stderr)
        return 1
    return 0


def _dwa_ms(path: np.ndarray, costmap, runs: int) -> tuple[float, str]:
    """Median time [ms] of one DWA step at the start of ``path``, and the line that reports it."""
    from .dwa import DWAParams, DWAState, RobotLimits, dwa_step

    limits, params = RobotLimits(), DWAParams()
    x0, y0 = path[0]
    x1, y1 = path[min(20, len(path) - 1)]
    state = DWAState(x=float(x0), y=float(y0), yaw=math.atan2(y1 - y0, x1 - x0), v=0.3, w=0.0)
    people = np.array([[x0 + 1.0, y0 + 0.5, 0.3], [x0 + 2.0, y0 - 0.4, 0.3]])
    goal = (float(path[-1][0]), float(path[-1][1]))

    def step():
        return dwa_step(state, goal, path, costmap, people, limits, params)

    step()  # warm-up
    ms = _median_ms(step, runs)
    return ms, (f"DWA step ({params.n_linear}x{params.n_angular} samples, {params.horizon_s} s horizon, "
                f"{len(people)} dynamic obstacles): {ms:.2f} ms (median of {runs})")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
