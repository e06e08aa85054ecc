"""A small unicycle simulator with acceleration limits and odometry error, for testing controllers.

The true robot obeys the commanded velocities through acceleration limits
(like the TurtleBot3 base); its odometry integrates the *true* motion with a
wheel-scale error, a turn-scale error and a heading random walk, so a
controller closing its loop on odometry draws a slightly wrong shape, as a
real robot does.

Examples
--------
>>> from shared.messages import CmdVel
>>> sim = Unicycle(UnicycleParams(), seed=0)
>>> for _ in range(100):
...     sim.step(CmdVel(linear=0.1), 0.01)
>>> round(sim.x, 3)                             # accelerates at 1 m/s², then 0.1 m/s
0.096
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from shared.messages import CmdVel, Odometry


@dataclass(frozen=True)
class UnicycleParams:
    """Limits and odometry error (0 = perfect odometry)."""

    max_accel_m_s2: float = 1.0  # [m/s^2]
    max_accel_rad_s2: float = 4.0  # [rad/s^2]
    max_linear_m_s: float = 0.22  # [m/s]
    max_angular_rad_s: float = 2.84  # [rad/s]
    odom_scale_sigma: float = 0.0  # std of the odometry distance scale error
    odom_turn_sigma: float = 0.0  # std of the odometry turn scale error
    odom_heading_walk_rad_sqrt_s: float = 0.0  # [rad/sqrt(s)] while moving


class Unicycle:
    """True pose (``x, y, yaw``) and odometry pose of one simulated robot."""

    def __init__(self, params: UnicycleParams | None = None, seed: int = 0, x: float = 0.0, y: float = 0.0,
                 yaw: float = 0.0) -> None:
        self.p = params or UnicycleParams()
        self.rng = np.random.default_rng(seed)
        self.x, self.y, self.yaw = x, y, yaw
        self.v = self.w = 0.0
        self.t = 0.0
        self.ox = self.oy = self.oyaw = 0.0
        self.scale = 1.0 + self.rng.normal(0.0, self.p.odom_scale_sigma) if self.p.odom_scale_sigma else 1.0
        self.turn_scale = 1.0 + self.rng.normal(0.0, self.p.odom_turn_sigma) if self.p.odom_turn_sigma else 1.0

    def step(self, cmd: CmdVel, dt: float) -> None:
        """Advance ``dt`` [s] under ``cmd``."""
        p = self.p
        v_cmd = max(-p.max_linear_m_s, min(p.max_linear_m_s, cmd.linear))
        w_cmd = max(-p.max_angular_rad_s, min(p.max_angular_rad_s, cmd.angular))
        self.v += max(-p.max_accel_m_s2 * dt, min(p.max_accel_m_s2 * dt, v_cmd - self.v))
        self.w += max(-p.max_accel_rad_s2 * dt, min(p.max_accel_rad_s2 * dt, w_cmd - self.w))
        ds, dth = self.v * dt, self.w * dt
        self.x += ds * math.cos(self.yaw + 0.5 * dth)
        self.y += ds * math.sin(self.yaw + 0.5 * dth)
        self.yaw += dth
        # odometry sees the motion through its own errors
        ods, odth = ds * self.scale, dth * self.turn_scale
        if p.odom_heading_walk_rad_sqrt_s and abs(self.v) > 1e-4:
            odth += self.rng.normal(0.0, p.odom_heading_walk_rad_sqrt_s * math.sqrt(dt))
        self.ox += ods * math.cos(self.oyaw + 0.5 * odth)
        self.oy += ods * math.sin(self.oyaw + 0.5 * odth)
        self.oyaw += odth
        self.t += dt

    def odometry(self) -> Odometry:
        return Odometry(x=self.ox, y=self.oy, yaw=math.atan2(math.sin(self.oyaw), math.cos(self.oyaw)),
                        linear=self.v, angular=self.w, stamp=self.t)
