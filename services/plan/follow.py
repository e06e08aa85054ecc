"""P-controllers: the final approach to a goal, and following a target at a set distance.

As in the paper (§3), "a proportional controller is used on the robot to
gradually approach the target location or follow a person or robot", and
"the distance for following is calculated based on the size of the bounding
box". Here the distance comes from depth when there is a depth reading and
from the box's height in pixels otherwise (pinhole model,
:func:`range_from_box`).

Both controllers turn a distance error into forward speed and a bearing
error into turn rate, slow down while the bearing error is large, and clamp
to the robot's limits. Following can add a feed-forward of the target's own
speed along the line of sight, which removes the steady lag a pure P law
has behind a moving target, and can back off slowly from a target that came
too close (``FollowParams.max_reverse_m_s``): a person who steps towards the
robot, or stops sooner than it could, is given room again.

Examples
--------
>>> round(range_from_box(box_height_px=240.0, target_height_m=0.5, fy_px=480.0), 3)
1.0
>>> v, w = follow_command(range_m=1.5, bearing_rad=0.0, params=FollowParams(set_distance_m=1.0))
>>> round(v, 3), w
(0.6, 0.0)
>>> follow_command(range_m=1.0, bearing_rad=0.0)
(0.0, 0.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from shared.camera import camera_origin, floor_intersection, optical_axes, pixel_ray
from shared.messages import Box, CameraInfo

from .dwa import RobotLimits


@dataclass(frozen=True)
class FollowParams:
    """Following a target at a set distance."""

    set_distance_m: float = 1.0  # [m] centre-to-centre distance to hold
    k_linear: float = 1.2  # [1/s] forward speed per metre of distance error
    k_angular: float = 2.0  # [1/s] turn rate per radian of bearing error
    deadband_m: float = 0.02  # [m] distance errors smaller than this give no forward speed
    slow_bearing_rad: float = 1.0  # [rad] forward speed falls to 0 as the bearing error reaches this
    feedforward: bool = True  # add the target's line-of-sight speed (when it is known)
    # [m/s] back off at most this fast from a target nearer than the set distance (0: hold still instead).
    # Slow, because the camera faces forward: only the static map is checked behind the robot.
    max_reverse_m_s: float = 0.0


@dataclass(frozen=True)
class ApproachParams:
    """The final approach to a goal point."""

    k_linear: float = 0.8  # [1/s]
    k_angular: float = 2.0  # [1/s]
    tolerance_m: float = 0.1  # [m] closer than this counts as arrived
    max_speed_m_s: float = 0.3  # [m/s] approach is gentle
    slow_bearing_rad: float = 0.8  # [rad] turn on the spot beyond this heading error


def range_from_box(box_height_px: float, target_height_m: float, fy_px: float) -> float:
    """Distance [m] to a target of known height from its box height (pinhole: Z = f_y * H / h).

    Returns NaN for a box of no height or non-finite inputs.
    """
    if not all(math.isfinite(v) for v in (box_height_px, target_height_m, fy_px)) or box_height_px <= 0:
        return math.nan
    return fy_px * target_height_m / box_height_px


def target_range_m(depth_m: float | None, box_height_px: float, target_height_m: float, fy_px: float) -> float:
    """The range to use: the depth reading if there is a valid one [m], else the box-size estimate."""
    if depth_m is not None and math.isfinite(depth_m) and depth_m > 0:
        return float(depth_m)
    return range_from_box(box_height_px, target_height_m, fy_px)


@dataclass(frozen=True)
class BoxRange:
    """A target's position from one detection box alone (no depth)."""

    range_m: float  # [m] from the robot's centre, on the ground plane; NaN if unknown
    bearing_rad: float  # [rad] counter-clockwise from straight ahead
    method: str  # "height" (box size), "floor" (box bottom on the floor) or "none"


