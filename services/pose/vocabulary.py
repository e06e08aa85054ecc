"""The human pose vocabulary: named poses, their commands, and pure classification.

As in the paper (sec. 2.1), commands are read from the *upper-body* skeletal
points of MediaPipe's 33-point BlazePose model: shoulders, elbows, wrists and
hips (the face points only give the head position, the legs are never used).

Pose vocabulary
---------------
Each named pose of :data:`POSES` is defined by the direction of each upper
arm (shoulder -> elbow) and forearm (elbow -> wrist) in the *body frame* of
the person (x forward, y to the person's left, z up):

* ``elevation_deg``: angle from straight down; 0 = hanging, 90 = horizontal,
  180 = straight up.
* ``azimuth_deg``: direction of the segment's horizontal part, measured from
  the body's forward axis (0) towards the arm's *own* side (90 = straight out
  sideways, 180 = backwards, negative = across the front of the body). The
  definition is mirror-symmetric, so one ArmAngles value means the same
  motion for either arm.

======================  =====================================================  ====================
pose                    what the person does                                   command
======================  =====================================================  ====================
``neutral``             stands with both arms hanging                          none
``point_left``          points with the straight LEFT arm, other arm down      go_to (ray target)
``point_right``         points with the straight RIGHT arm, other arm down     go_to (ray target)
``follow_messenger``    both straight arms out sideways, horizontal ("T")      follow_messenger
``follow_me``           one straight arm raised above the head, other down     follow_me
``follow_me_left``      (variant of follow_me) with the left arm raised        follow_me
``package_1``           one hand on top of the head, other arm down            package 1
``package_1_left``      (variant of package_1) with the left hand              package 1
``package_2``           both hands on top of the head                          package 2
``package_3``           both hands on the hips, elbows out (akimbo)            package 3
``stop``                both straight arms raised above the head ("V")         stop (emergency)
``stop_crossed``        (variant of stop) forearms crossed in front of chest   stop (emergency)
======================  =====================================================  ====================

"left"/"right" are always the *person's* own sides, as in MediaPipe's
landmark names (``LEFT_WRIST`` is the person's left wrist, which appears on
the *right* of an image of a person facing the camera). Image-normalised y
grows downwards.

Pointing works in any direction (forward, sideways, down to the floor):
point_left/point_right are the canonical examples of one go_to gesture; the
target comes from the ray shoulder -> wrist (:func:`pointing_target`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

# the debounce lives in services.pose.debounce; its names stay importable from here
from services.pose.debounce import DebounceParams, Debouncer, Held  # noqa: F401

# --------------------------------------------------------------------------
# MediaPipe BlazePose landmark indices (33 points)
# --------------------------------------------------------------------------

LANDMARK_NAMES: tuple[str, ...] = (
    "nose", "left_eye_inner", "left_eye", "left_eye_outer", "right_eye_inner", "right_eye", "right_eye_outer",
    "left_ear", "right_ear", "mouth_left", "mouth_right",
    "left_shoulder", "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist",
    "left_pinky", "right_pinky", "left_index", "right_index", "left_thumb", "right_thumb",
    "left_hip", "right_hip", "left_knee", "right_knee", "left_ankle", "right_ankle",
    "left_heel", "right_heel", "left_foot_index", "right_foot_index",
)
LM: dict[str, int] = {name: i for i, name in enumerate(LANDMARK_NAMES)}

NOSE = 0
LEFT_EAR, RIGHT_EAR = 7, 8
LEFT_SHOULDER, RIGHT_SHOULDER = 11, 12
LEFT_ELBOW, RIGHT_ELBOW = 13, 14
LEFT_WRIST, RIGHT_WRIST = 15, 16
LEFT_HIP, RIGHT_HIP = 23, 24
LEFT_ANKLE, RIGHT_ANKLE = 27, 28

#: The upper-body points the classifier reads (paper: "18 skeletal points of the upper body"):
#: nose, eyes, ears, mouth, shoulders, elbows, wrists, hand points and hips.
UPPER_BODY: tuple[int, ...] = tuple(range(0, 25))

#: Pairs drawn as bones of the stick figure (MediaPipe's POSE_CONNECTIONS, without the face mesh).
BONES: tuple[tuple[int, int], ...] = (
    (11, 12), (11, 13), (13, 15), (12, 14), (14, 16),
    (15, 17), (15, 19), (15, 21), (17, 19), (16, 18), (16, 20), (16, 22), (18, 20),
    (11, 23), (12, 24), (23, 24), (23, 25), (25, 27), (24, 26), (26, 28),
    (27, 29), (29, 31), (27, 31), (28, 30), (30, 32), (28, 32),
    (0, 1), (1, 2), (2, 3), (3, 7), (0, 4), (4, 5), (5, 6), (6, 8), (9, 10),
)


# --------------------------------------------------------------------------
# Named poses: canonical joint angles
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class ArmAngles:
    """Directions of one arm's two segments in the body frame (see module docstring).

    All angles in degrees; azimuth is measured towards the arm's own side.
    """

    upper_elevation_deg: float  # [deg] shoulder -> elbow, 0 = hanging, 180 = straight up
    upper_azimuth_deg: float  # [deg] 0 = forward, 90 = out to the arm's own side
    fore_elevation_deg: float  # [deg] elbow -> wrist
    fore_azimuth_deg: float  # [deg]


@dataclass(frozen=True)
class PoseDef:
    """A named pose: both arms' angles, the command it means, and a one-line description."""

    left: ArmAngles  # the person's left arm
    right: ArmAngles  # the person's right arm
    command: str  # one of shared.vocabulary.HUMAN_COMMANDS
    package: int = 0  # 1-3 for command "package"
    description: str = ""


