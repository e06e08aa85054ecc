"""Speed benchmark of the planners: ``python -m services.plan.bench [--map FILE] [--runs N]``.

Prints the median time of A* corner to corner on the map (default: the
team's ``depot.yaml``) and of one DWA step, each over several runs. "Corner
to corner" is from the free cell of the largest free region nearest the
map's lower-left corner to the one nearest its upper-right corner (and the
other diagonal), with the robot radius of :class:`CostmapParams`.
"""

from __future__ import annotations

import math
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from shared.args import ArgumentParser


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


def _median_ms(fn, runs: int) -> float:
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(times)


def main(argv: list[str] | None = None) -> int:
    from shared.maps import MapError, load_map

    from .astar import plan_path
    from .costmap import build_costmap
    from .dwa import DWAParams, DWAState, RobotLimits, dwa_step

    parser = ArgumentParser(prog="python -m services.plan.bench", description=__doc__.splitlines()[0])
    parser.add_argument("--map", help="map_server YAML (default: the team's depot.yaml)")
    parser.add_argument("--runs", type=int, default=15, help="timed runs per figure (median reported)")
    args = parser.parse_args(argv)
    path = Path(args.map) if args.map else default_map_path()
    if path is None:
        print("bench: depot.yaml not found; set WAGGLE_TEAM_SHARED or pass --map", file=sys.stderr)
        return 2
    try:
        occupancy = load_map(path)
    except MapError as exc:
        print(f"bench: {exc}", file=sys.stderr)
        return 2
    costmap = build_costmap(occupancy)
    print(f"map {path}: {occupancy.cols}x{occupancy.rows} cells at {occupancy.resolution} m, "
          f"robot radius {costmap.params.robot_radius_m} m", flush=True)
    if hasattr(os, "getloadavg"):  # timings on a shared machine depend on what else runs
        print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}", flush=True)
    print(f"costmap build: {_median_ms(lambda: build_costmap(occupancy), args.runs):.2f} ms (median of {args.runs})")
    path_for_dwa = None
    for start, goal in corner_cells(costmap.blocked):
        sxy, gxy = costmap.cell_to_world(*start), costmap.cell_to_world(*goal)
        result = plan_path(costmap, sxy, gxy)
        ms = _median_ms(lambda s=sxy, g=gxy: plan_path(costmap, s, g), args.runs)
        print(f"A* corner to corner ({sxy[0]:.2f}, {sxy[1]:.2f}) -> ({gxy[0]:.2f}, {gxy[1]:.2f}): "
              f"{ms:.1f} ms (median of {args.runs}), status {result.status}, "
              f"length {result.length_m:.2f} m, {result.cells_expanded} cells expanded", flush=True)
        if path_for_dwa is None and result.ok:
            path_for_dwa = result.path_xy
    if args.map is None:  # a harder query on the depot: into the aisle between the shelf rows (many expansions)
        sxy, gxy = (4.0, 7.5), (24.5, 4.1)
        result = plan_path(costmap, sxy, gxy)
        ms = _median_ms(lambda: plan_path(costmap, sxy, gxy), args.runs)
        print(f"A* dock to shelf aisle ({sxy[0]:.2f}, {sxy[1]:.2f}) -> ({gxy[0]:.2f}, {gxy[1]:.2f}): "
              f"{ms:.1f} ms (median of {args.runs}), status {result.status}, "
              f"length {result.length_m:.2f} m, {result.cells_expanded} cells expanded", flush=True)
    if path_for_dwa is None:
        print("bench: no corner-to-corner path; skipping DWA", file=sys.stderr)
        return 1
    limits, params = RobotLimits(), DWAParams()
    x0, y0 = path_for_dwa[0]
    x1, y1 = path_for_dwa[min(20, len(path_for_dwa) - 1)]
    state = DWAState(x=float(x0), y=float(y0), yaw=math.atan2(y1 - y0, x1 - x0), v=0.3, w=0.0)
    people = np.array([[x0 + 1.0, y0 + 0.5, 0.3], [x0 + 2.0, y0 - 0.4, 0.3]])
    goal = (float(path_for_dwa[-1][0]), float(path_for_dwa[-1][1]))

    def step():
        return dwa_step(state, goal, path_for_dwa, costmap, people, limits, params)

    step()  # warm-up
    ms = _median_ms(step, max(args.runs, 50))
    print(f"DWA step ({params.n_linear}x{params.n_angular} samples, {params.horizon_s} s horizon, "
          f"{len(people)} dynamic obstacles): {ms:.2f} ms (median of {max(args.runs, 50)})")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
