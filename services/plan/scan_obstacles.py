"""What the robot's own lidar shows that the map does not: obstacles for DWA that no camera track has to report.

The package robot's tracks come from its camera; a robot or person it does not track (out of view, too near
to range, its track just dropped) is still in its lidar. Nav2 puts the scan into its local costmap; here the
returns that end off the map's walls become small discs for the DWA check (:func:`unmapped_returns`).

Examples
--------
>>> import math
>>> wall_x3 = lambda x, y: np.abs(np.asarray(x, dtype=float) - 3.0)   # the map: a wall along x = 3 m
>>> ranges = [0.0] * 360
>>> ranges[180] = 3.0                                                 # the wall, straight ahead
>>> ranges[190] = 1.0                                                 # something 1 m away, 10 deg to the left
>>> pts = unmapped_returns(-math.pi, 2 * math.pi / 360, ranges, (0.0, 0.0, 0.0), wall_x3)
>>> [[round(float(v), 2) for v in p] for p in pts]
[[0.98, 0.17]]
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ScanObstacleParams:
    """Which lidar returns become obstacles (units in the names)."""

    max_range_m: float = 2.5  # [m] farther returns are left to the planner's next look
    clear_m: float = 0.15  # [m] a return this near a mapped wall is that wall (the costmap has it already)
    # [m] each return's disc (the robot's own radius is added by the check): what the returns do not show of the
    # body behind them, a box-shaped messenger's corners sweeping 0.04 m beyond its sides as it turns, and what
    # a body at 0.3 m/s covers in the scan's 0.2 s period (0.06 m). At 0.05 m the package robot touched the
    # messenger passing it on development seed 331 of the testbed
    radius_m: float = 0.10
    max_points: int = 48  # nearest first: DWA checks every sample against every disc
    max_age_s: float = 0.5  # [s] an older scan is not used
    # [s] a return that has left the scan's view (beside the robot, or nearer than the scan's minimum range) is
    # remembered this long: a camera's scan is blind there, and the robot it saw come up beside it is still
    # there (Nav2's obstacle layer keeps marks until a later scan clears them, for the same reason)
    memory_s: float = 8.0
    memory_cell_m: float = 0.05  # [m] remembered returns closer than this to a newer one are the same
    target_clear_m: float = 0.6  # [m] while following, returns this near where it sees the target are the target


def beam_ends(pose: tuple[float, float, float], ranges: np.ndarray, angles_rad: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray]:
    """Map points (x [m], y [m]) where beams of ``ranges`` [m] at ``angles_rad`` from the heading end, seen from
    the map pose (x [m], y [m], yaw [rad]); the one place both robots turn their scans into map points.

    >>> x, y = beam_ends((1.0, 2.0, math.pi / 2), np.array([2.0]), np.array([0.0]))
    >>> round(float(x[0]), 6), round(float(y[0]), 6)
    (1.0, 4.0)
    """
    a = pose[2] + np.asarray(angles_rad, dtype=float)
    r = np.asarray(ranges, dtype=float)
    return pose[0] + r * np.cos(a), pose[1] + r * np.sin(a)


def unmapped_returns(angle_min_rad: float, increment_rad: float, ranges, pose: tuple[float, float, float],
                     clearance_at, params: ScanObstacleParams = ScanObstacleParams()) -> np.ndarray:
    """(N, 2) map points [m] of the returns within ``max_range_m`` that end off the map's walls, nearest first.

    ``pose`` is the robot's map pose (x [m], y [m], yaw [rad]) at the scan; ``clearance_at(x, y)`` the map's
    distance to the nearest obstacle [m] (vectorised, as :meth:`services.plan.costmap.Costmap.clearance_at`).
    """
    r = np.asarray(ranges, dtype=float)
    if r.size == 0 or not (math.isfinite(angle_min_rad) and math.isfinite(increment_rad)):
        return np.zeros((0, 2))
    a = angle_min_rad + increment_rad * np.arange(r.size)
    keep = np.isfinite(r) & (r > 0) & (r <= params.max_range_m)
    r, a = r[keep], a[keep]
    x, y = beam_ends(pose, r, a)
    off_map = np.asarray(clearance_at(x, y), dtype=float) >= params.clear_m
    order = np.argsort(r[off_map], kind="stable")[: params.max_points]
    return np.column_stack([x[off_map][order], y[off_map][order]])


def unseen_by(points: np.ndarray, pose: tuple[float, float, float], angle_min_rad: float, angle_max_rad: float,
              range_min_m: float) -> np.ndarray:
    """Which of ``points`` (N, 2 map [m]) a scan taken at ``pose`` (x [m], y [m], yaw [rad]) could not see: off its
    angular span [``angle_min_rad``, ``angle_max_rad``] (from the heading), or nearer than ``range_min_m``.

    >>> pts = np.array([[2.0, 0.0], [0.0, 2.0], [0.2, 0.0]])     # ahead, to the left, right in front
    >>> unseen_by(pts, (0.0, 0.0, 0.0), -0.6, 0.6, 0.3).tolist()
    [False, True, True]
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    dx, dy = pts[:, 0] - pose[0], pts[:, 1] - pose[1]
    bearing = np.remainder(np.arctan2(dy, dx) - pose[2] - angle_min_rad, 2 * math.pi)
    return (bearing > angle_max_rad - angle_min_rad) | (np.hypot(dx, dy) < range_min_m)