# The simulated humans (sim_bridge/humans.py) make their poses from these arms, so what the simulator shows is
# what this vocabulary reads.
#: Arm hanging relaxed at the side, forearm slightly forward.
ARM_DOWN = ArmAngles(8.0, 90.0, 12.0, 45.0)
#: Straight arm pointing 20 deg below the horizon, 30 deg forward of straight sideways.
ARM_POINT = ArmAngles(70.0, 60.0, 70.0, 60.0)
#: Straight arm out sideways, horizontal.
ARM_SIDE = ArmAngles(90.0, 90.0, 90.0, 90.0)
#: Straight arm raised high, slightly outwards.
ARM_UP = ArmAngles(165.0, 90.0, 170.0, 90.0)
#: Hand laid on the top of the head, elbow raised out to the side (wrist ~3 cm above the head top).
ARM_HAND_ON_HEAD = ArmAngles(145.0, 80.0, 100.0, -90.0)
#: Hand on the waist above the hip, elbow out to the side and a little back (akimbo).
ARM_HAND_ON_HIP = ArmAngles(50.0, 125.0, 45.0, -65.0)
#: Upper arm forward and down, forearm level across the chest: forearms crossed in front of it. These are the
#: angles the simulated humans had before they took their arms from here; the X with the hands raised to the
#: shoulders (40, -25, 120, -69) reads as "unknown" in about 30 % of the package robot's frames at 2.5-3.1 m in
#: the simulator against about 20 % for these, and the demo's stop failed with it.
ARM_CROSSED = ArmAngles(55.0, 0.0, 93.0, -96.0)

POSES: dict[str, PoseDef] = {
    "neutral": PoseDef(ARM_DOWN, ARM_DOWN, "none", 0, "standing, both arms hanging"),
    "point_left": PoseDef(ARM_POINT, ARM_DOWN, "go_to", 0, "left arm straight, pointing at the target"),
    "point_right": PoseDef(ARM_DOWN, ARM_POINT, "go_to", 0, "right arm straight, pointing at the target"),
    "follow_messenger": PoseDef(ARM_SIDE, ARM_SIDE, "follow_messenger", 0, "both arms straight out sideways (T)"),
    "follow_me": PoseDef(ARM_DOWN, ARM_UP, "follow_me", 0, "one straight arm raised above the head"),
    "package_1": PoseDef(ARM_DOWN, ARM_HAND_ON_HEAD, "package", 1, "one hand on top of the head"),
    "package_2": PoseDef(ARM_HAND_ON_HEAD, ARM_HAND_ON_HEAD, "package", 2, "both hands on top of the head"),
    "package_3": PoseDef(ARM_HAND_ON_HIP, ARM_HAND_ON_HIP, "package", 3, "both hands on the hips, elbows out"),
    "stop": PoseDef(ARM_UP, ARM_UP, "stop", 0, "EMERGENCY STOP: both straight arms raised (V)"),
}