def _vertical_line_u(u_mid: float, v_mid: float, v_row: float, info: CameraInfo) -> float:
    """Image column [px] at row ``v_row`` of the vertical world line seen at (u_mid, v_mid).

    A camera pitched down sees vertical lines converge to the nadir's
    vanishing point, so a target's feet are nearer the centre column than
    its box centre is. With no tilt vertical lines stay vertical.
    """
    axes = optical_axes(info.tilt_down_rad)
    d = axes @ np.array([0.0, 0.0, -1.0])  # world "down" in the optical frame
    if abs(d[2]) < 1e-9:
        return u_mid
    vp_u = info.fx * d[0] / d[2] + info.cx
    vp_v = info.fy * d[1] / d[2] + info.cy
    if abs(vp_v - v_mid) < 1e-9:
        return u_mid
    return u_mid + (vp_u - u_mid) * (v_row - v_mid) / (vp_v - v_mid)


def box_range_bearing(box: Box, info: CameraInfo, target_height_m: float, near_surface_m: float = 0.0,
                      target_width_m: float = math.nan, border_px: float = 2.0) -> BoxRange:
    """Where a detected target is, from its box alone (no depth), with the full camera model.

    The camera looks slightly down, so which box edge to trust depends on the target:

    * **height** (box size, the paper's method): for a target taller than
      the camera (a person) whose box is cut by neither image edge, the rays
      through the box's top and bottom edges span a vertical target
      ``target_height_m`` tall standing on the floor. With t = tan(elevation)
      of each ray, the horizontal distance from the camera is
      D = H / (t_top - t_bottom), exact for a vertical target whatever the
      camera's tilt (the pinhole Z = f_y H / h of :func:`range_from_box` is
      its untilted special case). A target lower than the camera shows its
      top face, which inflates its box, so it is not ranged by size:
    * **floor**: the ray through the box's bottom edge meets the floor where
      the target stands (its near face);
    * **top**: the bottom is cut (a low robot close by): the top edge's ray
      meets the plane at the target's height;
    * **width**: both cut (a person close by): pinhole Z = f_x W / w from the
      box width and ``target_width_m`` (rough: it depends on the target's
      orientation);
    * **none**: nothing usable (NaN range).

    The bottom edge (and the top edge of a target taller than the camera)
    is the target's near surface, so ``near_surface_m`` [m] (its radius) is
    added along the ray to reach the centre; the top edge of a lower target
    is taken as its centre. Range and bearing are from the robot's centre,
    on the ground plane.
    """
    u = 0.5 * (box.x1 + box.x2)
    v = 0.5 * (box.y1 + box.y2)
    centre_ray = pixel_ray(u, v, info)
    bearing = math.atan2(centre_ray[1], centre_ray[0])
    if not (math.isfinite(target_height_m) and target_height_m > 0 and box.y2 > box.y1):
        return BoxRange(math.nan, bearing, "none")
    cut_top = box.y1 <= border_px
    cut_bottom = box.y2 >= info.height - 1 - border_px
    origin = camera_origin(info)
    point = None
    method = "none"
    if target_height_m > origin[2] and not cut_top and not cut_bottom:
        top, bottom = pixel_ray(u, box.y1, info), pixel_ray(u, box.y2, info)
        t_top = top[2] / math.hypot(top[0], top[1])
        t_bottom = bottom[2] / math.hypot(bottom[0], bottom[1])
        if t_top - t_bottom > 1e-9:
            dist = target_height_m / (t_top - t_bottom)
            horiz = math.hypot(centre_ray[0], centre_ray[1])
            point = origin + dist * np.array([centre_ray[0] / horiz, centre_ray[1] / horiz, 0.0])
            method = "height"
    taller = target_height_m > origin[2]
    sign = 1.0  # 1: the edge is the near surface (add the radius); 0: the edge is over the centre
    if point is None and not cut_bottom:
        point, method = floor_intersection(_vertical_line_u(u, v, box.y2, info), box.y2, info), "floor"
    if point is None and not cut_top:
        point = floor_intersection(_vertical_line_u(u, v, box.y1, info), box.y1, info, height_m=target_height_m)
        method = "top"
        # A taller target's top edge is its near surface; a lower one's is the highest thing on it seen from
        # above (the far edge of a flat top, a mast near the centre): take its centre, off by at most a radius.
        sign = 1.0 if taller else 0.0
    cut_side = box.x1 <= border_px or box.x2 >= info.width - 1 - border_px
    if point is None and math.isfinite(target_width_m) and target_width_m > 0 and box.x2 > box.x1 and not cut_side:
        z = info.fx * target_width_m / (box.x2 - box.x1)  # optical depth ~ horizontal distance for a small tilt
        point = origin + z * np.array([math.cos(bearing), math.sin(bearing), 0.0])
        method = "width"
    if point is None:
        return BoxRange(math.nan, bearing, "none")
    ray_xy = np.array([point[0] - origin[0], point[1] - origin[1]])
    norm = float(np.hypot(*ray_xy))
    if norm > 1e-9 and near_surface_m > 0:
        point = point[:2] + sign * ray_xy / norm * near_surface_m
    return BoxRange(math.hypot(point[0], point[1]), math.atan2(point[1], point[0]), method)


