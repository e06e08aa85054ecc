"""A robot's recent poses by time, so a sensor reading is put into the world at the pose it was taken from.

A camera frame reaches the tracker later than the odometry of the same
moment: detection takes a frame period or more, and a loaded CPU adds more.
Transforming it with the *latest* odometry pose is wrong by the robot's
motion in between: turning at 0.5 rad/s, 0.3 s late, a target 2.5 m away is
put 0.37 m off. tf2 keeps a time-indexed buffer of transforms for the same
reason; this is the same idea for one planar pose.

Examples
--------
>>> h = PoseHistory()
>>> h.add(0.0, 0.0, 0.0, 0.0), h.add(1.0, 1.0, 0.0, math.pi / 2)
(True, True)
>>> [round(v, 3) for v in h.at(0.5)]           # half-way, heading interpolated too
[0.5, 0.0, 0.785]
>>> h.at(2.0)                                   # newer than the newest: the newest (no extrapolation)
(1.0, 0.0, 1.5707963267948966)
"""

from __future__ import annotations

import bisect
import collections
import math


class PoseHistory:
    """The last ``maxlen`` planar poses (stamp [s], x [m], y [m], yaw [rad]) of one frame, in stamp order."""

    def __init__(self, maxlen: int = 256, restart_s: float = 1.0) -> None:
        self.restart_s = restart_s  # [s] a stamp this far before the newest: the clock began again, start over
        self._stamps: collections.deque[float] = collections.deque(maxlen=maxlen)
        self._poses: collections.deque[tuple[float, float, float]] = collections.deque(maxlen=maxlen)

    def __len__(self) -> int:
        return len(self._stamps)

    def clear(self) -> None:
        self._stamps.clear()
        self._poses.clear()

    def add(self, stamp: float, x: float, y: float, yaw: float) -> bool:
        """Append a pose; one not newer than the newest, or not finite, is ignored (returns False). One from
        more than ``restart_s`` before the newest means the clock began again: the history starts over."""
        if not all(math.isfinite(v) for v in (stamp, x, y, yaw)):
            return False
        if self._stamps and stamp < self._stamps[-1] - self.restart_s:
            self.clear()
        if self._stamps and stamp <= self._stamps[-1]:
            return False
        self._stamps.append(float(stamp))
        self._poses.append((float(x), float(y), float(yaw)))
        return True

    def at(self, stamp: float) -> tuple[float, float, float] | None:
        """The pose at ``stamp``: interpolated between the poses either side of it; outside the history, the
        nearest end's (held, not extrapolated). None while empty."""
        if not self._stamps:
            return None
        i = bisect.bisect_left(self._stamps, stamp)
        if i == 0:
            return self._poses[0]
        if i >= len(self._stamps):
            return self._poses[-1]
        t0, t1 = self._stamps[i - 1], self._stamps[i]
        (x0, y0, a0), (x1, y1, a1) = self._poses[i - 1], self._poses[i]
        f = (stamp - t0) / (t1 - t0)
        turn = math.atan2(math.sin(a1 - a0), math.cos(a1 - a0))  # the short way round
        return x0 + f * (x1 - x0), y0 + f * (y1 - y0), a0 + f * turn
