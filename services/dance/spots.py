"""Where the messenger may gesture from, and what it can see: pure geometry on the costmap for
:class:`~services.dance.rendezvous.Rendezvous` (:func:`gesture_spots`, :func:`line_is_clear`,
:func:`sighting_on_map`)."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np

from services.plan.costmap import Costmap

from .rendezvous_params import RendezvousParams

__all__ = ["gesture_spots", "line_is_clear", "segment_distance", "sighting_on_map"]


def sighting_on_map(pose: tuple[float, float, float], bearing_rad: float, range_m: float) -> tuple[float, float]:
    """Where something seen lies on the map [m], from the messenger's map pose (x, y, yaw) and its bearing
    [rad, left positive] and range [m] (the package robot; the people it sees)."""
    x, y, yaw = pose
    return (x + range_m * math.cos(yaw + bearing_rad), y + range_m * math.sin(yaw + bearing_rad))


def line_is_clear(costmap: Costmap, a: tuple[float, float], b: tuple[float, float], clear_m: float,
                  skip_end_m: float = 0.0) -> bool:
    """True if no wall comes within ``clear_m`` of the segment a-b (its last ``skip_end_m`` not checked)."""
    length = math.dist(a, b) - skip_end_m
    if length <= 0:
        return True
    n = max(2, int(length / (0.5 * costmap.resolution)) + 1)
    s = np.linspace(0.0, length / math.dist(a, b), n)
    xs, ys = a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])
    # clearance is measured from wall cells to the robot's centre; the cell itself counts half a cell
    return bool(np.all(costmap.clearance_at(xs, ys) >= clear_m))


def segment_distance(p: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
    """Distance [m] from point p to the segment a-b."""
    ax, ay = a
    dx, dy = b[0] - ax, b[1] - ay
    n2 = dx * dx + dy * dy
    t = 0.0 if n2 == 0 else max(0.0, min(1.0, ((p[0] - ax) * dx + (p[1] - ay) * dy) / n2))
    return math.hypot(p[0] - ax - t * dx, p[1] - ay - t * dy)


def gesture_spots(costmap: Costmap, package_xy: tuple[float, float], from_xy: tuple[float, float],
                  params: RendezvousParams, people=(), toward: tuple[float, float] | None = None
                  ) -> Iterator[tuple[float, float]]:
    """Spots to gesture from, best first: ``standoff_m`` from the package robot, nearest the line to ``from_xy``.

    A spot qualifies when the messenger's centre may stand there, walls are at least ``gesture_room_m``
    away, no person in ``people`` ((x, y) [m]) is within ``person_clear_m``, and the straight line to the
    package robot keeps ``sight_clear_m`` from walls and ``person_sight_m`` from people. ``toward`` (a point
    [m]), when given, replaces ``from_xy`` as the direction the spots are sought round.
    """
    px, py = package_xy
    aim = from_xy if toward is None else toward
    base = math.atan2(aim[1] - py, aim[0] - px)
    steps = int(180.0 / params.spot_step_deg)
    for k in range(steps + 1):
        for sign in ((1,) if k == 0 or k == steps else (1, -1)):
            a = base + sign * math.radians(k * params.spot_step_deg)
            spot = (px + params.standoff_m * math.cos(a), py + params.standoff_m * math.sin(a))
            if costmap.is_blocked_world(*spot) or float(costmap.clearance_at(*spot)) < params.gesture_room_m:
                continue
            if any(math.dist(spot, h) < params.person_clear_m
                   or segment_distance(h, spot, package_xy) < params.person_sight_m for h in people):
                continue
            if line_is_clear(costmap, spot, package_xy, params.sight_clear_m, skip_end_m=params.package_radius_m):
                yield spot