#: Other poses that mean the same command as a named one (also recognised, also drawn).
POSE_VARIANTS: dict[str, PoseDef] = {
    "stop_crossed": PoseDef(ARM_CROSSED, ARM_CROSSED, "stop", 0,
                            "EMERGENCY STOP: forearms crossed in front of the chest"),
    "follow_me_left": PoseDef(ARM_UP, ARM_DOWN, "follow_me", 0, "follow me with the left arm raised"),
    "package_1_left": PoseDef(ARM_HAND_ON_HEAD, ARM_DOWN, "package", 1, "package 1 with the left hand on the head"),
}


def all_poses() -> dict[str, PoseDef]:
    """Named poses and their variants, in one dict."""
    return {**POSES, **POSE_VARIANTS}


def pose_label(command: str, package: int = 0) -> str:
    """The display label of a command, e.g. ``package_2``.

    >>> pose_label("package", 2), pose_label("stop")
    ('package_2', 'stop')
    """
    return f"package_{package}" if command == "package" else command


def segment_direction(elevation_deg: float, azimuth_deg: float, side: float) -> tuple[float, float, float]:
    """Unit vector (body frame: x fwd, y left, z up) of a segment; ``side`` = +1 for the left arm, -1 for the right.

    >>> [round(v, 3) + 0.0 for v in segment_direction(90.0, 90.0, -1.0)]  # right arm straight out sideways
    [0.0, -1.0, 0.0]
    """
    el, az = math.radians(elevation_deg), math.radians(azimuth_deg)
    horizontal = math.sin(el)
    return (horizontal * math.cos(az), side * horizontal * math.sin(az), -math.cos(el))



# --------------------------------------------------------------------------
# Per-frame classification
# --------------------------------------------------------------------------

#: Frame labels: the pose labels the classifier can return ("unknown": no usable person / no known pose).
FRAME_LABELS: tuple[str, ...] = (
    "unknown", "neutral", "go_to", "follow_messenger", "follow_me", "package_1", "package_2", "package_3", "stop",
)

#: Arm states read from one arm.
ARM_STATES: tuple[str, ...] = ("unseen", "down", "point", "side", "up", "head", "hip", "cross", "other")


@dataclass(frozen=True)
class ClassifierParams:
    """Thresholds of :func:`classify_frame`. Lengths are in shoulder widths (``sw``), angles in degrees.

    The defaults leave wide margins around every canonical pose of :data:`POSES`
    (see the tests, which add noise and turn the person), so that poses are
    never confused with each other; anything in between is "unknown".
    """

    min_visibility: float = 0.5  # landmarks below this visibility count as not seen
    min_shoulder_px: float = 8.0  # [px] a person smaller than this is too far to read
    straight_ratio: float = 0.85  # |shoulder->wrist| / (upper arm + forearm) at or above: a straight arm
    bent_ratio: float = 0.80  # at or below: a bent arm
    down_max_elev_deg: float = 35.0  # a straight-ish arm hanging within this of straight down
    point_min_elev_deg: float = 45.0  # pointing: straight arm between these elevations
    point_max_elev_deg: float = 125.0
    point_min_az_deg: float = -30.0  # ... and azimuths (0 forward, 90 own side; slightly across is allowed)
    point_max_az_deg: float = 150.0
    side_min_elev_deg: float = 65.0  # "T": straight arm near horizontal ...
    side_max_elev_deg: float = 115.0
    side_min_az_deg: float = 55.0  # ... and out to its own side
    side_max_az_deg: float = 125.0
    up_min_elev_deg: float = 140.0  # raised: straight arm within 40 deg of straight up
    head_top_above_ears_sw: float = 0.4  # [sw] the head top is this far above the ears' mid-point
    head_max_dist_sw: float = 0.6  # [sw] hand on head: wrist this close to the head top
    head_min_elbow_elev_deg: float = 60.0  # ... with the elbow raised at least this much
    hip_max_dist_sw: float = 0.9  # [sw] hand on hip: wrist this close to its own hip ...
    hip_min_elbow_out_sw: float = 0.18  # [sw] ... and the elbow this far out beyond the shoulder
    cross_max_wrist_out_sw: float = 0.1  # [sw] crossed: wrist at most this far out on its own side of the midline ...
    cross_max_fore_az_deg: float = -45.0  # ... the forearm pointing across the body ...
    cross_min_fore_elev_deg: float = 55.0  # ... roughly horizontal ...
    cross_max_fore_elev_deg: float = 145.0
    cross_max_below_shoulder_sw: float = 1.2  # [sw] ... no lower than this below the shoulders
    cross_max_above_shoulder_sw: float = 0.5  # [sw] ... no higher than this above them