def remember(memory: np.ndarray, new: np.ndarray, now: float, pose: tuple[float, float, float], angle_min_rad: float,
             angle_max_rad: float, range_min_m: float, params: ScanObstacleParams = ScanObstacleParams()
             ) -> np.ndarray:
    """The obstacle memory (M, 3: x [m], y [m], stamp [s]) after a scan at ``now`` whose off-map returns are ``new``
    (N, 2): this scan's returns, and the remembered ones it could not see (:func:`unseen_by`) for at most
    ``memory_s``, none within ``memory_cell_m`` of a newer one; the ``max_points`` nearest ``pose``.

    >>> p = ScanObstacleParams()
    >>> m = remember(np.zeros((0, 3)), np.array([[1.0, 0.0]]), 0.0, (0.0, 0.0, 0.0), -0.6, 0.6, 0.3, p)
    >>> m = remember(m, np.zeros((0, 2)), 1.0, (0.0, 0.0, math.pi / 2), -0.6, 0.6, 0.3, p)  # turned away: kept
    >>> m[:, :2].tolist()
    [[1.0, 0.0]]
    >>> remember(m, np.zeros((0, 2)), 1.0, (0.0, 0.0, 0.0), -0.6, 0.6, 0.3, p).shape   # in view, not seen: gone
    (0, 3)
    >>> remember(m, np.zeros((0, 2)), 9.5, (0.0, 0.0, math.pi / 2), -0.6, 0.6, 0.3, p).shape  # forgotten
    (0, 3)
    """
    memory = np.asarray(memory, dtype=float).reshape(-1, 3)
    new = np.asarray(new, dtype=float).reshape(-1, 2)
    old = memory[(now - memory[:, 2] <= params.memory_s)
                 & unseen_by(memory[:, :2], pose, angle_min_rad, angle_max_rad, range_min_m)]
    if len(old) and len(new):
        near_new = np.min(np.hypot(old[:, None, 0] - new[None, :, 0], old[:, None, 1] - new[None, :, 1]), axis=1)
        old = old[near_new >= params.memory_cell_m]
    merged = np.vstack([np.column_stack([new, np.full(len(new), float(now))]), old])
    order = np.argsort(np.hypot(merged[:, 0] - pose[0], merged[:, 1] - pose[1]), kind="stable")
    return merged[order[: params.max_points]]
