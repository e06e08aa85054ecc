"""A 3D stick-figure human: named pose -> 33 points -> MediaPipe-format landmarks, and back.

Used by the simulator (to render the landmarks a camera would see), by the
tests (poses from simulated landmarks) and by the pose pictures. The inverse
(:func:`landmarks_to_optical`) turns a landmark set back into metres for the
pointing ray.

Frames
------
* **body frame**: origin on the floor between the feet, x forward (the way the
  person faces), y to the person's left, z up [m].
* **map frame**: the person stands at ``(x, y)`` facing ``heading_rad``.
* **robot / optical frames**: as in :mod:`shared.camera`.

Landmark convention (same as MediaPipe)
---------------------------------------
``x = u / width``, ``y = v / height`` (normalised image coordinates, y grows
downwards), ``z`` is the depth relative to the mid-point of the hips, negative
= closer to the camera, in the same scale as ``x``:
``z = (D - D_hips) * fx / (D_hips * width)`` where D is the optical depth [m].
``visibility`` is 1 for a point in front of the camera and inside the image,
else 0.

Examples
--------
>>> pts = skeleton_3d(POSES["stop"])
>>> pts.shape
(33, 3)
>>> bool(pts[LEFT_WRIST, 2] > pts[NOSE, 2])  # both hands above the head
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from services.pose.vocabulary import (
    LEFT_ANKLE,
    LEFT_HIP,
    LEFT_SHOULDER,
    LEFT_WRIST,
    NOSE,
    POSES,
    RIGHT_ANKLE,
    RIGHT_HIP,
    RIGHT_SHOULDER,
    ArmAngles,
    PoseDef,
    segment_direction,
)
from shared.camera import camera_origin, map_to_robot, optical_to_robot, robot_to_optical
from shared.messages import LANDMARK_COUNT, CameraInfo, PoseLandmarks

__all__ = [
    "BodyShape", "skeleton_3d", "place_in_map", "project_landmarks", "human_landmarks",
    "landmarks_to_optical", "estimate_hip_depth", "POSES", "LEFT_WRIST", "NOSE",
]


@dataclass(frozen=True)
class BodyShape:
    """Body proportions of the stick figure [m]; defaults are an adult of 1.75 m."""

    height_m: float = 1.75  # [m] standing height (top of the head)
    shoulder_z_m: float = 1.44  # [m] shoulder joints above the floor
    shoulder_half_width_m: float = 0.19  # [m] from the body midline to each shoulder joint
    hip_z_m: float = 0.93  # [m] hip joints above the floor
    hip_half_width_m: float = 0.10  # [m]
    upper_arm_m: float = 0.30  # [m] shoulder -> elbow
    forearm_m: float = 0.26  # [m] elbow -> wrist
    hand_m: float = 0.09  # [m] wrist -> index knuckle
    head_z_m: float = 1.62  # [m] eyes above the floor
    knee_z_m: float = 0.50  # [m]
    ankle_z_m: float = 0.08  # [m]

    @property
    def torso_m(self) -> float:
        """Hip mid-point to shoulder mid-point [m]."""
        return self.shoulder_z_m - self.hip_z_m

    @property
    def shoulder_width_m(self) -> float:
        return 2.0 * self.shoulder_half_width_m


def _arm(points: np.ndarray, shoulder: np.ndarray, arm: ArmAngles, side: float, shape: BodyShape) -> None:
    """Fill elbow, wrist and hand points of one arm (in place)."""
    base = 0 if side > 0 else 1  # left landmarks have the odd index of each pair
    u = np.array(segment_direction(arm.upper_elevation_deg, arm.upper_azimuth_deg, side))
    f = np.array(segment_direction(arm.fore_elevation_deg, arm.fore_azimuth_deg, side))
    elbow = shoulder + shape.upper_arm_m * u
    wrist = elbow + shape.forearm_m * f
    # A flat hand continuing the forearm; "across" is a perpendicular in the palm.
    across = np.cross(f, np.array([0.0, 0.0, 1.0]))
    if np.linalg.norm(across) < 1e-6:
        across = np.array([1.0, 0.0, 0.0])
    across = across / np.linalg.norm(across) * side
    points[13 + base] = elbow
    points[15 + base] = wrist
    points[17 + base] = wrist + 0.8 * shape.hand_m * f - 0.03 * across  # pinky
    points[19 + base] = wrist + shape.hand_m * f + 0.01 * across  # index
    points[21 + base] = wrist + 0.5 * shape.hand_m * f + 0.04 * across  # thumb


def skeleton_3d(pose: PoseDef, shape: BodyShape = BodyShape()) -> np.ndarray:
    """The 33 landmark points [m] of a person in ``pose``, in the body frame.

    Parameters
    ----------
    pose : PoseDef
        Joint angles of both arms (e.g. ``POSES["point_left"]``).
    shape : BodyShape
        Body proportions.

    Returns
    -------
    numpy.ndarray
        (33, 3) points, body frame (x forward, y person's left, z up) [m].
    """
    p = np.zeros((LANDMARK_COUNT, 3))
    s = shape
    eye_z, fwd = s.head_z_m, 0.08
    p[0] = (fwd + 0.03, 0.0, eye_z - 0.04)  # nose
    for side, base in ((1.0, 1), (-1.0, 4)):  # left eye 1-3, right eye 4-6
        p[base] = (fwd, side * 0.015, eye_z)
        p[base + 1] = (fwd, side * 0.032, eye_z)
        p[base + 2] = (fwd - 0.005, side * 0.048, eye_z)
    p[7] = (0.0, 0.075, eye_z - 0.02)  # ears
    p[8] = (0.0, -0.075, eye_z - 0.02)
    p[9] = (fwd + 0.01, 0.025, eye_z - 0.10)  # mouth
    p[10] = (fwd + 0.01, -0.025, eye_z - 0.10)
    p[LEFT_SHOULDER] = (0.0, s.shoulder_half_width_m, s.shoulder_z_m)
    p[RIGHT_SHOULDER] = (0.0, -s.shoulder_half_width_m, s.shoulder_z_m)
    _arm(p, p[LEFT_SHOULDER].copy(), pose.left, 1.0, s)
    _arm(p, p[RIGHT_SHOULDER].copy(), pose.right, -1.0, s)
    p[LEFT_HIP] = (0.0, s.hip_half_width_m, s.hip_z_m)
    p[RIGHT_HIP] = (0.0, -s.hip_half_width_m, s.hip_z_m)
    for side, base in ((1.0, 0), (-1.0, 1)):
        y = side * s.hip_half_width_m
        p[25 + base] = (0.02, y, s.knee_z_m)  # knee
        p[27 + base] = (0.0, y, s.ankle_z_m)  # ankle
        p[29 + base] = (-0.05, y, 0.03)  # heel
        p[31 + base] = (0.15, y, 0.02)  # foot index
    return p


def place_in_map(points_body: np.ndarray, x_m: float, y_m: float, heading_rad: float) -> np.ndarray:
    """Body-frame points -> map frame, for a person standing at (x, y) facing ``heading_rad``."""
    c, s = math.cos(heading_rad), math.sin(heading_rad)
    pts = np.asarray(points_body, dtype=float)
    out = pts.copy()
    out[:, 0] = x_m + c * pts[:, 0] - s * pts[:, 1]
    out[:, 1] = y_m + s * pts[:, 0] + c * pts[:, 1]
    return out


def project_landmarks(points_map: np.ndarray, robot_pose: tuple[float, float, float], info: CameraInfo,
                      human: str = "human", stamp: float = 0.0) -> PoseLandmarks:
    """What a camera on a robot sees of 33 map-frame points, as MediaPipe-format landmarks.

    Parameters
    ----------
    points_map : numpy.ndarray
        (33, 3) map-frame points [m] (z up from the floor).
    robot_pose : (x [m], y [m], yaw [rad])
        The observing robot's map pose.
    info : CameraInfo
        Intrinsics and mounting of its camera.

    Returns
    -------
    PoseLandmarks
        ``source="sim"``; see the module docstring for the convention.
    """
    pts = np.asarray(points_map, dtype=float).reshape(LANDMARK_COUNT, 3)
    xr, yr = map_to_robot(pts[:, 0], pts[:, 1], *robot_pose)
    opt = robot_to_optical(np.stack([xr, yr, pts[:, 2]], axis=1), info)
    depth = opt[:, 2]
    hips_depth = 0.5 * (depth[LEFT_HIP] + depth[RIGHT_HIP])
    front = depth > 1e-3
    safe = np.where(front, depth, 1.0)
    u = info.fx * opt[:, 0] / safe + info.cx
    v = info.fy * opt[:, 1] / safe + info.cy
    x = np.clip(u / info.width, -5.0, 5.0)
    y = np.clip(v / info.height, -5.0, 5.0)
    z = np.clip((depth - hips_depth) * info.fx / (max(hips_depth, 1e-3) * info.width), -5.0, 5.0)
    inside = front & (u >= 0) & (u < info.width) & (v >= 0) & (v < info.height)
    vis = np.where(inside, 1.0, 0.0)
    points = np.column_stack([x, y, z, vis]).astype(float).tolist()
    return PoseLandmarks(human=human, points=points, width=info.width, height=info.height, source="sim", stamp=stamp)


def human_landmarks(pose: PoseDef | str, x_m: float, y_m: float, heading_rad: float,
                    robot_pose: tuple[float, float, float], info: CameraInfo, *, shape: BodyShape = BodyShape(),
                    human: str = "human", stamp: float = 0.0) -> PoseLandmarks:
    """Landmarks of a person in a named pose standing at (x, y, heading) as seen by a robot's camera.

    >>> from shared.camera import intrinsics_from_fov
    >>> info = intrinsics_from_fov(640, 480, 69.0, mount_height_m=0.9, tilt_down_rad=0.1)
    >>> lm = human_landmarks("neutral", 3.0, 0.0, math.pi, (0.0, 0.0, 0.0), info)
    >>> len(lm.points), lm.points[LEFT_SHOULDER][0] > lm.points[RIGHT_SHOULDER][0]  # facing us: left is on the right
    (33, True)
    """
    if isinstance(pose, str):
        pose = POSES[pose]
    pts = place_in_map(skeleton_3d(pose, shape), x_m, y_m, heading_rad)
    return project_landmarks(pts, robot_pose, info, human=human, stamp=stamp)


def landmarks_to_optical(points: np.ndarray, info: CameraInfo, hips_depth_m: float) -> np.ndarray:
    """Invert the landmark convention: (33, >=3) normalised landmarks -> (33, 3) optical-frame points [m].

    ``hips_depth_m`` is the optical depth of the hips' mid-point (from
    :func:`estimate_hip_depth`, or a depth image).
    """
    lm = np.asarray(points, dtype=float)
    depth = hips_depth_m + lm[:, 2] * info.width * hips_depth_m / info.fx
    u = lm[:, 0] * info.width
    v = lm[:, 1] * info.height
    return np.stack([(u - info.cx) * depth / info.fx, (v - info.cy) * depth / info.fy, depth], axis=1)


def estimate_hip_depth(points: np.ndarray, info: CameraInfo, shape: BodyShape = BodyShape(),
                       min_visibility: float = 0.5) -> tuple[float, str]:
    """Optical depth [m] of the hips' mid-point from one landmark set, and how it was found.

    Tries, in order: the feet on the floor (ankles' mid-point ray meets the
    floor at ankle height), the torso's image length (hips to shoulders), the
    shoulder width (3D, so it does not shrink when the person turns).
    Returns ``(nan, "none")`` when nothing usable is visible.
    """
    lm = np.asarray(points, dtype=float)
    vis = lm[:, 3]
    w, h = info.width, info.height
    if vis[LEFT_ANKLE] >= min_visibility and vis[RIGHT_ANKLE] >= min_visibility:
        u = 0.5 * (lm[LEFT_ANKLE, 0] + lm[RIGHT_ANKLE, 0]) * w
        v = 0.5 * (lm[LEFT_ANKLE, 1] + lm[RIGHT_ANKLE, 1]) * h
        ray = optical_to_robot(np.array([[(u - info.cx) / info.fx, (v - info.cy) / info.fy, 1.0]]), info)[0]
        origin = camera_origin(info)
        d = ray - origin
        if d[2] < -1e-6:
            s = (shape.ankle_z_m - origin[2]) / d[2]
            foot = origin + s * d
            hips = np.array([[foot[0], foot[1], shape.hip_z_m]])
            depth = float(robot_to_optical(hips, info)[0, 2])
            if depth > 0.1:
                return depth, "feet"
    shoulders_ok = vis[LEFT_SHOULDER] >= min_visibility and vis[RIGHT_SHOULDER] >= min_visibility
    hips_ok = vis[LEFT_HIP] >= min_visibility and vis[RIGHT_HIP] >= min_visibility
    if shoulders_ok and hips_ok:
        sh = 0.5 * (lm[LEFT_SHOULDER, :2] + lm[RIGHT_SHOULDER, :2]) * (w, h)
        hp = 0.5 * (lm[LEFT_HIP, :2] + lm[RIGHT_HIP, :2]) * (w, h)
        torso_px = float(np.linalg.norm(sh - hp))
        if torso_px > 2.0:
            return info.fy * shape.torso_m / torso_px, "torso"
    if shoulders_ok:
        d = (lm[LEFT_SHOULDER, :3] - lm[RIGHT_SHOULDER, :3]) * (w, h, w)
        width_px = float(np.linalg.norm(d))
        if width_px > 2.0:
            return info.fx * shape.shoulder_width_m / width_px, "shoulders"
    return math.nan, "none"