@dataclass
class ArmReading:
    """What one arm does in one frame (body frame, own side positive)."""

    state: str = "unseen"
    straightness: float = 0.0  # |shoulder->wrist| / (upper + forearm)
    elevation_deg: float = 0.0  # of shoulder->wrist
    azimuth_deg: float = 0.0  # of shoulder->wrist
    visibility: float = 0.0  # min visibility of shoulder, elbow, wrist


@dataclass
class FrameResult:
    """The classification of one landmark set.

    ``label`` is one of :data:`FRAME_LABELS`; ``command``/``package`` are the
    HumanCommand fields it means; ``pointing`` is "left"/"right" for go_to.
    """

    label: str = "unknown"
    command: str = "none"
    package: int = 0
    confidence: float = 0.0
    pointing: str = ""
    left: ArmReading = field(default_factory=ArmReading)
    right: ArmReading = field(default_factory=ArmReading)
    reason: str = ""


@dataclass
class BodyFrame:
    """The person's body frame estimated from one landmark set, in isotropic pixel units.

    ``origin`` is the shoulders' mid-point; ``axes`` rows are forward, left,
    up; ``sw`` is the shoulder width; ``points`` are all 33 landmarks as
    (x*width, y*height, z*width).
    """

    origin: np.ndarray
    axes: np.ndarray
    sw: float
    points: np.ndarray

    def to_body(self, index_or_point) -> np.ndarray:
        """A landmark (by index) or a point in pixel units -> body coordinates [sw] (fwd, left, up)."""
        p = self.points[index_or_point] if isinstance(index_or_point, (int, np.integer)) else np.asarray(index_or_point)
        return self.axes @ (p - self.origin) / self.sw


def _iso(points: np.ndarray, width: int, height: int) -> np.ndarray:
    """Normalised landmarks -> isotropic pixel units (x*W, y*H, z*W)."""
    return np.asarray(points, dtype=float)[:, :3] * np.array([width, height, width], dtype=float)


def body_frame(points: np.ndarray, width: int = 640, height: int = 480,
               params: ClassifierParams = ClassifierParams()) -> BodyFrame | None:
    """Estimate the body frame from landmarks, or None if the shoulders are not usable.

    Up is hips -> shoulders when the hips are seen, else image-up (an upright
    person). Left is right shoulder -> left shoulder, made orthogonal to up.
    Forward = left x up. Image axes: x right, y down, z away from the camera,
    a right-handed frame, so forward points at the camera for a person facing it.
    """
    lm = np.asarray(points, dtype=float)
    vis = lm[:, 3]
    if min(vis[LEFT_SHOULDER], vis[RIGHT_SHOULDER]) < params.min_visibility:
        return None
    p = _iso(lm, width, height)
    mid_sh = 0.5 * (p[LEFT_SHOULDER] + p[RIGHT_SHOULDER])
    up = np.array([0.0, -1.0, 0.0])
    if min(vis[LEFT_HIP], vis[RIGHT_HIP]) >= params.min_visibility:
        torso = mid_sh - 0.5 * (p[LEFT_HIP] + p[RIGHT_HIP])
        if np.linalg.norm(torso) > 1e-6:
            up = torso / np.linalg.norm(torso)
    across = p[LEFT_SHOULDER] - p[RIGHT_SHOULDER]
    sw = float(np.linalg.norm(across))
    left = across - np.dot(across, up) * up
    if sw < params.min_shoulder_px or np.linalg.norm(left) < 1e-6:
        return None
    left = left / np.linalg.norm(left)
    forward = np.cross(left, up)
    return BodyFrame(origin=mid_sh, axes=np.stack([forward, left, up]), sw=sw, points=p)


