"""The pose service's pure core: landmark sets in, debounced HumanCommands out.

:class:`CommandReader` chains :func:`~services.pose.vocabulary.classify_frame`,
the geometry of :mod:`services.pose.skeleton` (where the person stands, where
the pointing ray goes) and the stamp-driven
:class:`~services.pose.vocabulary.Debouncer`. It holds the state of one
human stream and does no I/O, so it is tested without zenoh.

Examples
--------
>>> import math
>>> from shared.camera import intrinsics_from_fov
>>> from services.pose.skeleton import human_landmarks
>>> info = intrinsics_from_fov(640, 480, 69.0, mount_height_m=1.0)
>>> reader = CommandReader()
>>> out = [reader.update(human_landmarks("stop", 3.0, 0.0, math.pi, (0, 0, 0), info, stamp=0.1 * i),
...                      info, (0.0, 0.0, 0.0))[1] for i in range(7)]
>>> [o.command if o else None for o in out]  # the stop holds 0.2 s, other poses 0.5 s (DebounceParams)
[None, None, 'stop', None, None, None, None]
>>> round(out[2].human_x, 2), round(out[2].human_y, 2)
(3.0, 0.0)
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass, field

import numpy as np

from services.pose.skeleton import BodyShape, estimate_hip_depth, landmarks_to_optical
from services.pose.vocabulary import (
    LEFT_HIP,
    LEFT_SHOULDER,
    LEFT_WRIST,
    RIGHT_HIP,
    RIGHT_SHOULDER,
    RIGHT_WRIST,
    ClassifierParams,
    DebounceParams,
    Debouncer,
    FrameResult,
    Held,
    PointingParams,
    PointingTarget,
    Station,
    classify_frame,
    pointing_target,
)
from shared.camera import optical_to_robot, robot_to_map
from shared.messages import LANDMARK_COUNT, CameraInfo, HumanCommand, PoseLandmarks


@dataclass(frozen=True)
class ReaderParams:
    """All settings of the pose -> command chain."""

    classifier: ClassifierParams = field(default_factory=ClassifierParams)
    debounce: DebounceParams = field(default_factory=DebounceParams)
    pointing: PointingParams = field(default_factory=PointingParams)
    body: BodyShape = field(default_factory=BodyShape)
    min_target_fraction: float = 0.5  # go_to needs a target in at least this fraction of the held frames


@dataclass
class FrameGeometry:
    """Where one frame puts the person and their pointing target (map frame, NaN if unknown)."""

    human_x: float = math.nan  # [m]
    human_y: float = math.nan  # [m]
    hips_depth_m: float = math.nan  # [m] optical depth of the hips
    depth_method: str = "none"  # feet | torso | shoulders | none
    ray_origin: np.ndarray | None = None  # (3,) map frame [m], shoulder
    ray_direction: np.ndarray | None = None  # (3,) shoulder -> wrist
    target: PointingTarget = field(default_factory=PointingTarget)


def locate(points: np.ndarray, frame: FrameResult, info: CameraInfo | None,
           robot_pose: tuple[float, float, float] | None, stations: tuple[Station, ...] = (),
           params: ReaderParams = ReaderParams()) -> FrameGeometry:
    """The person's map position and (for go_to) the pointing target, from one frame.

    Needs the camera geometry (``info``) and the observing robot's map pose;
    without either, everything stays NaN.
    """
    geo = FrameGeometry()
    if info is None or robot_pose is None:
        return geo
    lm = np.asarray(points, dtype=float)
    depth, method = estimate_hip_depth(lm, info, params.body, params.classifier.min_visibility)
    geo.hips_depth_m, geo.depth_method = depth, method
    if not math.isfinite(depth):
        return geo
    robot_pts = optical_to_robot(landmarks_to_optical(lm, info, depth), info)
    mx, my = robot_to_map(robot_pts[:, 0], robot_pts[:, 1], *robot_pose)
    map_pts = np.stack([mx, my, robot_pts[:, 2]], axis=1)
    hips = 0.5 * (map_pts[LEFT_HIP] + map_pts[RIGHT_HIP])
    geo.human_x, geo.human_y = float(hips[0]), float(hips[1])
    if frame.pointing:
        sh, wr = (LEFT_SHOULDER, LEFT_WRIST) if frame.pointing == "left" else (RIGHT_SHOULDER, RIGHT_WRIST)
        geo.ray_origin, geo.ray_direction = map_pts[sh], map_pts[wr] - map_pts[sh]
        geo.target = pointing_target(geo.ray_origin, geo.ray_direction, stations, params.pointing)
    return geo


def _held_target(held: Held, min_fraction: float) -> PointingTarget:
    """One target for a held go_to: the most named station, else the median floor point."""
    targets = [g.target for g in held.payloads if g is not None and g.target.kind != "none"]
    if not held.payloads or len(targets) < min_fraction * len(held.payloads):
        return PointingTarget()
    stations = [t for t in targets if t.kind == "station"]
    if len(stations) * 2 >= len(targets):
        name, _ = collections.Counter(t.station for t in stations).most_common(1)[0]
        return next(t for t in stations if t.station == name)
    floor = np.array([(t.x, t.y) for t in targets if t.kind == "floor"])
    return PointingTarget(kind="floor", x=float(np.median(floor[:, 0])), y=float(np.median(floor[:, 1])))


class CommandReader:
    """Reads debounced commands from one human's landmark stream.

    Parameters
    ----------
    params : ReaderParams
    stations : sequence of Station
        Named places a pointing ray can select.

    Attributes
    ----------
    counts : collections.Counter
        Why frames gave no command (``"go_to without target"``,
        ``"stamp went backwards"``...), for the service's status.
    """

    def __init__(self, params: ReaderParams = ReaderParams(), stations=()) -> None:
        self.params = params
        self.stations = tuple(stations)
        self.debouncer = Debouncer(params.debounce)
        self.counts: collections.Counter[str] = collections.Counter()
        self.last_frame: FrameResult | None = None

    def update(self, landmarks: PoseLandmarks, info: CameraInfo | None = None,
               robot_pose: tuple[float, float, float] | None = None) -> tuple[FrameResult, HumanCommand | None]:
        """Feed one landmark message; return its frame classification and a command when one is due.

        Raises
        ------
        ValueError
            If the message does not hold 33 points of 4 values (the service
            rejects such messages before they get here).
        """
        points = np.asarray(landmarks.points, dtype=float)
        if points.shape != (LANDMARK_COUNT, 4):
            raise ValueError(f"landmarks must be {LANDMARK_COUNT} x 4, got {points.shape}")
        frame = classify_frame(points, self.params.classifier, landmarks.width, landmarks.height)
        self.last_frame = frame
        if info is not None and (info.width, info.height) != (landmarks.width, landmarks.height):
            self.counts["landmark image size differs from camera info"] += 1
            info = None  # the geometry would be wrong: no position, no pointing target
        geo = locate(points, frame, info, robot_pose, self.stations, self.params) if frame.command != "none" else None
        before = self.debouncer.out_of_order
        held = self.debouncer.update(landmarks.stamp, frame.label, frame.confidence, geo)
        if self.debouncer.out_of_order != before:
            self.counts["stamp went backwards"] += 1
        if held is None:
            return frame, None
        return frame, self._command(held, frame, landmarks)

    def _command(self, held: Held, frame: FrameResult, landmarks: PoseLandmarks) -> HumanCommand | None:
        positions = np.array([(g.human_x, g.human_y) for g in held.payloads if g is not None],
                             dtype=float).reshape(-1, 2)
        positions = positions[np.all(np.isfinite(positions), axis=1)]
        hx, hy = ((float(np.median(positions[:, 0])), float(np.median(positions[:, 1]))) if len(positions)
                  else (math.nan, math.nan))
        cmd = HumanCommand(command=frame.command, confidence=float(np.clip(held.confidence, 0.0, 1.0)),
                           human=landmarks.human, human_x=hx, human_y=hy, package=frame.package, stamp=landmarks.stamp)
        if frame.command == "go_to":
            target = _held_target(held, self.params.min_target_fraction)
            if target.kind == "none":
                self.counts["go_to without target"] += 1
                return None
            cmd.target_x, cmd.target_y = target.x, target.y
        return cmd
