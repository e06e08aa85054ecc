"""Simulated humans: named body poses, a 3D skeleton, and the 33 MediaPipe BlazePose landmarks.

Body frame
----------
A person stands at floor point (x, y) [m] of the map, facing ``heading`` [rad]
(counter-clockwise from the map x axis). In the *body frame* x points forward
(where the person looks), y to the person's **left**, z up. "Left" in every
name here is the person's own left, as in MediaPipe.

Joint angles
------------
Each limb segment's direction is given by two angles [deg] (see :func:`limb_direction`),
the same convention as the pose service's vocabulary (``services/pose/vocabulary.py``):

* ``elevation``: 0 hangs straight down, 90 is horizontal, 180 points straight up;
* ``azimuth``: direction of the segment's horizontal part from the body's forward
  axis (0) towards the limb's *own* side (90 = straight out sideways, 180 =
  backwards, negative = across the front of the body).

So ``(90, 90)`` is an arm held out sideways, ``(90, 0)`` pointing ahead,
``(170, 90)`` raised overhead. :class:`PoseAngles` holds the eight segments
(upper arm, forearm, thigh, shin on each side). :data:`POSES` names the poses:
every pose of the pose vocabulary, with its arms taken from it
(``services.pose.vocabulary``: ``neutral``, ``point_left``, ``point_right``,
``follow_messenger``, ``follow_me``, ``follow_me_left``, ``package_1``,
``package_1_left``, ``package_2``, ``package_3``, ``stop``, ``stop_crossed``),
and a few more (``t_pose``, ``both_arms_up``, ``left_arm_up``,
``right_arm_up``, ``point_forward``, ``hands_on_hips``, ``arms_crossed``, ``palm_out``).
Scenario files may also give a pose as a mapping of joint angles.

Landmarks
---------
:func:`human_landmarks_3d` returns the 33 BlazePose landmarks in MediaPipe's index
order (:data:`LANDMARK_NAMES`: 0 nose, 1-3 left eye inner/centre/outer, 4-6 right
eye, 7/8 ears, 9/10 mouth, 11/12 shoulders, 13/14 elbows, 15/16 wrists, 17/18
pinkies, 19/20 index fingers, 21/22 thumbs, 23/24 hips, 25/26 knees, 27/28 ankles,
29/30 heels, 31/32 foot index) as map-frame 3D points [m]. The renderer projects
them into a camera (``sim_bridge.render.project_landmarks``).

Examples
--------
>>> pts = human_landmarks_3d("follow_messenger", x=0.0, y=0.0, heading=0.0)
>>> pts.shape
(33, 3)
>>> bool(pts[15, 1] > 0.6)   # left wrist far out on the person's left (+y when facing +x)
True
>>> pts = human_landmarks_3d("point_left", x=0.0, y=0.0, heading=0.0)
>>> bool(abs(pts[16, 1] + 0.2) < 0.1)   # right wrist hangs by the right hip
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

from services.pose import vocabulary
from shared.bodies import PERSON

LANDMARK_NAMES: tuple[str, ...] = (
    "nose", "left_eye_inner", "left_eye", "left_eye_outer", "right_eye_inner", "right_eye", "right_eye_outer",
    "left_ear", "right_ear", "mouth_left", "mouth_right", "left_shoulder", "right_shoulder", "left_elbow",
    "right_elbow", "left_wrist", "right_wrist", "left_pinky", "right_pinky", "left_index", "right_index",
    "left_thumb", "right_thumb", "left_hip", "right_hip", "left_knee", "right_knee", "left_ankle", "right_ankle",
    "left_heel", "right_heel", "left_foot_index", "right_foot_index",
)
LANDMARK_INDEX = {name: i for i, name in enumerate(LANDMARK_NAMES)}


@dataclass(frozen=True)
class BodyDims:
    """Body measurements [m] of an adult about 1.75 m tall (``shared.bodies.PERSON``; scale with :meth:`scaled`)."""

    hip_z: float = 0.93
    hip_half_width: float = 0.09
    shoulder_z: float = 1.44
    shoulder_half_width: float = 0.18
    head_z: float = 1.63  # head centre
    upper_arm: float = 0.29
    forearm: float = 0.26
    hand: float = 0.08
    thigh: float = 0.43
    shin: float = 0.43
    foot: float = 0.20
    torso_depth: float = 0.22
    collision_radius: float = PERSON.footprint_radius_m  # footprint for physics (what the robots keep clear of)

    def scaled(self, factor: float) -> BodyDims:
        return BodyDims(**{f.name: getattr(self, f.name) * factor for f in fields(self)})


@dataclass(frozen=True)
class PoseAngles:
    """Limb directions [deg] as (elevation, azimuth) pairs; see the module docstring."""

    left_upper: tuple[float, float] = (8.0, 90.0)
    left_fore: tuple[float, float] = (12.0, 45.0)
    right_upper: tuple[float, float] = (8.0, 90.0)
    right_fore: tuple[float, float] = (12.0, 45.0)
    left_thigh: tuple[float, float] = (3.0, 90.0)
    left_shin: tuple[float, float] = (2.0, 90.0)
    right_thigh: tuple[float, float] = (3.0, 90.0)
    right_shin: tuple[float, float] = (2.0, 90.0)

    @classmethod
    def from_mapping(cls, data: dict) -> PoseAngles:
        """Build from ``{"left_upper": [abduct, forward], ...}``; unknown keys raise ValueError."""
        names = {f.name for f in fields(cls)}
        unknown = set(data) - names
        if unknown:
            raise ValueError(f"unknown joint(s) {sorted(unknown)}; expected some of {sorted(names)}")
        values = {}
        for key, val in data.items():
            if not (isinstance(val, (list, tuple)) and len(val) == 2):
                raise ValueError(f"joint {key!r} needs [elevation_deg, azimuth_deg]")
            a, f = float(val[0]), float(val[1])
            if not (math.isfinite(a) and math.isfinite(f)):
                raise ValueError(f"joint {key!r} must be finite")
            values[key] = (a, f)
        return replace(cls(), **values)

    def lerp(self, other: PoseAngles, s: float) -> PoseAngles:
        """Joint-wise linear blend: ``s = 0`` is self, ``1`` is other."""
        s = min(max(float(s), 0.0), 1.0)
        out = {}
        for f in fields(self):
            a, b = getattr(self, f.name), getattr(other, f.name)
            out[f.name] = (a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]))
        return PoseAngles(**out)


_N = PoseAngles()


def _segments(arm: vocabulary.ArmAngles) -> tuple[tuple[float, float], tuple[float, float]]:
    """A pose-vocabulary arm as this module's (upper, fore) pair of (elevation, azimuth) [deg]."""
    return (arm.upper_elevation_deg, arm.upper_azimuth_deg), (arm.fore_elevation_deg, arm.fore_azimuth_deg)


