"""Pinhole camera geometry shared by the simulator (projection) and track (deprojection).

Frames
------
* **robot frame**: x forward, y left, z up [m], origin on the floor under the robot centre.
* **optical frame**: x right, y down, z forward along the optical axis [m].

The camera sits ``mount_x_m`` ahead of the robot centre, ``mount_height_m``
above the floor, pitched down by ``tilt_down_rad``. Depth images hold the
optical-frame z (as a RealSense does), not the range along the ray.

Examples
--------
>>> info = intrinsics_from_fov(640, 480, hfov_deg=69.0, mount_height_m=0.9, tilt_down_rad=0.0)
>>> u, v, z = project(np.array([[2.0, 0.0, 0.9]]), info)
>>> float(u[0]), float(v[0]), float(z[0])
(320.0, 240.0, 2.0)
>>> np.round(deproject(u, v, z, info), 6).tolist()
[[2.0, 0.0, 0.9]]
"""

from __future__ import annotations

import math

import numpy as np

from shared.messages import CameraInfo


def intrinsics_from_fov(width: int, height: int, hfov_deg: float, **mount) -> CameraInfo:
    """A CameraInfo with square pixels and the principal point at the image centre."""
    fx = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
    return CameraInfo(width=width, height=height, fx=fx, fy=fx, cx=width / 2.0, cy=height / 2.0, **mount)


def optical_axes(tilt_down_rad: float) -> np.ndarray:
    """Rows are the optical x (right), y (down), z (forward) axes in the robot frame."""
    c, s = math.cos(tilt_down_rad), math.sin(tilt_down_rad)
    return np.array([[0.0, -1.0, 0.0], [-s, 0.0, -c], [c, 0.0, -s]])


def camera_origin(info: CameraInfo) -> np.ndarray:
    return np.array([info.mount_x_m, 0.0, info.mount_height_m])


def robot_to_optical(points_robot: np.ndarray, info: CameraInfo) -> np.ndarray:
    """(N, 3) robot-frame points -> (N, 3) optical-frame points."""
    rel = np.asarray(points_robot, dtype=float).reshape(-1, 3) - camera_origin(info)
    return rel @ optical_axes(info.tilt_down_rad).T


def optical_to_robot(points_optical: np.ndarray, info: CameraInfo) -> np.ndarray:
    """(N, 3) optical-frame points -> (N, 3) robot-frame points."""
    pts = np.asarray(points_optical, dtype=float).reshape(-1, 3)
    return pts @ optical_axes(info.tilt_down_rad) + camera_origin(info)


def project(points_robot: np.ndarray, info: CameraInfo) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Project robot-frame points to pixels: returns (u [px], v [px], z [m] optical depth).

    Points behind the camera get z <= 0 and NaN pixels.
    """
    opt = robot_to_optical(points_robot, info)
    z = opt[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.where(z > 1e-9, info.fx * opt[:, 0] / z + info.cx, np.nan)
        v = np.where(z > 1e-9, info.fy * opt[:, 1] / z + info.cy, np.nan)
    return u, v, z


def deproject(u, v, depth_m, info: CameraInfo) -> np.ndarray:
    """Pixels (u, v) [px] with optical depth [m] -> (N, 3) robot-frame points."""
    u = np.asarray(u, dtype=float).ravel()
    v = np.asarray(v, dtype=float).ravel()
    z = np.asarray(depth_m, dtype=float).ravel()
    opt = np.stack([(u - info.cx) * z / info.fx, (v - info.cy) * z / info.fy, z], axis=1)
    return optical_to_robot(opt, info)


def pixel_ray(u: float, v: float, info: CameraInfo) -> np.ndarray:
    """Unit direction (robot frame) of the ray through pixel (u, v)."""
    d = optical_axes(info.tilt_down_rad).T @ np.array([(u - info.cx) / info.fx, (v - info.cy) / info.fy, 1.0])
    return d / np.linalg.norm(d)


def floor_intersection(u: float, v: float, info: CameraInfo, height_m: float = 0.0) -> np.ndarray | None:
    """Where the ray through (u, v) meets the plane z = height_m (robot frame), or None."""
    d = pixel_ray(u, v, info)
    origin = camera_origin(info)
    if d[2] >= -1e-9 and origin[2] > height_m:
        return None
    s = (height_m - origin[2]) / d[2]
    if s <= 0:
        return None
    return origin + s * d


def robot_to_map(x_robot, y_robot, robot_x: float, robot_y: float, robot_yaw: float) -> tuple[np.ndarray, np.ndarray]:
    """Ground-plane points from a robot's frame into the map frame given its map pose."""
    c, s = math.cos(robot_yaw), math.sin(robot_yaw)
    xr = np.asarray(x_robot, dtype=float)
    yr = np.asarray(y_robot, dtype=float)
    return robot_x + c * xr - s * yr, robot_y + s * xr + c * yr


def map_to_robot(x_map, y_map, robot_x: float, robot_y: float, robot_yaw: float) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`robot_to_map`."""
    c, s = math.cos(robot_yaw), math.sin(robot_yaw)
    dx = np.asarray(x_map, dtype=float) - robot_x
    dy = np.asarray(y_map, dtype=float) - robot_y
    return c * dx + s * dy, -s * dx + c * dy
