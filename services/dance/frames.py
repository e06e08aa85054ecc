"""Frames for the messenger: its map pose from odometry, and a map target as the package robot sees it.

A triangle tells a direction θ and a distance r *in the package robot's
frame*. After the approach the package robot stands straight ahead of the
messenger and (head-on) faces it, so the messenger can place a map target
in that frame from its own map pose (:func:`compose_pose`) and the range it
measured (:func:`target_in_package_frame`).
"""

from __future__ import annotations

import math

from services.dance.shapes import DanceParams
from shared import equations


def compose_pose(origin: tuple[float, float, float], local: tuple[float, float, float]) -> tuple[float, float, float]:
    """``origin ⊕ local``: a pose given in a frame whose map pose is ``origin`` (x, y, yaw), in the map.

    >>> [round(v, 6) for v in compose_pose((1.0, 2.0, math.pi / 2), (1.0, 0.0, 0.0))]
    [1.0, 3.0, 1.570796]
    """
    ox, oy, oyaw = origin
    x, y, yaw = local
    c, s = math.cos(oyaw), math.sin(oyaw)
    return ox + c * x - s * y, oy + s * x + c * y, float(equations.wrap_angle(oyaw + yaw))


def target_in_package_frame(target_x: float, target_y: float, messenger_pose: tuple[float, float, float],
                            package_range_m: float, params: DanceParams | None = None) -> tuple[float, float]:
    """(r [m], θ [rad]) of a map target from the package robot, in the package robot's frame.

    After the approach the package robot stands ``package_range_m`` straight
    ahead of the messenger and (head-on) faces it: its yaw is the
    messenger's + π + ``observer_yaw_offset_rad``.

    >>> r, th = target_in_package_frame(0.0, 3.0, (2.0, 0.0, math.pi), 2.0)   # package at the origin facing +x
    >>> round(r, 6), round(math.degrees(th), 6)
    (3.0, 90.0)
    """
    p = params or DanceParams()
    mx, my, myaw = messenger_pose
    px, py = mx + package_range_m * math.cos(myaw), my + package_range_m * math.sin(myaw)
    pyaw = myaw + math.pi + p.observer_yaw_offset_rad
    r = math.hypot(target_x - px, target_y - py)
    theta = float(equations.wrap_angle(math.atan2(target_y - py, target_x - px) - pyaw))
    return r, theta