def _angles(v: np.ndarray, side: float) -> tuple[float, float]:
    """(elevation, azimuth) [deg] of a body-frame vector, azimuth towards the arm's own side."""
    n = float(np.linalg.norm(v))
    if n < 1e-9:
        return 0.0, 0.0
    elevation = math.degrees(math.acos(max(-1.0, min(1.0, -v[2] / n))))
    azimuth = math.degrees(math.atan2(side * v[1], v[0]))
    return elevation, azimuth


def read_arm(frame: BodyFrame, lm: np.ndarray, side: str, params: ClassifierParams = ClassifierParams()) -> ArmReading:
    """Classify one arm (``side`` = "left" or "right", the person's own) into one of :data:`ARM_STATES`."""
    s = 1.0 if side == "left" else -1.0
    sh, el, wr = ((LEFT_SHOULDER, LEFT_ELBOW, LEFT_WRIST) if side == "left"
                  else (RIGHT_SHOULDER, RIGHT_ELBOW, RIGHT_WRIST))
    hip = LEFT_HIP if side == "left" else RIGHT_HIP
    visibility = float(min(lm[sh, 3], lm[el, 3], lm[wr, 3]))
    if visibility < params.min_visibility:
        return ArmReading(state="unseen", visibility=visibility)
    S, E, W = frame.to_body(sh), frame.to_body(el), frame.to_body(wr)
    upper, whole = E - S, W - S
    length = float(np.linalg.norm(upper) + np.linalg.norm(W - E))
    straightness = float(np.linalg.norm(whole)) / length if length > 1e-9 else 0.0
    elev, az = _angles(whole, s)
    elbow_elev, _ = _angles(upper, s)
    fore_elev, fore_az = _angles(W - E, s)
    reading = ArmReading(straightness=straightness, elevation_deg=elev, azimuth_deg=az, visibility=visibility)
    straight = straightness >= params.straight_ratio
    bent = straightness <= params.bent_ratio

    ears_ok = min(lm[LEFT_EAR, 3], lm[RIGHT_EAR, 3]) >= params.min_visibility
    head = 0.5 * (frame.to_body(LEFT_EAR) + frame.to_body(RIGHT_EAR)) if ears_ok else frame.to_body(NOSE)
    head_top = head + np.array([0.0, 0.0, params.head_top_above_ears_sw])
    own_hip = frame.to_body(hip) if lm[hip, 3] >= params.min_visibility else None
    across = s * W[1]  # [sw] wrist position towards the own side, from the midline; negative = past the midline
    elbow_out = s * E[1] - s * S[1]  # [sw] elbow beyond the shoulder, outwards

    if straight and elev >= params.up_min_elev_deg:
        reading.state = "up"
    elif (bent and np.linalg.norm(W - head_top) <= params.head_max_dist_sw
          and elbow_elev >= params.head_min_elbow_elev_deg):
        reading.state = "head"
    elif (across <= params.cross_max_wrist_out_sw and fore_az <= params.cross_max_fore_az_deg
          and params.cross_min_fore_elev_deg <= fore_elev <= params.cross_max_fore_elev_deg
          and -params.cross_max_below_shoulder_sw <= W[2] - S[2] <= params.cross_max_above_shoulder_sw):
        reading.state = "cross"
    elif (not straight and own_hip is not None and np.linalg.norm(W - own_hip) <= params.hip_max_dist_sw
          and elbow_out >= params.hip_min_elbow_out_sw):
        reading.state = "hip"
    elif straight and (params.side_min_elev_deg <= elev <= params.side_max_elev_deg
                       and params.side_min_az_deg <= az <= params.side_max_az_deg):
        reading.state = "side"
    elif straight and (params.point_min_elev_deg <= elev <= params.point_max_elev_deg
                       and params.point_min_az_deg <= az <= params.point_max_az_deg):
        reading.state = "point"
    elif not bent and elev <= params.down_max_elev_deg:
        reading.state = "down"
    else:
        reading.state = "other"
    return reading


