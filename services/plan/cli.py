"""``waggle plan --map FILE --from X,Y --to X,Y``: plan one path with A* and print it.

    waggle plan --map FILE --from X,Y --to X,Y [--json PATH] [--png PATH] [--radius M] [--margin M]

Loads any ROS map_server map (or ``testbed``, the simulator's hall shipped as a
map file: :data:`shared.maps.TESTBED_MAP`), inflates it by the robot radius and
runs A*. Coordinates are map metres. It prints one JSON object
``{"status", "reason", "length_m", "cells_expanded", "waypoints", "plan_ms", "costmap_ms"}``
(``plan_ms`` on the costmap already built, ``costmap_ms`` its build);
``--json`` also writes the path (dense, at most a cell apart) and its
waypoints, ``--png`` draws the map with the path. Exit
status: 0 ok, 1 unreachable, 2 bad input (a missing or malformed map, or an
invalid start/goal: one-line error on stderr; for an invalid goal the JSON
is printed too).

``waggle plan`` (:func:`services.plan.service.main`) comes here when
``--from`` or ``--to`` is given, and runs the plan service otherwise.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from shared.args import ArgumentParser
from shared.maps import MapError, OccupancyMap, load_any_map

from .astar import PlanResult, plan_path
from .costmap import Costmap, CostmapParams, build_costmap
from .dwa import RobotLimits


class CliError(Exception):
    """Bad command-line input: printed as one line, exit status 2."""


class _OneLineParser(ArgumentParser):  # points of any sign: --from -12,-23.5
    def error(self, message: str):  # noqa: D401 - argparse API
        raise CliError(message)


def parse_xy(text: str, flag: str) -> tuple[float, float]:
    """``"X,Y"`` -> (x, y) [m]; NaN/inf pass through (the planner reports them as invalid).

    >>> parse_xy("1.5,-2", "--to")
    (1.5, -2.0)
    """
    parts = str(text).split(",")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise CliError(f"{flag} {text!r}: expected two numbers X,Y") from None
    if len(values) != 2:
        raise CliError(f"{flag} {text!r}: expected two numbers X,Y")
    return values  # type: ignore[return-value]


def draw_png(path: str | Path, costmap: Costmap, occupancy: OccupancyMap, result: PlanResult,
             start_xy: tuple[float, float], goal_xy: tuple[float, float]) -> None:
    """Write the map (free white, obstacle black, unknown grey, inflation pink) with the path in blue."""
    import cv2

    grid = occupancy.grid
    img = np.full(grid.shape + (3,), 255, dtype=np.uint8)
    img[costmap.blocked] = (200, 200, 255)  # BGR pink: inflation zone
    img[grid == -1] = (160, 160, 160)
    img[(grid >= 50)] = (0, 0, 0)
    scale = max(1, int(math.ceil(800 / max(grid.shape[1], 1))))
    img = cv2.resize(img, (grid.shape[1] * scale, grid.shape[0] * scale), interpolation=cv2.INTER_NEAREST)

    def px(x: float, y: float) -> tuple[int, int]:
        col = (x - costmap.origin_x) / costmap.resolution * scale
        row = (y - costmap.origin_y) / costmap.resolution * scale
        return int(round(col)), int(round(row))

    if result.ok and len(result.path_xy) > 1:
        pts = np.array([px(x, y) for x, y in result.path_xy], dtype=np.int32)
        cv2.polylines(img, [pts.reshape(-1, 1, 2)], False, (255, 80, 0), max(1, scale), cv2.LINE_AA)
    for (x, y), colour in ((start_xy, (0, 170, 0)), (goal_xy, (0, 0, 230))):
        if math.isfinite(x) and math.isfinite(y):
            cv2.circle(img, px(x, y), max(3, 2 * scale), colour, -1, cv2.LINE_AA)
    img = img[::-1]  # grid row 0 is the bottom of the map
    if not cv2.imwrite(str(path), np.ascontiguousarray(img)):
        raise OSError(f"cannot write {path}")


def build_parser() -> argparse.ArgumentParser:
    parser = _OneLineParser(prog="waggle plan", description="plan a path with A* on a ROS map_server map",
                            epilog="service mode: waggle plan --robot ID [--map FILE|testbed] [--pose X,Y,YAW]")
    parser.add_argument("--map", required=True, help="map_server YAML, or 'testbed' for the built-in hall")
    parser.add_argument("--from", dest="start", required=True, metavar="X,Y", help="start [m, map frame]")
    parser.add_argument("--to", dest="goal", required=True, metavar="X,Y", help="goal [m, map frame]")
    parser.add_argument("--radius", type=float, default=RobotLimits().radius_m,
                        help="robot radius [m] (default %(default)s)")
    parser.add_argument("--margin", type=float, default=CostmapParams().safety_margin_m, help="extra clearance [m]")
    parser.add_argument("--json", dest="json_path", metavar="PATH", help="also write the result with its path as JSON")
    parser.add_argument("--png", metavar="PATH", help="draw the map with the path")
    return parser


def main(argv: list[str]) -> int:
    """Plan once (see the module docstring); returns the exit status."""
    try:
        args = build_parser().parse_args(argv)
        start, goal = parse_xy(args.start, "--from"), parse_xy(args.goal, "--to")
        if not (math.isfinite(args.radius) and 0 <= args.radius < 5):
            raise CliError(f"--radius {args.radius}: expected metres in [0, 5)")
        if not (math.isfinite(args.margin) and 0 <= args.margin < 5):
            raise CliError(f"--margin {args.margin}: expected metres in [0, 5)")
    except CliError as exc:
        print(f"waggle plan: {exc}", file=sys.stderr)
        return 2
    try:
        occupancy = load_any_map(args.map)
        t0 = time.perf_counter()
        costmap = build_costmap(occupancy, CostmapParams(robot_radius_m=args.radius, safety_margin_m=args.margin))
        t1 = time.perf_counter()
        result = plan_path(costmap, start, goal)
        plan_ms, costmap_ms = (time.perf_counter() - t1) * 1e3, (t1 - t0) * 1e3
    except MapError as exc:
        print(f"waggle plan: bad map: {exc}", file=sys.stderr)
        return 2
    except ValueError as exc:  # e.g. a rotated map
        print(f"waggle plan: {exc}", file=sys.stderr)
        return 2
    summary = result.summary() | {"plan_ms": round(plan_ms, 3), "costmap_ms": round(costmap_ms, 3)}
    print(json.dumps(summary))
    try:
        if args.json_path:
            full = summary | {"map": occupancy.source, "from": list(start), "to": list(goal),
                              "radius_m": args.radius, "path": np.round(result.path_xy, 4).tolist(),
                              "waypoints_xy": np.round(result.waypoints_xy, 4).tolist()}
            Path(args.json_path).write_text(json.dumps(full) + "\n")
        if args.png:
            draw_png(args.png, costmap, occupancy, result, start, goal)
    except OSError as exc:
        print(f"waggle plan: cannot write output: {exc}", file=sys.stderr)
        return 2
    if result.status == "invalid":
        print(f"waggle plan: invalid: {result.reason}", file=sys.stderr)
        return 2
    return 0 if result.ok else 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main(sys.argv[1:]))
