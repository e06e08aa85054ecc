"""Which of the detector's person boxes the messenger takes for people: not those the lidar shows are the map.

The builtin detector reads some fixtures as a standing person. From where a messenger stops after drawing, the
testbed's manipulator cell (an orange arm on a pedestal beside a low table) gives a person box at 0.4-0.6
confidence (development: an idle messenger faced it for good, turning neither to open floor nor to anyone).
A person stands on the floor, so the lidar's beams towards her end on her legs, which are not on the map. When
every beam across the middle of a person box returned and ended on the map's walls, shelves or tables, nobody
stands there in front of them: the box is a fixture. Someone wholly hidden behind a mapped table is dropped
too; she cannot be read from there, and walks round it to be.

Without a scan or a map position nothing is dropped: the lidar is the evidence, and absent evidence keeps the box.

>>> import math
>>> import numpy as np
>>> wall_x3 = lambda x, y: np.abs(np.asarray(x) - 3.0)      # a mapped wall along x = 3 m
>>> ranges = [3.0] * 360                                      # the lidar sees the wall straight ahead...
>>> on_the_map(-0.05, 0.05, -math.pi, 2 * math.pi / 360, ranges, (0.0, 0.0, 0.0), wall_x3)
True
>>> for i in range(177, 184): ranges[i] = 2.6                # ...and her legs 2.6 m away
>>> on_the_map(-0.05, 0.05, -math.pi, 2 * math.pi / 360, ranges, (0.0, 0.0, 0.0), wall_x3)
False
"""

from __future__ import annotations

import math

import numpy as np

from shared.bodies import BODIES
from shared.box_ranging import box_range_bearing
from shared.camera import CameraInfo, pixel_ray
from shared.messages import Box, LaserScan

from .approach import beams_near, ends_on_map
from .spots import sighting_on_map

__all__ = ["MIDDLE_FRACTION", "box_bearings", "on_the_map", "people_boxes"]

MIDDLE_FRACTION = 0.5  # the middle half of a box's width: its edges may show the wall beside her


def box_bearings(box: Box, camera: CameraInfo, fraction: float = MIDDLE_FRACTION) -> tuple[float, float]:
    """(lo, hi) bearings [rad] of the middle ``fraction`` of a box's width, counter-clockwise from ahead."""
    mid_v = 0.5 * (box.y1 + box.y2)
    inset = 0.5 * (1.0 - fraction) * (box.x2 - box.x1)
    a, b = (pixel_ray(u, mid_v, camera) for u in (box.x1 + inset, box.x2 - inset))
    lo, hi = sorted((math.atan2(a[1], a[0]), math.atan2(b[1], b[0])))
    return lo, hi


def on_the_map(lo_rad: float, hi_rad: float, angle_min_rad: float, increment_rad: float, ranges,
               pose: tuple[float, float, float], clearance_at, clear_m: float = 0.12) -> bool:
    """Whether every lidar beam between bearings ``lo_rad`` and ``hi_rad`` returned and ended within ``clear_m``
    [m] of the map's obstacles (``clearance_at(x, y)`` [m], vectorised); False when no beam lies between them.
    ``pose`` is the robot's map pose (x [m], y [m], yaw [rad])."""
    n = len(ranges)
    if n == 0 or not (math.isfinite(lo_rad) and math.isfinite(hi_rad)):
        return False
    centre, half = 0.5 * (lo_rad + hi_rad), 0.5 * abs(hi_rad - lo_rad)
    idx = beams_near(centre, max(half, 0.5 * increment_rad), angle_min_rad, increment_rad, n)  # a narrow box: its beam
    if not idx:
        return False
    sub = np.array([float(ranges[j]) for j in idx])
    angles = angle_min_rad + increment_rad * np.array(idx, dtype=float)
    return bool(np.all(ends_on_map(sub, angles, pose, clearance_at, clear_m)))


def people_boxes(boxes, camera: CameraInfo, scan: LaserScan | None, pose: tuple[float, float, float] | None,
                 clearance_at) -> list[Box]:
    """The person boxes of ``boxes`` that may be people: all but those the scan shows are the map (see the module
    docstring). ``clearance_at`` is None without a map."""
    people = [b for b in boxes if b.label == "person"]
    if scan is None or pose is None or clearance_at is None or not people:
        return people
    return [b for b in people
            if not on_the_map(*box_bearings(b, camera), scan.angle_min_rad, scan.angle_increment_rad, scan.ranges,
                              pose, clearance_at)]


def people_on_map(boxes, camera: CameraInfo, pose: tuple[float, float, float]) -> list[tuple[float, float]]:
    """Where the people whose ``boxes`` it sees stand on the map [m], ranged by each box's height from ``pose``
    (x [m], y [m], yaw [rad]); a box that ranges nearer than 0.3 m or beyond 10 m is left out."""
    person = BODIES["person"]
    out = []
    for b in boxes:
        where = box_range_bearing(b, camera, person.height_m, person.near_surface_m, person.box_width_m)
        if math.isfinite(where.range_m) and 0.3 < where.range_m < 10.0:
            out.append(sighting_on_map(pose, where.bearing_rad, where.range_m))
    return out