_POINTING = ("point", "side")


def classify_frame(points: np.ndarray, params: ClassifierParams = ClassifierParams(),
                   width: int = 640, height: int = 480) -> FrameResult:
    """Classify one set of 33 landmarks into a pose label (pure, no state).

    Parameters
    ----------
    points : array-like, shape (33, 4)
        MediaPipe-format landmarks: normalised x, y, relative z, visibility.
    params : ClassifierParams
        Thresholds.
    width, height : int
        Image size [px] the landmarks are normalised by (makes x and y isotropic).

    Returns
    -------
    FrameResult
        ``label`` "unknown" when the person is not (fully) seen or the pose is
        none of the vocabulary; "neutral" for both arms down (no command).

    Raises
    ------
    ValueError
        If ``points`` is not 33 x 4.

    Examples
    --------
    >>> from shared.camera import intrinsics_from_fov
    >>> from services.pose.skeleton import human_landmarks
    >>> info = intrinsics_from_fov(640, 480, 69.0, mount_height_m=1.0)
    >>> lm = human_landmarks("stop", 3.0, 0.0, math.pi, (0.0, 0.0, 0.0), info)
    >>> classify_frame(np.array(lm.points)).label
    'stop'
    """
    lm = np.asarray(points, dtype=float)
    if lm.shape != (33, 4):
        raise ValueError(f"landmarks must be 33 x 4, got {lm.shape}")
    frame = body_frame(lm, width, height, params)
    if frame is None:
        return FrameResult(reason="shoulders not seen or person too small")
    left, right = read_arm(frame, lm, "left", params), read_arm(frame, lm, "right", params)
    states = {left.state, right.state}
    pair = (left.state, right.state)
    result = FrameResult(left=left, right=right, confidence=min(left.visibility, right.visibility))
    if "unseen" in states:
        result.reason = "an arm is not seen"
        result.confidence = 0.0
        return result
    label, pointing = "unknown", ""
    if pair in (("up", "up"), ("cross", "cross")):
        label = "stop"
    elif pair == ("side", "side"):
        label = "follow_messenger"
    elif states == {"up", "down"}:
        label = "follow_me"
    elif states == {"head", "down"}:
        label = "package_1"
    elif pair == ("head", "head"):
        label = "package_2"
    elif pair == ("hip", "hip"):
        label = "package_3"
    elif left.state in _POINTING and right.state == "down":
        label, pointing = "go_to", "left"
    elif right.state in _POINTING and left.state == "down":
        label, pointing = "go_to", "right"
    elif pair == ("down", "down"):
        label = "neutral"
    result.label = label
    result.pointing = pointing
    if label.startswith("package_"):
        result.command, result.package = "package", int(label[-1])
    elif label in ("unknown", "neutral"):
        result.command = "none"
    else:
        result.command = label
    if label == "unknown":
        result.reason = f"arms {left.state}/{right.state} are no pose of the vocabulary"
    return result


# --------------------------------------------------------------------------
# Pointing: ray -> map target
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class Station:
    """A named place on the map that a human can point at."""

    name: str
    x: float  # [m] map frame
    y: float  # [m]


@dataclass(frozen=True)
class PointingParams:
    """Settings of :func:`pointing_target`."""

    max_station_angle_deg: float = 15.0  # a station within this (horizontal) angle of the ray is the target
    # [m] how far the observer may misplace her (a camera's depth of her feet): it turns the ray towards a near
    # station by up to atan(position_error_m / distance), so a station that near is allowed that much more angle.
    # ``python -m sim_bridge.checks.pointing_geometry`` on the testbed (development map): p90 0.35 m with her
    # 4.5 m from the messenger (docs/pose/pointing_geometry.json)
    position_error_m: float = 0.35
    max_range_m: float = 20.0  # targets farther than this from the human are not believed
    min_down_deg: float = 3.0  # the ray must dip at least this below the horizon to meet the floor
    prefer_station: bool = True  # snap to a station when one is near the ray, else the floor point wins


