"""From a depth pixel to the target's centre on the observer's ground plane (top view).

The paper tracks the messenger "in a 3D space" and notes the discrepancy
with the 2D path it drives (§3.2.2). Here every measurement is brought onto
the floor plane of the observer's robot frame (x forward, y left, origin on
the floor under the observer's centre):

1. :func:`shared.camera.deproject` turns the pixel and its optical depth into
   a robot-frame 3D point, using the intrinsics and the camera's mounting
   (height, tilt, forward offset) from ``CameraInfo``;
2. the height is dropped (top view);
3. the camera sees the target's *near surface*, so the point is pushed
   further along the horizontal viewing ray by the target's radius (per
   label, :class:`GroundParams`, from :mod:`shared.bodies`), which puts it
   on the target's centre;
4. with the observer's map pose, :func:`to_map` rotates and shifts it into
   the map frame (:func:`shared.camera.robot_to_map`).

:func:`ground_measurement` also propagates the depth camera's noise
(:func:`~services.track.depth.d435_depth_rms_m` in depth, a few pixels of box
jitter across) to a 2x2 ground-plane covariance through the numerical
Jacobian of the same transform, for the Kalman filter's R.

Examples
--------
>>> from shared.camera import intrinsics_from_fov, project
>>> info = intrinsics_from_fov(640, 480, hfov_deg=69.0, mount_height_m=0.9, tilt_down_rad=0.26)
>>> u, v, z = project(np.array([[1.93, 0.5, 0.1]]), info)   # a point on the robot's near surface
>>> m = ground_measurement(float(u[0]), float(v[0]), float(z[0]), info, radius_m=0.0)
>>> round(m.x_m, 3), round(m.y_m, 3)
(1.93, 0.5)
>>> m.covariance.shape
(2, 2)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from services.track.depth import D435Noise, d435_depth_rms_m
from shared.bodies import per_label
from shared.camera import camera_origin, deproject, robot_to_map
from shared.messages import CameraInfo


@dataclass(frozen=True)
class GroundParams:
    """Parameters of :func:`ground_measurement`."""

    # Per label [m]: from where the box-depth median lands to the target's centre (shared.bodies depth_offset_m:
    # the package robot's and a person's radius; the messenger's tuned to the simulator, as its lidar and mast
    # pull the median nearer its centre than its front face).
    radius_m: dict[str, float] = field(default_factory=lambda: per_label("depth_offset_m"))
    default_radius_m: float = 0.0  # for labels not in ``radius_m`` [m]
    pixel_sigma_px: float = 2.0  # jitter of the measured pixel (box centre) [px]
    noise: D435Noise = field(default_factory=D435Noise)
    min_depth_sigma_m: float = 0.005  # floor on the depth noise [m]

    def radius_for(self, label: str) -> float:
        return float(self.radius_m.get(label, self.default_radius_m))


@dataclass(frozen=True)
class GroundMeasurement:
    """One target position on the observer's ground plane."""

    x_m: float  # [m] forward of the observer
    y_m: float  # [m] left of the observer
    covariance: np.ndarray  # (2, 2) [m²]
    range_m: float  # [m] the measured optical depth


def target_ground_xy(u_px: float, v_px: float, z_m: float, info: CameraInfo, radius_m: float = 0.0) -> np.ndarray:
    """The target centre ``(x, y)`` [m] in the observer's robot frame (top view).

    Parameters
    ----------
    u_px, v_px : float
        The pixel the depth belongs to.
    z_m : float
        Optical depth [m] of the target's visible surface there.
    info : CameraInfo
        Intrinsics and mounting.
    radius_m : float
        How far behind the visible surface the target's centre is, along
        the horizontal viewing ray [m].
    """
    p = deproject([u_px], [v_px], [z_m], info)[0]
    cam = camera_origin(info)
    ray = p[:2] - cam[:2]
    norm = float(np.hypot(ray[0], ray[1]))
    if norm < 1e-9:
        return p[:2].copy()
    return p[:2] + radius_m * ray / norm


def ground_measurement(u_px: float, v_px: float, z_m: float, info: CameraInfo, radius_m: float = 0.0,
                       params: GroundParams = GroundParams()) -> GroundMeasurement:
    """Target centre on the ground plane with its 2x2 covariance.

    The measurement noise is diagonal in (u, v, z): ``pixel_sigma_px`` in
    both pixel directions and the stereo model RMS(z) = z² s / (f b) in
    depth (f = ``info.fx``), mapped to (x, y) by the central-difference
    Jacobian J of :func:`target_ground_xy`: R = J diag(σu², σv², σz²) Jᵀ.

    Raises ValueError for a non-positive or non-finite depth.
    """
    if not (math.isfinite(z_m) and z_m > 0):
        raise ValueError(f"depth must be finite and > 0, got {z_m}")
    xy = target_ground_xy(u_px, v_px, z_m, info, radius_m)
    sigma_z = max(float(d435_depth_rms_m(z_m, info.fx, params.noise)), params.min_depth_sigma_m)
    sigmas = np.array([params.pixel_sigma_px, params.pixel_sigma_px, sigma_z])
    steps = np.array([0.5, 0.5, max(1e-4, 1e-3 * z_m)])
    base = np.array([u_px, v_px, z_m], dtype=float)
    jac = np.empty((2, 3))
    for k in range(3):
        hi, lo = base.copy(), base.copy()
        hi[k] += steps[k]
        lo[k] -= steps[k]
        jac[:, k] = (target_ground_xy(*hi, info, radius_m) - target_ground_xy(*lo, info, radius_m)) / (2 * steps[k])
    cov = jac @ np.diag(sigmas**2) @ jac.T
    return GroundMeasurement(x_m=float(xy[0]), y_m=float(xy[1]), covariance=0.5 * (cov + cov.T), range_m=float(z_m))


def to_map(x_m, y_m, observer_x: float, observer_y: float, observer_yaw: float, covariance: np.ndarray | None = None):
    """Observer-frame ground points (and optionally a 2x2 covariance) into the map frame.

    Returns ``(x_map, y_map)`` or ``(x_map, y_map, covariance_map)``.

    >>> [round(float(v), 6) for v in to_map(1.0, 0.0, 2.0, 3.0, math.pi / 2)]
    [2.0, 4.0]
    """
    xm, ym = robot_to_map(x_m, y_m, observer_x, observer_y, observer_yaw)
    if covariance is None:
        return xm, ym
    c, s = math.cos(observer_yaw), math.sin(observer_yaw)
    rot = np.array([[c, -s], [s, c]])
    return xm, ym, rot @ np.asarray(covariance, dtype=float) @ rot.T