# The pose vocabulary's canonical arms (services/pose/vocabulary.py): the simulated humans make exactly the
# poses the pose service reads.
_DOWN = _segments(vocabulary.ARM_DOWN)
_POINT = _segments(vocabulary.ARM_POINT)
_SIDE = _segments(vocabulary.ARM_SIDE)
_UP = _segments(vocabulary.ARM_UP)
_HEAD = _segments(vocabulary.ARM_HAND_ON_HEAD)
_HIP = _segments(vocabulary.ARM_HAND_ON_HIP)
_CROSS = _segments(vocabulary.ARM_CROSSED)
# Arms the vocabulary has no command for (scripts and detector training only).
_AHEAD = ((90.0, 0.0), (90.0, 0.0))
_PALM = ((80.0, 10.0), (170.0, 30.0))


def _arms(left=_DOWN, right=_DOWN) -> PoseAngles:
    return replace(_N, left_upper=left[0], left_fore=left[1], right_upper=right[0], right_fore=right[1])


POSES: dict[str, PoseAngles] = {
    # every pose of the vocabulary (its POSES and POSE_VARIANTS), under its name
    **{name: _arms(_segments(pose.left), _segments(pose.right)) for name, pose in vocabulary.all_poses().items()},
    # more, for scripts and detector training
    "t_pose": _arms(_SIDE, _SIDE),
    "both_arms_up": _arms(_UP, _UP),
    "left_arm_up": _arms(left=_UP),
    "right_arm_up": _arms(right=_UP),
    "point_left_side": _arms(left=_SIDE),
    "point_right_side": _arms(right=_SIDE),
    "point_forward": _arms(right=_AHEAD),
    "hands_on_hips": _arms(_HIP, _HIP),
    "arms_crossed": _arms(_CROSS, _CROSS),
    "palm_out": _arms(right=_PALM),
}


def pose_angles(pose: str | PoseAngles | dict) -> PoseAngles:
    """Resolve a pose name, a mapping of joint angles, or a PoseAngles; ValueError if unknown."""
    if isinstance(pose, PoseAngles):
        return pose
    if isinstance(pose, dict):
        return PoseAngles.from_mapping(pose)
    if isinstance(pose, str) and pose in POSES:
        return POSES[pose]
    raise ValueError(f"unknown pose {pose!r}; known: {', '.join(sorted(POSES))}")


def limb_direction(elevation_deg: float, azimuth_deg: float, side: float) -> np.ndarray:
    """Unit vector (body frame) of a segment; ``side`` is +1 for the left limbs, -1 for the right."""
    el, az = math.radians(elevation_deg), math.radians(azimuth_deg)
    return np.array([math.sin(el) * math.cos(az), side * math.sin(el) * math.sin(az), -math.cos(el)])


def gait_angles(base: PoseAngles, phase_rad: float, amplitude_deg: float = 22.0) -> PoseAngles:
    """Swing the legs (and arms a little) for walking at gait phase ``phase_rad``."""
    s = math.sin(phase_rad) * amplitude_deg  # > 0: left leg forward

    def seg(angle: float) -> tuple[float, float]:  # signed swing in the sagittal plane
        return (abs(angle), 0.0 if angle >= 0 else 180.0)

    knee_l = max(0.0, math.sin(phase_rad)) * amplitude_deg * 0.8
    knee_r = max(0.0, -math.sin(phase_rad)) * amplitude_deg * 0.8
    return replace(base, left_thigh=seg(s), left_shin=seg(s - knee_l), right_thigh=seg(-s), right_shin=seg(-s - knee_r))