@dataclass
class PointingTarget:
    """Where a pointing ray leads: ``kind`` is "station", "floor" or "none"."""

    kind: str = "none"
    x: float = math.nan  # [m] map frame
    y: float = math.nan  # [m]
    station: str = ""
    angle_off_deg: float = math.nan  # [deg] station's horizontal angle from the ray


def station_tolerance_deg(distance_m: float, params: PointingParams = PointingParams()) -> float:
    """How far off the ray [deg, horizontal] a station ``distance_m`` from her may lie and still be its target:
    the arm's own angle plus what misplacing her by ``position_error_m`` turns the ray by at that distance.

    >>> round(station_tolerance_deg(10.0), 1), round(station_tolerance_deg(1.2), 1)
    (17.0, 31.3)
    """
    return params.max_station_angle_deg + math.degrees(math.atan2(params.position_error_m, max(distance_m, 1e-6)))


def pointing_target(origin, direction, stations: list[Station] | tuple[Station, ...] = (),
                    params: PointingParams = PointingParams()) -> PointingTarget:
    """Turn a pointing ray into a map target: the nearest named station to the ray, or its floor point.

    A station is a candidate within :func:`station_tolerance_deg` of the ray (wider for a near one: where she
    stands is known only so well); of several, the one nearest the ray as a share of its tolerance wins.

    Parameters
    ----------
    origin : array-like, (2,) or (3,)
        Ray start in the map frame [m] (the shoulder; z = height above the floor).
        A 2D ray has no height and can only select a station.
    direction : array-like, same length as origin
        Ray direction (shoulder -> wrist); need not be unit length.
    stations : list of Station
        Candidate named places.
    params : PointingParams

    Returns
    -------
    PointingTarget
        ``kind="none"`` when the ray meets neither a station nor the floor within range.

    Examples
    --------
    >>> st = [Station("dock", 5.0, 0.2), Station("shelf", 0.0, 5.0)]
    >>> pointing_target((0.0, 0.0, 1.4), (1.0, 0.0, -0.28), st).station
    'dock'
    >>> t = pointing_target((0.0, 0.0, 1.4), (1.0, 0.0, -0.28))
    >>> t.kind, round(t.x, 2), round(t.y, 2)
    ('floor', 5.0, 0.0)
    >>> pointing_target((0.0, 0.0, 1.4), (1.0, 0.0, 0.5)).kind  # pointing at the sky
    'none'
    """
    o = np.asarray(origin, dtype=float).ravel()
    d = np.asarray(direction, dtype=float).ravel()
    if o.shape != d.shape or o.size not in (2, 3) or not (np.all(np.isfinite(o)) and np.all(np.isfinite(d))):
        return PointingTarget()
    horizontal = float(np.hypot(d[0], d[1]))
    if horizontal < 1e-9:
        return PointingTarget()  # pointing straight up or down: no direction on the map
    heading = math.atan2(d[1], d[0])
    floor = PointingTarget()
    if o.size == 3:
        norm = float(np.linalg.norm(d))
        if -d[2] / norm >= math.sin(math.radians(params.min_down_deg)) and o[2] > 0:
            s = -o[2] / d[2]
            fx, fy = o[0] + s * d[0], o[1] + s * d[1]
            if math.hypot(fx - o[0], fy - o[1]) <= params.max_range_m:
                floor = PointingTarget(kind="floor", x=float(fx), y=float(fy))
    best: PointingTarget | None = None
    best_share = math.inf
    for st in stations:
        dx, dy = st.x - o[0], st.y - o[1]
        dist = math.hypot(dx, dy)
        if dist < 1e-6 or dist > params.max_range_m:
            continue
        rel = math.atan2(dy, dx) - heading
        off = abs(math.degrees(math.atan2(math.sin(rel), math.cos(rel))))
        share = off / station_tolerance_deg(dist, params)  # the station nearest the ray for its distance wins
        if share <= 1.0 and (best is None or share < best_share):
            best, best_share = PointingTarget(kind="station", x=st.x, y=st.y, station=st.name, angle_off_deg=off), share
    if best is not None and (params.prefer_station or floor.kind == "none"):
        return best
    return floor