def _clamp(value: float, lo: float, hi: float) -> float:
    return max(lo, min(hi, value))


def _speed_scale(bearing_rad: float, slow_bearing_rad: float) -> float:
    """1 when facing the target, falling linearly to 0 at ``slow_bearing_rad``."""
    return max(0.0, 1.0 - abs(bearing_rad) / slow_bearing_rad)


def follow_command(range_m: float, bearing_rad: float, params: FollowParams | None = None,
                   limits: RobotLimits | None = None, target_speed_m_s: float = 0.0) -> tuple[float, float]:
    """(v [m/s], w [rad/s]) to hold ``params.set_distance_m`` from a target.

    Parameters
    ----------
    range_m : float
        Distance to the target [m] (depth, or :func:`range_from_box`).
    bearing_rad : float
        Direction of the target, counter-clockwise from straight ahead [rad].
    target_speed_m_s : float
        The target's ground speed along the line of sight, away from us [m/s]
        (feed-forward; 0 when unknown).

    Returns (0, 0) for non-finite inputs: never act on bad data. Nearer
    than the set distance it stands still, or backs off at up to
    ``params.max_reverse_m_s`` when that is set.

    >>> follow_command(2.0, 0.0, FollowParams(set_distance_m=3.0, max_reverse_m_s=0.2))
    (-0.2, 0.0)
    """
    params = params or FollowParams()
    limits = limits or RobotLimits()
    if not (math.isfinite(range_m) and math.isfinite(bearing_rad) and range_m >= 0):
        return 0.0, 0.0
    bearing = math.remainder(bearing_rad, 2 * math.pi)
    error = range_m - params.set_distance_m
    if abs(error) < params.deadband_m:
        error = 0.0
    ff = target_speed_m_s if (params.feedforward and math.isfinite(target_speed_m_s)) else 0.0
    v = (ff + params.k_linear * error) * _speed_scale(bearing, params.slow_bearing_rad)
    w = params.k_angular * bearing
    v_min = min(limits.min_linear_m_s, -max(0.0, params.max_reverse_m_s))
    return (_clamp(v, v_min, limits.max_linear_m_s),
            _clamp(w, -limits.max_angular_rad_s, limits.max_angular_rad_s))


def approach_command(x: float, y: float, yaw: float, goal_x: float, goal_y: float,
                     params: ApproachParams | None = None, limits: RobotLimits | None = None) -> tuple[float, float, bool]:
    """(v [m/s], w [rad/s], arrived) for the final approach from pose (x, y, yaw) to a goal point [m].

    The robot turns towards the goal and drives at a speed proportional to
    the remaining distance; ``arrived`` is True (and the command zero) within
    ``params.tolerance_m``.
    """
    params = params or ApproachParams()
    limits = limits or RobotLimits()
    if not all(math.isfinite(v) for v in (x, y, yaw, goal_x, goal_y)):
        return 0.0, 0.0, False
    dx, dy = goal_x - x, goal_y - y
    dist = math.hypot(dx, dy)
    if dist < params.tolerance_m:
        return 0.0, 0.0, True
    bearing = math.remainder(math.atan2(dy, dx) - yaw, 2 * math.pi)
    v = params.k_linear * dist * _speed_scale(bearing, params.slow_bearing_rad)
    w = params.k_angular * bearing
    v_max = min(params.max_speed_m_s, limits.max_linear_m_s)
    return _clamp(v, 0.0, v_max), _clamp(w, -limits.max_angular_rad_s, limits.max_angular_rad_s), False
