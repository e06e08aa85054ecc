"""Where the messenger sees people: each person box ranged by its size, then by the lidar where it can.

The messenger keeps its gesture spot clear of people, takes a package-robot
box near a person for that person, and draws towards the person the package
robot follows (:mod:`services.dance.rendezvous`), so a person placed metres
off is worse than a person not seen. A box ranges a person well only while it
holds her whole body (:func:`shared.box_ranging.box_range_bearing`'s
``height`` method); standing within about 1.5 m of the messenger's low camera
her head is cut off and the box is ranged by its bottom edge or its width,
which the detector's boxes of a close, partly seen person make metres too long
(development seed testbed 341: a person 1.0 m away placed 6.4 m away).

The lidar's beams at her bearing hit her legs. :func:`person_range` takes
their median (plus her radius) whenever they return no farther than the box's
range allows: for a box ranged by ``height`` only near that range (a low
obstacle in front of her is hit by the lidar and not by the camera), for any
other box anywhere nearer (nothing beyond the first body the lidar hits along
that bearing can be seen whole, and it is the box's range that is doubtful).

Examples
--------
>>> import math
>>> ranges = [0.0] * 360
>>> for i in range(177, 184): ranges[i] = 0.85          # her legs, 0.85 m ahead
>>> round(person_range(0.0, 6.0, "width", -math.pi, 2 * math.pi / 360, ranges, 0.15), 2)
1.0
>>> person_range(0.0, 6.0, "height", -math.pi, 2 * math.pi / 360, ranges, 0.15)   # a whole body: its size
6.0
"""

from __future__ import annotations

import math

from services.dance.approach import range_from_scan
from services.dance.rendezvous import sighting_on_map
from shared.bodies import BODIES
from shared.box_ranging import box_range_bearing
from shared.messages import CameraInfo, Detections, LaserScan

#: [m] person boxes ranged nearer than this, or farther, are not placed (a box that small is not a person)
MIN_RANGE_M = 0.3
MAX_RANGE_M = 10.0


def person_range(bearing_rad: float, box_range_m: float, method: str, angle_min_rad: float, increment_rad: float,
                 ranges, near_surface_m: float) -> float:
    """A person's centre range [m] at ``bearing_rad``: the lidar's where its beams there hit her (see the module
    docstring), else ``box_range_m`` (ranged by ``method``)."""
    if not math.isfinite(box_range_m):
        return box_range_m
    near_box = 0.0 if method == "height" else math.inf  # a cut box: any nearer return may be her
    lidar = range_from_scan(bearing_rad, box_range_m, angle_min_rad, increment_rad, ranges, near_surface_m,
                            near_box_m=near_box)
    return box_range_m if lidar is None else lidar


def people_on_map(det: Detections, cam: CameraInfo, pose: tuple[float, float, float],
                  scan: LaserScan | None = None) -> list[tuple[float, float]]:
    """Where the people boxed in ``det`` stand on the map [m], seen from the messenger's map pose (x [m], y [m],
    yaw [rad]); ranged by the lidar ``scan`` (taken at the same moment) where its beams hit them."""
    person = BODIES["person"]
    out = []
    for b in det.boxes:
        if b.label != "person":
            continue
        where = box_range_bearing(b, cam, person.height_m, person.near_surface_m, person.box_width_m)
        rng = where.range_m
        if scan is not None:
            rng = person_range(where.bearing_rad, rng, where.method, scan.angle_min_rad, scan.angle_increment_rad,
                               scan.ranges, person.near_surface_m)
        if math.isfinite(rng) and MIN_RANGE_M < rng < MAX_RANGE_M:
            out.append(sighting_on_map(pose, where.bearing_rad, rng))
    return out
