"""The messenger's approach to the package robot, ranged from its detection box (no depth camera).

Before it draws, the messenger turns to the package robot and drives to a
stand-off in front of it, head-on, so the package robot watches the
gesture from where it expects to. :func:`gesture_approach_command` is a
P-controller on the package robot's detection in the messenger's camera:
bearing from the box centre, range from the box (:func:`range_package_robot`:
its height, else the floor under it, with the robot's known height and
radius from :mod:`shared.bodies`). Turn toward it; drive to ``standoff_m``
once roughly facing it; :class:`Approach` is done when within tolerance for
``settle_s``. (The package robot's own approach to a goal point is another
thing: :func:`services.plan.follow.approach_command`.)

Examples
--------
>>> gesture_approach_command(0.0, 2.5)          # facing it at the stand-off: done
(0.0, 0.0, True)
>>> v, w, ok = gesture_approach_command(None, None)   # not seen: turn slowly to search
>>> (v, w > 0, ok)
(0.0, True, False)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from services.plan.scan_obstacles import beam_ends
from shared.bodies import BODIES
from shared.messages import CmdVel

_PACKAGE_ROBOT = BODIES["package_robot"]
# [m] a lidar's returns are trusted to say "nothing here" only this much short of its range_max
LIDAR_REACH_MARGIN_M = 0.15


@dataclass(frozen=True)
class GestureApproachParams:
    """The messenger's approach to the package robot, a P-controller on its box (units in the names).

    Parameters
    ----------
    standoff_m : float
        Distance to stop at, camera to package robot [m].
    target_height_m, target_radius_m : float
        Height and footprint radius of the package robot, for range from its box [m]
        (:data:`shared.bodies.BODIES`: the simulated model's).
    k_bearing, k_range : float
        P gains [1/s].
    max_linear_m_s, max_angular_rad_s : float
        Limits during the approach.
    facing_tol_rad : float
        Drive forward only while the bearing is below this [rad].
    bearing_tol_rad, range_tol_m : float
        Done when both errors are below these...
    settle_s : float
        ...for this long [s].
    search_rate_rad_s : float
        Turn rate while the package robot is not seen [rad/s].
    """

    standoff_m: float = 2.5  # [m]
    target_height_m: float = _PACKAGE_ROBOT.height_m  # [m] the simulated model's height
    # [m] box edges are its near surface, not its centre: add this (the simulated model's footprint radius)
    target_radius_m: float = _PACKAGE_ROBOT.near_surface_m
    # The builtin detector's boxes stop short of the package robot's thin mast top: they span this fraction
    # of its height (median over renders, measured by `python -m sim_bridge.checks.dance_ranging_bench`).
    box_height_scale: float = 0.90
    k_bearing: float = 1.5  # [1/s]
    k_range: float = 0.4  # [1/s]
    max_linear_m_s: float = 0.15  # [m/s]
    max_angular_rad_s: float = 0.6  # [rad/s]
    facing_tol_rad: float = math.radians(15.0)  # [rad]
    bearing_tol_rad: float = math.radians(1.5)  # [rad]
    range_tol_m: float = 0.08  # [m]
    settle_s: float = 1.0  # [s]
    search_rate_rad_s: float = 0.3  # [rad/s]
    # Already this near when first seen (e.g. the package robot is following it): only turn to face it,
    # do not back away (a following package robot would follow it forever).
    accept_min_m: float = 2.0  # [m] (nearer, the package robot sees too little of the gesture: it backs off)
    accept_max_m: float = 2.6  # [m]
    # [m] a box ranged this near may hide a robot nearer still: the detector never marks the box of a robot
    # nearer than ~2 m as cut by the image's edge, so its box keeps reading ~2 m (the table of
    # `python -m sim_bridge.checks.dance_ranging_bench --near`, on the testbed); the lidar's nearer returns at its
    # bearing are believed then (:func:`range_from_scan`'s ``near_box_m``)
    near_box_m: float = 2.35


def target_from_box(x1: float, y1: float, x2: float, y2: float, info, target_height_m: float,
                    max_range_m: float = 15.0) -> tuple[float, float | None]:
    """Bearing [rad, left positive] and range [m, from the robot centre] of a detected robot.

    The range comes from where the box's bottom edge meets the floor
    (:func:`shared.camera.floor_intersection`, with the camera's mounting from
    ``info``, a CameraInfo); if that ray misses the floor, from the box's
    angular height and the robot's known height (pinhole), if its top is not
    cut. If the bottom is cut by the image edge the range is None: the robot
    is too close to see its foot (a cut box would give a wrong range).

    >>> import numpy as np
    >>> from shared.camera import intrinsics_from_fov, project
    >>> info = intrinsics_from_fov(640, 480, 62.2, mount_height_m=0.22, tilt_down_rad=math.radians(-12))
    >>> u, v, _ = project(np.array([[2.5, 0.0, 0.0], [2.5, 0.0, 1.45]]), info)   # robot foot and top, 2.5 m ahead
    >>> b, r = target_from_box(300, float(v[1]), 340, float(v[0]), info, 1.45)
    >>> round(b, 3), round(r, 3)
    (0.0, 2.5)
    """
    from shared.camera import floor_intersection, pixel_ray

    u = 0.5 * (x1 + x2)
    ray = pixel_ray(u, 0.5 * (y1 + y2), info)
    bearing = math.atan2(ray[1], ray[0])
    if y2 >= info.height - 2:  # the foot is below the image: too close
        return bearing, None
    foot = floor_intersection(u, y2, info)
    if foot is not None and 0.0 < foot[0] < max_range_m:
        return bearing, float(math.hypot(foot[0], foot[1]))
    if y1 > 2 and y2 - y1 > 1:
        top, bottom = pixel_ray(u, y1, info), pixel_ray(u, y2, info)
        # angular height of the box -> range for a robot of known height (small-angle pinhole)
        ang = math.atan2(top[2], math.hypot(top[0], top[1])) - math.atan2(bottom[2], math.hypot(bottom[0], bottom[1]))
        if ang > 1e-4:
            return bearing, float(target_height_m / (2.0 * math.tan(ang / 2.0)))
    return bearing, None


def range_package_robot(x1: float, y1: float, x2: float, y2: float, info, params: GestureApproachParams | None = None
                        ) -> tuple[float, float | None]:
    """Bearing [rad, left positive] and centre-to-centre range [m] of the package robot from its box.

    The box's height (:func:`shared.box_ranging.box_range_bearing`, with the height the detector's boxes
    really span and the robot's radius) when neither its top nor its bottom is cut by the image edge;
    otherwise :func:`target_from_box` (the floor under the box). From the messenger's camera 0.22 m up the
    floor ray is about three times as sensitive to box error (``python -m sim_bridge.checks.dance_ranging_bench``).

    >>> import numpy as np
    >>> from shared.camera import intrinsics_from_fov, project
    >>> info = intrinsics_from_fov(640, 480, 62.2, mount_height_m=0.22, tilt_down_rad=math.radians(-12))
    >>> p = GestureApproachParams(box_height_scale=1.0, target_radius_m=0.0)
    >>> u, v, _ = project(np.array([[2.5, 0.0, 0.0], [2.5, 0.0, 1.45]]), info)
    >>> b, r = range_package_robot(300, float(v[1]), 340, float(v[0]), info, p)
    >>> round(b, 3), round(r, 3)
    (0.0, 2.5)
    """
    from shared.box_ranging import box_range_bearing
    from shared.messages import Box

    p = params or GestureApproachParams()
    where = box_range_bearing(Box(label="package_robot", x1=x1, y1=y1, x2=x2, y2=y2), info,
                              p.target_height_m * p.box_height_scale, near_surface_m=p.target_radius_m)
    if where.method == "height" and math.isfinite(where.range_m):
        return where.bearing_rad, where.range_m
    bearing, rng = target_from_box(x1, y1, x2, y2, info, p.target_height_m)
    return bearing, (None if rng is None else rng + p.target_radius_m)


def gesture_approach_command(bearing_rad: float | None, range_m: float | None,
                             params: GestureApproachParams | None = None) -> tuple[float, float, bool]:
    """One step of the approach: (linear [m/s], angular [rad/s], within tolerance now).

    ``bearing_rad`` None: the target is not seen, turn slowly to search.
    ``range_m`` None: seen but too close to range (it fills the view): back
    off slowly while turning toward it.

    >>> gesture_approach_command(0.2, 4.0)[1] > 0, gesture_approach_command(0.0, None)[0] < 0
    (True, True)
    """
    p = params or GestureApproachParams()
    if bearing_rad is None or not math.isfinite(bearing_rad):
        return 0.0, p.search_rate_rad_s, False
    if range_m is None or not math.isfinite(range_m):
        w = max(-p.max_angular_rad_s, min(p.max_angular_rad_s, p.k_bearing * bearing_rad))
        return -min(0.05, p.max_linear_m_s), w, False
    w = max(-p.max_angular_rad_s, min(p.max_angular_rad_s, p.k_bearing * bearing_rad))
    err = range_m - p.standoff_m
    v = max(-p.max_linear_m_s, min(p.max_linear_m_s, p.k_range * err))
    if abs(bearing_rad) > p.facing_tol_rad:
        v = 0.0
    ok = abs(bearing_rad) < p.bearing_tol_rad and abs(err) < p.range_tol_m
    return (0.0 if ok else v), (0.0 if ok else w), ok


@dataclass
class Approach:
    """Stateful wrapper of :func:`gesture_approach_command`: done after ``settle_s`` within tolerance."""

    params: GestureApproachParams = field(default_factory=GestureApproachParams)
    _ok_since: float | None = None
    _target_m: float | None = None  # [m] the range to settle at, chosen when first ranged
    done: bool = False

    def step(self, bearing_rad: float | None, range_m: float | None, t: float) -> CmdVel:
        if self.done:
            return CmdVel(stamp=max(0.0, t))
        if self._target_m is None and range_m is not None and math.isfinite(range_m):
            p = self.params
            self._target_m = range_m if p.accept_min_m <= range_m <= p.accept_max_m else p.standoff_m
        params = self.params if self._target_m is None else replace(self.params, standoff_m=self._target_m)
        v, w, ok = gesture_approach_command(bearing_rad, range_m, params)
        if ok:
            self._ok_since = t if self._ok_since is None else self._ok_since
            if t - self._ok_since >= self.params.settle_s:
                self.done = True
        else:
            self._ok_since = None
        return CmdVel(linear=v, angular=w, stamp=max(0.0, t))


@dataclass(frozen=True)
class FacePersonParams:
    """An idle messenger turns to a person it detects, so that her arms are in view when she commands it."""

    # [rad] she is read near the image's middle; the pose read is poor beyond ~20 deg of its 31 deg half-view
    tolerance_rad: float = math.radians(8.0)
    k_bearing: float = 1.2  # [1/s]
    max_angular_rad_s: float = 0.4  # [rad/s] slow: she may be gesturing already
    min_box_height_px: float = 60.0  # [px] a person this small in the image is too far to be read anyway
    # A person whose box reaches the image's top edge has her face cut off, and MediaPipe finds nobody
    # without a face (docs/pose/envelope.json). Facing her, it backs off slowly until her head is in view,
    # while its lidar shows nothing near behind it, at most ``max_backoff_m`` for one person.
    head_margin_px: float = 2.0  # [px] a box top this near the image's top edge is cut
    backoff_m_s: float = 0.06  # [m/s]
    rear_clear_m: float = 0.6  # [m] from its centre: the nearest return within 60 deg of straight back
    max_backoff_m: float = 1.0  # [m]


def face_person_command(bearing_rad: float | None, params: FacePersonParams | None = None) -> float:
    """Turn rate [rad/s] towards a detected person at ``bearing_rad`` (left positive); 0 within tolerance.

    >>> face_person_command(math.radians(25)) > 0, face_person_command(math.radians(-3)), face_person_command(None)
    (True, 0.0, 0.0)
    """
    p = params or FacePersonParams()
    if bearing_rad is None or not math.isfinite(bearing_rad) or abs(bearing_rad) <= p.tolerance_rad:
        return 0.0
    return max(-p.max_angular_rad_s, min(p.max_angular_rad_s, p.k_bearing * bearing_rad))


def back_off_command(box_top_px: float, rear_range_m: float, backed_m: float,
                     params: FacePersonParams | None = None) -> float:
    """Speed [m/s] (negative: backwards) for a messenger facing a person whose box top is at ``box_top_px``.

    >>> back_off_command(0.0, 2.0, 0.0), back_off_command(35.0, 2.0, 0.0), back_off_command(0.0, 0.3, 0.0)
    (-0.06, 0.0, 0.0)
    """
    p = params or FacePersonParams()
    if box_top_px > p.head_margin_px or not rear_range_m > p.rear_clear_m or backed_m >= p.max_backoff_m:
        return 0.0
    return -p.backoff_m_s


def rear_range_m(angle_min_rad: float, increment_rad: float, ranges,
                 half_width_rad: float = math.radians(60.0)) -> float:
    """[m] the nearest valid return within ``half_width_rad`` of straight back (inf: none).

    >>> rear_range_m(-math.pi, math.pi / 2, [0.5, 2.0, 3.0, 2.0])  # beams at -180, -90, 0, 90 deg
    0.5
    """
    idx = beams_near(math.pi, half_width_rad, angle_min_rad, increment_rad, len(ranges))
    valid = [float(ranges[i]) for i in idx if math.isfinite(ranges[i]) and ranges[i] > 0.0]
    return min(valid, default=math.inf)


def beams_near(bearing_rad: float, half_width_rad: float, angle_min_rad: float, increment_rad: float,
               n: int) -> list[int]:
    """Indices of a scan's ``n`` beams within ``half_width_rad`` of ``bearing_rad`` (wrapping round a full circle).

    >>> import math
    >>> beams_near(0.0, math.radians(2.5), -math.pi, 2 * math.pi / 360, 360)
    [178, 179, 180, 181, 182]
    >>> beams_near(math.pi, math.radians(1.5), -math.pi, 2 * math.pi / 360, 360)   # behind: both ends of the scan
    [359, 0, 1]
    """
    lo = math.ceil((bearing_rad - half_width_rad - angle_min_rad) / increment_rad)
    hi = math.floor((bearing_rad + half_width_rad - angle_min_rad) / increment_rad)
    wraps = increment_rad * n >= 2 * math.pi - 1e-6
    return [j for j in ((i % n if wraps else i) for i in range(lo, hi + 1)) if 0 <= j < n]


def ends_on_map(ranges: np.ndarray, angles: np.ndarray, pose: tuple[float, float, float], clearance_at,
                clear_m: float) -> np.ndarray:
    """Whether each beam (range [m], angle [rad] from the heading) ends within ``clear_m`` of the map's walls."""
    return (np.asarray(clearance_at(*beam_ends(pose, ranges, angles))) < clear_m) & (ranges > 0)


def range_from_scan(bearing_rad: float, box_range_m: float | None, angle_min_rad: float, increment_rad: float,
                    ranges, near_surface_m: float = _PACKAGE_ROBOT.near_surface_m, half_width_rad: float = 0.035,
                    gate_m: float = 0.8, min_beams: int = 2, near_box_m: float = 0.0) -> float | None:
    """Centre range [m] of the robot seen at ``bearing_rad``, from the lidar beams that hit it; None if none do.

    The beams within ``half_width_rad`` of the box's bearing that returned, and (when the box gave a range)
    within ``gate_m`` of it, are the robot's near face; their median plus ``near_surface_m`` is its centre.
    A box that ranged ``near_box_m`` or nearer may stand for a robot nearer still (a detector's box does not
    say that the image's edge cuts it): then returns nearer than the box by any amount count too.
    A lidar ranges to about a centimetre where the box's height gives ten (``sim_bridge.checks``), so this
    replaces the box's range whenever the robot stands within the lidar's reach.

    >>> import math
    >>> ranges = [0.0] * 360
    >>> for i in range(176, 185): ranges[i] = 2.33     # its face, 2.33 m ahead, 4 deg either side
    >>> r = range_from_scan(0.0, 2.6, -math.pi, 2 * math.pi / 360, ranges)
    >>> round(r, 3)
    2.507
    >>> range_from_scan(0.5, 2.6, -math.pi, 2 * math.pi / 360, ranges) is None    # nothing at that bearing
    True
    >>> for i in range(176, 185): ranges[i] = 0.6      # 0.9 m away, where the box keeps reading 2 m
    >>> range_from_scan(0.0, 2.0, -math.pi, 2 * math.pi / 360, ranges) is None
    True
    >>> round(range_from_scan(0.0, 2.0, -math.pi, 2 * math.pi / 360, ranges, near_box_m=2.35), 3)
    0.777
    """
    n = len(ranges)
    if n == 0 or not math.isfinite(bearing_rad):
        return None
    hits = []
    for j in beams_near(bearing_rad, half_width_rad, angle_min_rad, increment_rad, n):
        r = ranges[j]
        if r > 0 and (box_range_m is None or abs(r + near_surface_m - box_range_m) <= gate_m
                      or box_range_m <= near_box_m and r + near_surface_m < box_range_m):
            hits.append(r)
    if len(hits) < min_beams:
        return None
    hits.sort()
    return float(hits[len(hits) // 2] if len(hits) % 2 else 0.5 * (hits[len(hits) // 2 - 1] + hits[len(hits) // 2])) \
        + near_surface_m



def scan_sees_through(bearing_rad: float, box_range_m: float, angle_min_rad: float, increment_rad: float, ranges,
                      range_max_m: float, near_surface_m: float = _PACKAGE_ROBOT.near_surface_m,
                      half_width_rad: float = 0.035, gate_m: float = 0.8, margin_m: float = LIDAR_REACH_MARGIN_M,
                      min_beams: int = 3) -> bool:
    """Whether the lidar shows nothing where a box says a robot stands: a false detection.

    The robot's near face would be ``box_range_m - near_surface_m`` away, within the lidar's reach (less
    ``margin_m``); the beams within ``half_width_rad`` of its bearing all return from ``gate_m`` beyond that face
    or not at all (nothing within ``range_max_m``), and there are at least ``min_beams`` of them. A real robot
    there would stop them. Too far to tell, or too few beams: False (the box is not contradicted).

    >>> import math
    >>> ranges = [0.0] * 360
    >>> for i in range(176, 185): ranges[i] = 3.4     # a wall 3.4 m ahead
    >>> scan_sees_through(0.0, 2.5, -math.pi, 2 * math.pi / 360, ranges, 3.5)   # a box says 2.5 m: nothing there
    True
    >>> for i in range(176, 185): ranges[i] = 2.33    # its face, 2.33 m ahead
    >>> scan_sees_through(0.0, 2.5, -math.pi, 2 * math.pi / 360, ranges, 3.5)
    False
    >>> scan_sees_through(0.0, 6.0, -math.pi, 2 * math.pi / 360, [0.0] * 360, 3.5)  # beyond the lidar: no say
    False
    """
    face_m = box_range_m - near_surface_m
    n = len(ranges)
    if n == 0 or not (math.isfinite(bearing_rad) and math.isfinite(face_m)) or face_m > range_max_m - margin_m:
        return False
    # (a negative range: masked, it says nothing either way)
    beams = [ranges[j] for j in beams_near(bearing_rad, half_width_rad, angle_min_rad, increment_rad, n)
             if ranges[j] >= 0]
    return len(beams) >= min_beams and all(r <= 0 or r > face_m + gate_m for r in beams)


def mask_mapped_returns(ranges, angle_min_rad: float, increment_rad: float, pose: tuple[float, float, float],
                        clearance_at, bearing_rad: float, half_width_rad: float = 0.1,
                        clear_m: float = 0.12) -> list[float]:
    """The scan with the returns near ``bearing_rad`` that hit the map masked (range -1).

    A beam that ends within ``clear_m`` of a mapped wall or pole hit that, not the robot a box shows there: a pole
    in front of the package robot would otherwise be taken for its face. ``pose`` is the robot's map pose (x [m],
    y [m], yaw [rad]); ``clearance_at(x, y)`` the map's distance to the nearest obstacle [m] (vectorised, as
    :meth:`services.plan.costmap.Costmap.clearance_at`).

    >>> import math
    >>> ranges = [0.0] * 360
    >>> for i in range(176, 185): ranges[i] = 2.0     # something 2 m ahead
    >>> pole_at_2m = lambda x, y: np.hypot(np.asarray(x) - 2.0, np.asarray(y))
    >>> out = mask_mapped_returns(ranges, -math.pi, 2 * math.pi / 360, (0.0, 0.0, 0.0), pole_at_2m, 0.0)
    >>> out[180], out[170]                             # the pole's return is masked; no return stays no return
    (-1.0, 0.0)
    """
    out = [float(r) for r in ranges]
    n = len(out)
    if n == 0 or not math.isfinite(bearing_rad):
        return out
    idx = [j for j in beams_near(bearing_rad, half_width_rad, angle_min_rad, increment_rad, n) if out[j] > 0]
    if not idx:
        return out
    mapped = ends_on_map(np.array([out[j] for j in idx]), angle_min_rad + increment_rad * np.array(idx, dtype=float),
                         pose, clearance_at, clear_m)
    for j, hit in zip(idx, mapped, strict=True):
        if hit:
            out[j] = -1.0
    return out


@dataclass(frozen=True)
class FaceOpenParams:
    """An idle messenger that faces a wall turns to open floor, where a person can stand to command it."""

    after_s: float = 5.0  # [s] idle this long (and no person in view) first
    ahead_half_rad: float = math.radians(10.0)  # [rad] the sector ahead that must be open
    open_m: float = 3.4  # [m] open this far (a person stands 2.7-3.5 m in front of it to be read)
    # [m] and nothing at all this near within ``near_half_rad``: a robot parked beside it hides her spots (the
    # package robot it drew for stands 2.5 m away)
    near_m: float = 1.2
    near_half_rad: float = math.radians(35.0)  # [rad] her spots lie up to 26 deg off its heading
    rate_rad_s: float = 0.4  # [rad/s]


def face_open_command(angle_min_rad: float, increment_rad: float, ranges, params: FaceOpenParams | None = None,
                      blocking=None) -> float:
    """Turn rate [rad/s] towards the open sector nearest straight ahead; 0 when ahead is open (or none is).

    A beam is open when it returned nothing (beyond the lidar's reach) or farther than ``open_m``, or when
    ``blocking`` (one bool per beam, optional) says its return is not a wall (a robot or a person stands
    there: they move, and the package robot it faces is what it waits for); a sector is open when every beam
    within ``ahead_half_rad`` of its middle is, and no beam within ``near_half_rad`` returned nearer than
    ``near_m`` (whatever it hit).

    >>> import math
    >>> ranges = [1.5] * 360                          # walls all round, 1.5 m away...
    >>> for i in range(260, 300): ranges[i] = 0.0      # ...but open floor 80-120 deg to the left
    >>> face_open_command(-math.pi, 2 * math.pi / 360, ranges) > 0
    True
    >>> face_open_command(-math.pi, 2 * math.pi / 360, [0.0] * 360)    # open ahead: stay
    0.0
    >>> beside = [0.0] * 360
    >>> for i in range(200, 210): beside[i] = 0.5      # a robot 0.5 m away, 20-30 deg to the left
    >>> face_open_command(-math.pi, 2 * math.pi / 360, beside, blocking=[False] * 360) < 0    # turn right
    True
    """
    p = params or FaceOpenParams()
    n = len(ranges)
    if n == 0 or increment_rad <= 0:
        return 0.0
    open_beam = [r <= 0 or r >= p.open_m or (blocking is not None and not blocking[i]) for i, r in enumerate(ranges)]
    near_beam = [0 < r < p.near_m for r in ranges]
    half = max(1, int(round(p.ahead_half_rad / increment_rad)))
    near_half = max(1, int(round(p.near_half_rad / increment_rad)))
    wraps = increment_rad * n >= 2 * math.pi - 1e-6

    def sector_open(i: int) -> bool:
        idx = [(j % n) if wraps else j for j in range(i - half, i + half + 1)]
        near = [(j % n) if wraps else j for j in range(i - near_half, i + near_half + 1)]
        return (all(0 <= j < n and open_beam[j] for j in idx)
                and not any(0 <= j < n and near_beam[j] for j in near))

    bearings = [math.remainder(angle_min_rad + i * increment_rad, 2 * math.pi) for i in range(n)]
    ahead = min(range(n), key=lambda i: abs(bearings[i]))
    if sector_open(ahead):
        return 0.0
    candidates = [i for i in range(n) if sector_open(i)]
    if not candidates:
        return 0.0
    target = min(candidates, key=lambda i: abs(bearings[i]))
    return math.copysign(p.rate_rad_s, bearings[target])


def only_map_at(bearings_rad: tuple[float, float], box_range_m: float, angle_min_rad: float, increment_rad: float,
                ranges, masked, gate_m: float = 0.8, min_fraction: float = 0.8, min_beams: int = 2,
                reach_m: float = 0.0) -> bool:
    """Whether the lidar shows only the map across a box that says a robot stands there: a wall read as one.

    ``bearings_rad`` is the box's (left, right) edge bearings [rad]; ``ranges`` the scan, ``masked`` the same with
    the returns that end on the map set to -1 (:func:`mask_mapped_returns`). True when, of the beams across the
    box, at least ``min_fraction`` (and ``min_beams``) ended on the map no farther than the box's range plus
    ``gate_m``, and none hit anything else: a robot there, in front of that wall, would have returned first. A
    pole in front of the package robot covers only part of its box.

    Where the box puts the robot within the lidar's ``reach_m`` (its range less a margin; 0: not used), a beam
    across the box that returned nothing, or from beyond the box's range plus ``gate_m``, passed where the robot
    would stand: it says "nothing here" as surely as a wall. Then the box is false when every beam across it
    either ended on the map or passed through (shelving with gaps between its posts, read as a robot: depot
    development seed 511). Beyond the lidar's reach a beam that returned nothing says nothing.

    >>> import math
    >>> ranges = [0.0] * 360
    >>> for i in range(170, 191): ranges[i] = 2.6                   # a mapped wall 2.6 m ahead, 10 deg either side
    >>> masked = [-1.0 if r > 0 else r for r in ranges]
    >>> box = (math.radians(4), math.radians(-4))
    >>> only_map_at(box, 2.4, -math.pi, 2 * math.pi / 360, ranges, masked)
    True
    >>> masked[180] = 2.2                                            # something not on the map in front of it
    >>> only_map_at(box, 2.4, -math.pi, 2 * math.pi / 360, ranges, masked)
    False
    >>> ranges = [0.0] * 360                                         # open shelving: posts, and gaps between
    >>> for i in (176, 177, 182, 183): ranges[i] = 2.6
    >>> masked = [-1.0 if r > 0 else r for r in ranges]
    >>> only_map_at(box, 2.4, -math.pi, 2 * math.pi / 360, ranges, masked)              # no reach: the gaps say nothing
    False
    >>> only_map_at(box, 2.4, -math.pi, 2 * math.pi / 360, ranges, masked, reach_m=3.35)
    True
    >>> only_map_at(box, 5.0, -math.pi, 2 * math.pi / 360, ranges, masked, reach_m=3.35)   # beyond its reach
    False
    """
    n = len(ranges)
    lo, hi = sorted(bearings_rad)
    if n == 0 or len(masked) != n or not all(math.isfinite(v) for v in (lo, hi, box_range_m)):
        return False
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    idx = beams_near(centre, max(half, 0.5 * increment_rad), angle_min_rad, increment_rad, n)
    if len(idx) < min_beams or any(masked[j] > 0 for j in idx):
        return False
    walls = [j for j in idx if ranges[j] > 0 and masked[j] < 0 and ranges[j] <= box_range_m + gate_m]
    if len(walls) >= max(min_beams, min_fraction * len(idx)):
        return True
    # (masked[j] <= 0 for every beam here: each ended on the map, or returned nothing)
    return box_range_m - _PACKAGE_ROBOT.near_surface_m <= reach_m and len(walls) >= min_beams


def mapped_returns(ranges, angle_min_rad: float, increment_rad: float, pose: tuple[float, float, float],
                   clearance_at, clear_m: float = 0.12) -> list[bool]:
    """For each beam: whether its return ends within ``clear_m`` of the map's walls (False: no return, or
    something not on the map). ``pose`` is the robot's map pose; ``clearance_at`` as in :func:`mask_mapped_returns`.

    >>> import math
    >>> wall_x2 = lambda x, y: np.abs(np.asarray(x) - 2.0)      # a wall along x = 2 m
    >>> mapped_returns([2.0, 1.0, 0.0], -0.1, 0.1, (0.0, 0.0, 0.0), wall_x2)
    [True, False, False]
    """
    r = np.asarray(ranges, dtype=float)
    return [bool(v) for v in ends_on_map(r, angle_min_rad + increment_rad * np.arange(r.size), pose, clearance_at,
                                         clear_m)]
