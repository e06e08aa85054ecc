"""Where the messenger sees the package robot: its detector's box, checked and ranged by its lidar (pure).

The detector's box gives a bearing and, from the box's height, a range good to about ten centimetres
(:func:`services.dance.approach.range_package_robot`). The lidar does two things with it:

* **ranges it** to about a centimetre, from the beams that hit the robot's near face
  (:func:`~services.dance.approach.range_from_scan`);
* **refutes it** where a robot cannot stand: every beam across the box ends on the map's walls or passes
  through where the box puts the robot (:func:`~services.dance.approach.only_map_at`,
  :func:`~services.dance.approach.scan_sees_through`). Shelving, a doorway and a pole have each been read as a
  package robot by the detector on the depot map.

Returns from the map's own walls and poles are masked first, across the whole box: a pole in front of the
package robot is not its face.

>>> from shared.camera import intrinsics_from_fov
>>> from shared.messages import Box
>>> cam = intrinsics_from_fov(640, 480, 62.2, mount_height_m=0.22, tilt_down_rad=math.radians(-12))
>>> box = Box(label="package_robot", score=0.9, x1=300, y1=120, x2=340, y2=300)
>>> s = sight_package_robot(box, cam)              # no lidar: the box alone
>>> s.lidar_ranged, s.false_box, round(s.bearing_rad, 3)
(False, False, 0.0)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from services.dance.approach import (
    LIDAR_REACH_MARGIN_M,
    GestureApproachParams,
    mask_mapped_returns,
    only_map_at,
    range_from_scan,
    range_package_robot,
    scan_sees_through,
)
from shared.camera import pixel_ray
from shared.messages import Box, CameraInfo, LaserScan

PERSON_OVERLAP = 0.5  # share of a package-robot box inside a person box beyond which it is taken for her
MASK_HALF_WIDTH_RAD = 0.1  # [rad] at least this either side of a box's bearing, mapped returns are masked


@dataclass(frozen=True)
class BoxSighting:
    """The package robot as one frame's box shows it."""

    bearing_rad: float | None  # [rad] left positive; None: not seen
    range_m: float | None  # [m] centre to centre; None: too near to range
    lidar_ranged: bool = False  # the range came from lidar beams that hit a body there
    false_box: bool = False  # the lidar refutes the box: nothing stands there


NOT_SEEN = BoxSighting(None, None)


def pixel_bearing(u: float, v: float, cam: CameraInfo) -> float:
    """Bearing [rad] in the robot's frame of the ray through pixel (u, v)."""
    ray = pixel_ray(u, v, cam)
    return math.atan2(ray[1], ray[0])


def overlap(a: Box, b: Box) -> float:
    """The share of box ``a``'s area that lies inside box ``b``."""
    w = max(0.0, min(a.x2, b.x2) - max(a.x1, b.x1))
    h = max(0.0, min(a.y2, b.y2) - max(a.y1, b.y1))
    area = max(1e-9, (a.x2 - a.x1) * (a.y2 - a.y1))
    return w * h / area


def package_robot_box(boxes: Sequence[Box], target_label: str) -> Box | None:
    """The box most likely the package robot: the best by score times height, leaving out a box that mostly
    covers a person's box at least as sure (the person read as a robot)."""
    people = [b for b in boxes if b.label == "person"]
    candidates = [b for b in boxes if b.label == target_label
                  and not any(overlap(b, h) > PERSON_OVERLAP and h.score >= b.score for h in people)]
    return max(candidates, key=lambda b: b.score * (b.y2 - b.y1)) if candidates else None


def sight_package_robot(box: Box, cam: CameraInfo, scan: LaserScan | None = None,
                        map_pose: tuple[float, float, float] | None = None,
                        clearance_at: Callable | None = None,
                        params: GestureApproachParams | None = None) -> BoxSighting:
    """The package robot's bearing and range from ``box``, ranged and checked by ``scan`` (None: the box alone).

    ``map_pose`` (x [m], y [m], yaw [rad]) and ``clearance_at(x, y)`` (the map's distance to its nearest
    obstacle [m], vectorised) let the map's own returns be masked and the wall tests run; without them the
    lidar only ranges, and refutes a box whose beams all pass through.
    """
    p = params or GestureApproachParams()
    bearing, rng = range_package_robot(box.x1, box.y1, box.x2, box.y2, cam, p)
    if scan is None:
        return BoxSighting(bearing, rng)
    ranges = scan.ranges
    mid_v = 0.5 * (box.y1 + box.y2)
    edges = (pixel_bearing(box.x1, mid_v, cam), pixel_bearing(box.x2, mid_v, cam))
    if map_pose is not None and clearance_at is not None:
        # masked across the whole box, so that the wall test below sees every beam of it
        half = max(MASK_HALF_WIDTH_RAD, *(abs(math.remainder(e - bearing, 2 * math.pi)) for e in edges))
        ranges = mask_mapped_returns(ranges, scan.angle_min_rad, scan.angle_increment_rad, map_pose, clearance_at,
                                     bearing, half)
    # the camera sits mount_x ahead of the lidar at the centre: the same bearing within a degree at 2.5 m
    lidar = range_from_scan(bearing, rng, scan.angle_min_rad, scan.angle_increment_rad, ranges, p.target_radius_m,
                            near_box_m=p.near_box_m)
    if lidar is not None:
        return BoxSighting(bearing, lidar, lidar_ranged=True)
    if rng is None:
        # the box gives no range (cut by the image's edge: it would be near) and the lidar shows nothing but the
        # map at its bearing: a wall or a pole read as a robot
        return BoxSighting(None, None, false_box=True)
    reach = scan.range_max_m - LIDAR_REACH_MARGIN_M
    if ranges is not scan.ranges and only_map_at(edges, rng, scan.angle_min_rad, scan.angle_increment_rad,
                                                 scan.ranges, ranges, reach_m=reach):
        # every beam there ends on a mapped wall at or before the box's range, or passes where it stands
        return BoxSighting(None, None, false_box=True)
    # the raw returns: a beam that ended on a mapped wall beyond where the box puts the robot's face passed that
    # place as surely as one that returned nothing (a mapped pole in front of it returns nearer)
    if scan_sees_through(bearing, rng, scan.angle_min_rad, scan.angle_increment_rad, scan.ranges, scan.range_max_m,
                         p.target_radius_m):
        return BoxSighting(None, None, false_box=True)
    return BoxSighting(bearing, rng)
