"""Planar range scans in the simulator: the messenger's lidar and the package robot's depth-camera scan.

A TurtleBot 3 Burger carries a 360-degree lidar (the LDS-01: 360 beams, 0.12-3.5 m, 5 Hz); a TurtleBot 2
localises on the scan its depth camera gives (what ROS's ``depthimage_to_laserscan`` makes of the middle rows:
the camera's horizontal field of view, out to 8 m here). Both are raycast on the physics space
(:meth:`pymunk.Space.segment_query_first`), so walls, the other robot and people all return, as they would.

The noise is an assumption, not a fit: a Gaussian with ``noise_m + noise_frac * range`` standard deviation
(0.5 cm + 1 %), inside the LDS-01 datasheet's +-5 % bound past 0.5 m and near a D435's depth error at 2-4 m; a
beam that hits nothing within ``range_max_m`` reads 0 (no return). Every draw comes from the world's seed, the
robot and the scan's count, so a run is reproduced by its seed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from shared.messages import LaserScan


@dataclass(frozen=True)
class ScanSpec:
    """One robot's planar scanner (units in the names)."""

    beams: int
    fov_deg: float  # [deg] centred on the heading; 360: all round
    range_min_m: float
    range_max_m: float
    rate_hz: float  # [Hz] of sim time
    noise_m: float = 0.005  # [m] standard deviation floor
    noise_frac: float = 0.01  # standard deviation per metre of range

    def angles(self) -> np.ndarray:
        """Beam angles [rad] from the heading, left positive."""
        if self.fov_deg >= 360.0:
            return -math.pi + np.arange(self.beams) * (2 * math.pi / self.beams)
        half = math.radians(self.fov_deg) / 2
        return np.linspace(-half, half, self.beams)


#: Per robot kind (sim_bridge.robot_specs.ROBOT_KINDS).
SCANNERS: dict[str, ScanSpec] = {
    "messenger": ScanSpec(beams=360, fov_deg=360.0, range_min_m=0.12, range_max_m=3.5, rate_hz=5.0),
    "package": ScanSpec(beams=140, fov_deg=69.4, range_min_m=0.3, range_max_m=8.0, rate_hz=5.0),
}


def raycast_scan(world, robot: str, spec: ScanSpec, count: int) -> LaserScan:
    """The scan ``robot`` reads now (its ``count``-th), from its true pose on ``world``'s physics space."""
    import pymunk

    r = world.robots[robot]
    x, y, yaw = world.true_pose(robot)
    own = next(iter(r.body.shapes)).filter  # its own shape's group: the query skips it
    query_filter = pymunk.ShapeFilter(group=own.group)
    angles = spec.angles()
    rng = np.random.default_rng([world.seed, r.index, count, 31])
    noise = rng.standard_normal(angles.size)
    ranges = np.zeros(angles.size)
    for i, a in enumerate(angles):
        end = (x + spec.range_max_m * math.cos(yaw + a), y + spec.range_max_m * math.sin(yaw + a))
        hit = world.space.segment_query_first((x, y), end, 0.0, query_filter)
        if hit is None:
            continue
        d = hit.alpha * spec.range_max_m
        d += (spec.noise_m + spec.noise_frac * d) * noise[i]
        if spec.range_min_m <= d <= spec.range_max_m:
            ranges[i] = d
    increment = float(angles[1] - angles[0]) if angles.size > 1 else 2 * math.pi
    return LaserScan(angle_min_rad=float(angles[0]), angle_increment_rad=increment, range_min_m=spec.range_min_m,
                     range_max_m=spec.range_max_m, ranges=[float(v) for v in ranges], stamp=world.time)
