"""Room to draw: the path a shape sweeps from where the messenger stands, and the turn of a square or circle
that keeps it clear of the map's walls and posts.

The messenger gestures from where its approach ended. The spot it drove to
keeps ``gesture_room_m`` of wall clearance at its centre, but a shape is not
drawn round its start: a square's far corner lies 0.57 m from it, and the
approach can end up to ``spot_near_m`` from a checked spot, or anywhere when
the package robot was near enough to go straight in. On the depot map
(development seed 516) a square drawn from beside a pillar stopped against
it after 0.2 m, and the package robot saw no square. A square or a circle
may be drawn at any turn and either way round (the classifier does not care),
so :func:`roomiest_plan` picks one whose whole path keeps the messenger's body
off the walls. A triangle's geometry carries the direction, so it is only
checked (:func:`path_clearance_m`).

Examples
--------
>>> import numpy as np
>>> from services.plan.costmap import CostmapParams, build_costmap
>>> from shared.maps import OccupancyMap
>>> grid = np.zeros((60, 60), dtype=np.int8)
>>> grid[:, 40:] = 100                                       # a wall from x = 2.0 m on (0.05 m cells)
>>> costmap = build_costmap(OccupancyMap(grid, resolution=0.05), CostmapParams(robot_radius_m=0.12))
>>> plan, room = roomiest_plan("square", costmap, (1.6, 1.5, 0.0), need_m=0.17)   # facing the wall, 0.4 m off
>>> round(math.degrees(plan.segments[1].amount)), plan.ccw, room >= 0.17  # turned to keep clear of it
(60, True, True)
"""

from __future__ import annotations

import math

import numpy as np

from services.dance.shapes import DanceParams, ShapePlan, plan_shape
from services.plan.costmap import Costmap

#: turns tried for a square or circle [deg], the plain one (0: its first side straight ahead) first
TURNS_DEG = (0, 30, -30, 60, -60, 90, -90, 120, -120, 150, -150, 180)


def shape_path(plan: ShapePlan, pose: tuple[float, float, float], step_m: float = 0.05) -> np.ndarray:
    """The (n, 2) points [m] the messenger's centre passes through drawing ``plan`` from map pose ``pose``
    (x [m], y [m], yaw [rad]), every ``step_m`` along lines and arcs (the nominal path, no control error)."""
    x, y, yaw = pose
    points = [(x, y)]
    for seg in plan.segments:
        if seg.kind == "turn":
            yaw += seg.amount
        elif seg.kind == "line":
            n = max(1, math.ceil(abs(seg.amount) / step_m))
            for k in range(1, n + 1):
                d = seg.amount * k / n
                points.append((x + d * math.cos(yaw), y + d * math.sin(yaw)))
            x, y = points[-1]
        elif seg.kind == "arc":
            sign = 1.0 if seg.amount >= 0 else -1.0
            cx, cy = x - sign * seg.radius_m * math.sin(yaw), y + sign * seg.radius_m * math.cos(yaw)
            n = max(1, math.ceil(abs(seg.amount) * seg.radius_m / step_m))
            for k in range(1, n + 1):
                a = yaw + seg.amount * k / n
                points.append((cx + sign * seg.radius_m * math.sin(a), cy - sign * seg.radius_m * math.cos(a)))
            x, y = points[-1]
            yaw += seg.amount
    return np.array(points)


def path_clearance_m(costmap: Costmap, plan: ShapePlan, pose: tuple[float, float, float]) -> float:
    """The least wall clearance [m] along the shape's path from ``pose`` (0 off the map)."""
    pts = shape_path(plan, pose)
    return float(np.min(costmap.clearance_at(pts[:, 0], pts[:, 1])))


def roomiest_plan(shape: str, costmap: Costmap, pose: tuple[float, float, float], need_m: float,
                  params: DanceParams | None = None) -> tuple[ShapePlan, float]:
    """The square or circle to draw from ``pose``: the first turn in :data:`TURNS_DEG` (counter-clockwise,
    then clockwise) whose path keeps ``need_m`` [m] of clearance; if none does, the one with the most.
    Returns the plan and its path's least clearance [m]."""
    best: tuple[ShapePlan, float] | None = None
    for turn in TURNS_DEG:
        for ccw in (True, False):
            plan = plan_shape(shape, math.radians(turn), 0.0, params, ccw=ccw)
            room = path_clearance_m(costmap, plan, pose)
            if room >= need_m:
                return plan, room
            if best is None or room > best[1]:
                best = (plan, room)
    return best
