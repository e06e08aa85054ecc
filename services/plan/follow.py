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

from shared.box_ranging import BoxRange, box_range_bearing

from .dwa import RobotLimits

__all__ = ["ApproachParams", "BoxRange", "FollowParams", "approach_command", "box_range_bearing", "follow_command",
           "range_from_box", "target_range_m"]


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
    """The package robot's final approach to a goal point.

    (The messenger's approach to the package robot, before it draws, is
    :class:`services.dance.approach.GestureApproachParams`.)
    """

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
                     params: ApproachParams | None = None,
                     limits: RobotLimits | None = None) -> tuple[float, float, bool]:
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
