"""Synthetic inputs for track's tests and benchmark: the messenger's gesture and depth frames.

Nothing here is used by the running service. It is pure numpy, so tests do
not need the simulator:

* :func:`triangle_phases` / :func:`sample_motion`: the paper's triangle
  profile (§3.1.1): an alignment turn in place at ω₁ = 15°/s, three sides
  of ``a`` at speed v, each followed by a 120° turn in place at
  ω_δ = 30°/s; eq. 1's T runs from the start of the first side to the end
  of the third turn;
* :func:`render_cylinder_depth`: a ray-cast depth image (optical z, mm) of
  a cylindrical robot on a floor in front of a wall, with the D435 noise
  model and random dropouts, plus the robot's true box.

Examples
--------
>>> phases, t_truth = triangle_phases(0.1)
>>> round(t_truth[1] - t_truth[0], 6)              # eq. 1 at 0.1 m/s
24.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from services.track.depth import D435Noise, d435_depth_rms_m
from shared.camera import camera_origin, optical_axes
from shared.equations import ALIGN_RATE_RAD_S, CORNER_RATE_RAD_S, SIDE_M
from shared.messages import CameraInfo


@dataclass(frozen=True)
class Phase:
    """A stretch of constant body velocity."""

    duration_s: float  # [s]
    linear_m_s: float  # [m/s]
    angular_rad_s: float  # [rad/s]


def triangle_phases(v_m_s: float, side_m: float = SIDE_M, align_rad: float = math.radians(60.0),
                    lead_still_s: float = 3.0, tail_still_s: float = 3.0,
                    corner_rate_rad_s: float = CORNER_RATE_RAD_S,
                    align_rate_rad_s: float = ALIGN_RATE_RAD_S) -> tuple[list[Phase], tuple[float, float]]:
    """The messenger's triangle as phases, and eq. 1's (start, end) times [s].

    Order: still ``lead_still_s``, alignment turn (``align_rad`` at
    ``align_rate_rad_s``), then 3 x (side, 120° turn), then still ``tail_still_s``.
    """
    turn_s = (2.0 * math.pi / 3.0) / corner_rate_rad_s
    phases = [Phase(lead_still_s, 0.0, 0.0), Phase(abs(align_rad) / align_rate_rad_s, 0.0,
                                                    math.copysign(align_rate_rad_s, align_rad))]
    start = sum(p.duration_s for p in phases)
    for _ in range(3):
        phases += [Phase(side_m / v_m_s, v_m_s, 0.0), Phase(turn_s, 0.0, corner_rate_rad_s)]
    end = sum(p.duration_s for p in phases)
    phases.append(Phase(tail_still_s, 0.0, 0.0))
    return phases, (start, end)


def sample_motion(phases: list[Phase], t_s: np.ndarray, x0: float = 0.0, y0: float = 0.0,
                  yaw0: float = 0.0) -> np.ndarray:
    """Exact (N, 3) poses (x, y, yaw) of a unicycle following ``phases`` at times ``t_s``.

    Phases are either straight (angular 0) or turns in place (linear 0).
    """
    t_s = np.asarray(t_s, dtype=float)
    out = np.empty((t_s.size, 3))
    x, y, yaw, t0 = x0, y0, yaw0, 0.0
    out[:] = (x0, y0, yaw0)
    for p in phases:
        t1 = t0 + p.duration_s
        inside = (t_s >= t0) & (t_s < t1) if p is not phases[-1] else t_s >= t0
        dt = np.clip(t_s[inside] - t0, 0.0, p.duration_s)
        out[inside, 0] = x + p.linear_m_s * dt * math.cos(yaw)
        out[inside, 1] = y + p.linear_m_s * dt * math.sin(yaw)
        out[inside, 2] = yaw + p.angular_rad_s * dt
        x += p.linear_m_s * p.duration_s * math.cos(yaw)
        y += p.linear_m_s * p.duration_s * math.sin(yaw)
        yaw += p.angular_rad_s * p.duration_s
        t0 = t1
    out[t_s >= t0, :] = (x, y, yaw)
    return out


@dataclass(frozen=True)
class Scene:
    """What :func:`render_cylinder_depth` draws besides the robot."""

    wall_x_m: float = 6.0  # a wall across the view at this forward distance [m] (<= 0: none)
    floor: bool = True
    dropout_fraction: float = 0.05  # pixels set to 0 at random
    noise: D435Noise = D435Noise()
    noisy: bool = True


def render_cylinder_depth(info: CameraInfo, centre_xy: tuple[float, float], radius_m: float, height_m: float,
                          scene: Scene = Scene(), rng: np.random.Generator | None = None
                          ) -> tuple[np.ndarray, np.ndarray, tuple[float, float, float, float] | None]:
    """Ray-cast a depth image of a vertical cylinder standing on the floor.

    Returns
    -------
    depth_mm : (H, W) uint16
        Optical z in mm, noisy and with dropouts (0) if ``scene.noisy``.
    clean_m : (H, W) float
        The noise-free optical z [m] (inf where nothing is hit).
    box : (x1, y1, x2, y2) or None
        The cylinder's pixel bounding box (None when not in view).
    """
    rng = rng or np.random.default_rng(0)
    # centre of pixel i at u = i
    uu, vv = np.meshgrid(np.arange(info.width, dtype=float), np.arange(info.height, dtype=float))
    ray_opt = np.stack([(uu - info.cx) / info.fx, (vv - info.cy) / info.fy, np.ones_like(uu)], axis=-1)
    d = ray_opt @ optical_axes(info.tilt_down_rad)  # robot-frame direction per unit optical z
    o = camera_origin(info)
    z_hit = np.full(uu.shape, np.inf)
    if scene.floor:
        with np.errstate(divide="ignore", invalid="ignore"):
            zf = np.where(d[..., 2] < -1e-9, -o[2] / d[..., 2], np.inf)
        z_hit = np.minimum(z_hit, np.where(zf > 0, zf, np.inf))
    if scene.wall_x_m > 0:
        with np.errstate(divide="ignore", invalid="ignore"):
            zw = np.where(d[..., 0] > 1e-9, (scene.wall_x_m - o[0]) / d[..., 0], np.inf)
        z_hit = np.minimum(z_hit, np.where(zw > 0, zw, np.inf))
    # cylinder side: |o_xy + z d_xy - c|^2 = r^2
    cx, cy = centre_xy
    px, py = o[0] - cx, o[1] - cy
    a = d[..., 0] ** 2 + d[..., 1] ** 2
    b = 2 * (px * d[..., 0] + py * d[..., 1])
    c = px * px + py * py - radius_m**2
    disc = b * b - 4 * a * c
    with np.errstate(invalid="ignore", divide="ignore"):
        zc = (-b - np.sqrt(disc)) / (2 * a)
    hz = o[2] + zc * d[..., 2]
    side = (disc >= 0) & (zc > 0) & (hz >= 0) & (hz <= height_m)
    # top cap
    with np.errstate(divide="ignore", invalid="ignore"):
        zt = np.where(np.abs(d[..., 2]) > 1e-9, (height_m - o[2]) / d[..., 2], np.inf)
    tx, ty = o[0] + zt * d[..., 0] - cx, o[1] + zt * d[..., 1] - cy
    top = (zt > 0) & (tx * tx + ty * ty <= radius_m**2)
    zr = np.minimum(np.where(side, zc, np.inf), np.where(top, zt, np.inf))
    robot = zr < z_hit
    z_hit = np.where(robot, zr, z_hit)
    box = None
    if robot.any():
        rows, cols = np.nonzero(robot)
        box = (float(cols.min()), float(rows.min()), float(cols.max() + 1), float(rows.max() + 1))
    z = z_hit.copy()
    if scene.noisy:
        finite = np.isfinite(z)
        z[finite] += rng.normal(size=int(finite.sum())) * d435_depth_rms_m(z[finite], info.fx, scene.noise)
    mm = np.where(np.isfinite(z) & (z > 0), np.round(z * 1000.0), 0.0)
    mm = np.clip(mm, 0, 65535).astype(np.uint16)
    if scene.noisy and scene.dropout_fraction > 0:
        mm[rng.random(mm.shape) < scene.dropout_fraction] = 0
    return mm, z_hit, box
