"""Where a robot's odometry frame lies on the map: its start pose, until its localize service corrects it.

Every service that puts the robot on the map composes odometry with this frame (ROS's map->odom transform,
which AMCL publishes). It starts at the robot's configured start pose; each ``Pose2D`` on
:func:`shared.keys.map_to_odom` from the robot's own ``waggle localize`` replaces it. Without a localize
service nothing changes: dead reckoning from the start pose, as before.

Examples
--------
>>> import math
>>> from shared.messages import Pose2D
>>> frame = OdomOnMap((1.0, 2.0, 0.0))
>>> frame.to_map(1.0, 0.0, 0.0)
(2.0, 2.0, 0.0)
>>> frame.update(Pose2D(x=1.1, y=2.0, yaw=math.pi / 2))
True
>>> [round(v, 3) for v in frame.to_map(1.0, 0.0, 0.0)]
[1.1, 3.0, 1.571]
>>> frame.update(Pose2D(x=float("nan")))    # never acted on
False
"""

from __future__ import annotations

import math


class OdomOnMap:
    """The odometry frame's map pose (x [m], y [m], yaw [rad]) and the composition with it.

    Parameters
    ----------
    start : tuple of float
        The robot's start pose on the map: the odometry frame's pose until a correction arrives.
    inbox : optional
        A service's latest-value inbox on :func:`shared.keys.map_to_odom` (``Service.latest``); :meth:`poll`
        takes from it.
    """

    def __init__(self, start: tuple[float, float, float], inbox=None) -> None:
        self.origin = tuple(float(v) for v in start)
        self.inbox = inbox
        self.corrections = 0

    def update(self, msg) -> bool:
        """Take a ``Pose2D`` correction; False (ignored) if it is not finite."""
        values = (msg.x, msg.y, msg.yaw)
        if not all(math.isfinite(v) for v in values):
            return False
        self.origin = (float(msg.x), float(msg.y), math.remainder(float(msg.yaw), 2 * math.pi))
        self.corrections += 1
        return True

    def poll(self) -> bool:
        """Take the newest correction from the inbox, if any; True if the frame moved."""
        msg = self.inbox.take() if self.inbox is not None else None
        return msg is not None and self.update(msg)

    def to_map(self, x: float, y: float, yaw: float) -> tuple[float, float, float]:
        """An odometry pose on the map."""
        ox, oy, oyaw = self.origin
        c, s = math.cos(oyaw), math.sin(oyaw)
        return ox + c * x - s * y, oy + s * x + c * y, math.remainder(oyaw + yaw, 2 * math.pi)


def odom_frame_from(map_pose: tuple[float, float, float], odom_pose: tuple[float, float, float]
                    ) -> tuple[float, float, float]:
    """The odometry frame's map pose, given the robot's map pose and its odometry pose at the same moment.

    >>> [round(v, 6) for v in odom_frame_from((2.0, 2.0, 0.0), (1.0, 0.0, 0.0))]
    [1.0, 2.0, 0.0]
    """
    mx, my, myaw = map_pose
    x, y, yaw = odom_pose
    oyaw = math.remainder(myaw - yaw, 2 * math.pi)
    c, s = math.cos(oyaw), math.sin(oyaw)
    return mx - (c * x - s * y), my - (s * x + c * y), oyaw