def skeleton_body(pose: str | PoseAngles | dict, dims: BodyDims = BodyDims()) -> dict[str, np.ndarray]:
    """Joint positions in the body frame [m] (x forward, y left, z up, origin on the floor)."""
    a = pose_angles(pose)
    j: dict[str, np.ndarray] = {}
    for side, sgn in (("left", 1.0), ("right", -1.0)):
        sh = np.array([0.0, sgn * dims.shoulder_half_width, dims.shoulder_z])
        el = sh + dims.upper_arm * limb_direction(*getattr(a, f"{side}_upper"), sgn)
        fore = limb_direction(*getattr(a, f"{side}_fore"), sgn)
        wr = el + dims.forearm * fore
        hip = np.array([0.0, sgn * dims.hip_half_width, dims.hip_z])
        kn = hip + dims.thigh * limb_direction(*getattr(a, f"{side}_thigh"), sgn)
        an = kn + dims.shin * limb_direction(*getattr(a, f"{side}_shin"), sgn)
        an[2] = max(an[2], 0.06)
        # hand: fingers along the forearm; the palm's width across it
        across = np.cross(fore, np.array([0.0, 0.0, 1.0]))
        if np.linalg.norm(across) < 0.2:
            across = np.cross(fore, np.array([1.0, 0.0, 0.0]))
        across /= np.linalg.norm(across)
        across *= sgn
        j[f"{side}_shoulder"], j[f"{side}_elbow"], j[f"{side}_wrist"] = sh, el, wr
        j[f"{side}_index"] = wr + dims.hand * fore + 0.025 * across
        j[f"{side}_pinky"] = wr + 0.85 * dims.hand * fore - 0.025 * across
        j[f"{side}_thumb"] = wr + 0.5 * dims.hand * fore + 0.045 * across
        j[f"{side}_hip"], j[f"{side}_knee"], j[f"{side}_ankle"] = hip, kn, an
        j[f"{side}_heel"] = an + np.array([-0.05, 0.0, -0.04])
        j[f"{side}_foot_index"] = an + np.array([dims.foot - 0.05, 0.0, -0.05])
        j[f"{side}_heel"][2] = max(j[f"{side}_heel"][2], 0.01)
        j[f"{side}_foot_index"][2] = max(j[f"{side}_foot_index"][2], 0.01)
    hz = dims.head_z
    j["nose"] = np.array([0.10, 0.0, hz - 0.01])
    for side, sgn in (("left", 1.0), ("right", -1.0)):
        j[f"{side}_eye_inner"] = np.array([0.085, sgn * 0.015, hz + 0.025])
        j[f"{side}_eye"] = np.array([0.085, sgn * 0.032, hz + 0.025])
        j[f"{side}_eye_outer"] = np.array([0.078, sgn * 0.046, hz + 0.025])
        j[f"{side}_ear"] = np.array([0.0, sgn * 0.075, hz + 0.005])
        j[f"mouth_{side}"] = np.array([0.088, sgn * 0.024, hz - 0.055])
    return j


def body_to_map(points_body: np.ndarray, x: float, y: float, heading: float) -> np.ndarray:
    """(N, 3) body-frame points -> map frame for a person at (x, y) facing ``heading``."""
    c, s = math.cos(heading), math.sin(heading)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return np.asarray(points_body, dtype=float) @ rot.T + np.array([x, y, 0.0])


def human_landmarks_3d(pose: str | PoseAngles | dict, x: float, y: float, heading: float,
                       dims: BodyDims = BodyDims()) -> np.ndarray:
    """The 33 BlazePose landmarks of a person, (33, 3) map-frame points [m], MediaPipe index order."""
    joints = skeleton_body(pose, dims)
    body = np.stack([joints[name] for name in LANDMARK_NAMES])
    return body_to_map(body, x, y, heading)


#: Rendered body parts: (name, joint from, joint to, thickness [m] across, depth [m]).
LIMBS: tuple[tuple[str, str, str, float, float], ...] = (
    ("l_upper_arm", "left_shoulder", "left_elbow", 0.09, 0.09),
    ("r_upper_arm", "right_shoulder", "right_elbow", 0.09, 0.09),
    ("l_forearm", "left_elbow", "left_wrist", 0.075, 0.075),
    ("r_forearm", "right_elbow", "right_wrist", 0.075, 0.075),
    ("l_hand", "left_wrist", "left_index", 0.07, 0.035),
    ("r_hand", "right_wrist", "right_index", 0.07, 0.035),
    ("l_thigh", "left_hip", "left_knee", 0.15, 0.15),
    ("r_thigh", "right_hip", "right_knee", 0.15, 0.15),
    ("l_shin", "left_knee", "left_ankle", 0.11, 0.11),
    ("r_shin", "right_knee", "right_ankle", 0.11, 0.11),
    ("l_foot", "left_heel", "left_foot_index", 0.09, 0.07),
    ("r_foot", "right_heel", "right_foot_index", 0.09, 0.07),
)
