"""What a simulated robot is: its camera, its drive limits and its wheel odometry's errors (the specs).

:mod:`sim_bridge.world` builds robots from these; scenario files override their fields (``camera:``,
``odometry:``). Footprints come from :mod:`shared.bodies`, the sizes the robots assume of each other.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

from shared.bodies import MESSENGER, PACKAGE_ROBOT
from shared.camera import intrinsics_from_fov
from shared.messages import CameraInfo


@dataclass(frozen=True)
class CameraSpec:
    """A robot camera: image size, horizontal field of view, mounting and frame rate."""

    width: int = 640
    height: int = 480
    hfov_deg: float = 69.4  # RealSense D435 colour camera
    mount_height_m: float = 0.90
    tilt_down_deg: float = 15.0
    mount_x_m: float = 0.10
    has_depth: bool = True
    rate_hz: float = 30.0  # [Hz] of sim time

    def __post_init__(self) -> None:
        for name in ("width", "height", "hfov_deg", "mount_height_m", "tilt_down_deg", "mount_x_m", "rate_hz"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"camera {name} must be a finite number, not {v!r}")
        if not isinstance(self.has_depth, bool):
            raise ValueError("camera has_depth must be true or false")
        if abs(self.mount_x_m) > 2.0:
            raise ValueError("camera mount_x_m must lie in [-2, 2]")
        if not (16 <= int(self.width) <= 4096 and 16 <= int(self.height) <= 4096):
            raise ValueError("camera width/height must lie in [16, 4096]")
        if not 10.0 <= float(self.hfov_deg) <= 150.0:
            raise ValueError("camera hfov_deg must lie in [10, 150]")
        if not 0.0 <= float(self.mount_height_m) < 5.0:
            raise ValueError("camera mount_height_m must lie in [0, 5)")
        if not -80.0 <= float(self.tilt_down_deg) <= 80.0:
            raise ValueError("camera tilt_down_deg must lie in [-80, 80]")
        if not 0.0 < float(self.rate_hz) <= 120.0:
            raise ValueError("camera rate_hz must lie in (0, 120]")

    def info(self) -> CameraInfo:
        return intrinsics_from_fov(int(self.width), int(self.height), float(self.hfov_deg),
                                   mount_height_m=float(self.mount_height_m),
                                   tilt_down_rad=math.radians(float(self.tilt_down_deg)),
                                   mount_x_m=float(self.mount_x_m), has_depth=bool(self.has_depth))


@dataclass(frozen=True)
class RobotSpec:
    """Physical limits and shape of a robot kind."""

    kind: str
    label: str  # detector label
    radius_m: float  # disc footprint (0: use the box)
    length_m: float  # box footprint along x
    width_m: float  # box footprint along y
    max_linear_mps: float
    max_angular_rps: float
    max_linear_acc_mps2: float
    max_angular_acc_rps2: float
    mass_kg: float
    camera: CameraSpec


ROBOT_KINDS: dict[str, RobotSpec] = {  # footprints from shared.bodies, the sizes the robots assume of each other
    "package": RobotSpec("package", PACKAGE_ROBOT.label, PACKAGE_ROBOT.footprint_radius_m, PACKAGE_ROBOT.length_m,
                         PACKAGE_ROBOT.width_m, 0.7, math.pi, 1.0, 3.0, 6.5, CameraSpec()),
    "messenger": RobotSpec("messenger", MESSENGER.label, MESSENGER.footprint_radius_m, MESSENGER.length_m,
                           MESSENGER.width_m, 0.22, 2.84, 1.0, 4.0, 1.0,
                           CameraSpec(hfov_deg=62.2, mount_height_m=0.22, tilt_down_deg=-12.0, mount_x_m=0.05,
                                      has_depth=False, rate_hz=10.0)),
}


@dataclass(frozen=True)
class OdometryParams:
    """Wheel odometry error model. ``None`` systematic errors are drawn per robot from the seed."""

    scale_error: float | None = None  # fractional distance scale error; None: +/- U(1 %, 2 %)
    heading_drift_deg_per_m: float | None = None  # [deg/m]; None: +/- U(0.7, 1.3)
    turn_scale_error: float | None = None  # fractional; None: +/- U(0, 1 %)
    slip_std: float = 0.01  # fractional ground slip (OU process std)
    slip_tau_s: float = 2.0  # [s] slip correlation time
    noise_dist_m_per_sqrt_m: float = 0.003
    noise_yaw_deg_per_sqrt_m: float = 0.15
    noise_yaw_deg_per_sqrt_rad: float = 0.3

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if v is None:
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"odometry {f.name} must be a finite number or null")
            if f.name != "scale_error" and f.name not in ("heading_drift_deg_per_m", "turn_scale_error") and v < 0:
                raise ValueError(f"odometry {f.name} must be >= 0")
        if self.slip_tau_s <= 0:
            raise ValueError("odometry slip_tau_s must be > 0")
        if self.scale_error is not None and abs(self.scale_error) > 0.5:
            raise ValueError("odometry scale_error must lie in [-0.5, 0.5]")

    @classmethod
    def perfect(cls) -> OdometryParams:
        return cls(0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)

    def resolve(self, rng: np.random.Generator) -> OdometryParams:
        """Draw the systematic errors left as None (always in the same order, for determinism)."""
        s = rng.choice([-1.0, 1.0], 3)
        u = rng.random(3)
        return replace(
            self,
            scale_error=self.scale_error if self.scale_error is not None else float(s[0] * (0.01 + 0.01 * u[0])),
            heading_drift_deg_per_m=(self.heading_drift_deg_per_m if self.heading_drift_deg_per_m is not None
                                     else float(s[1] * (0.7 + 0.6 * u[1]))),
            turn_scale_error=self.turn_scale_error if self.turn_scale_error is not None else float(s[2] * 0.01 * u[2]),
        )
