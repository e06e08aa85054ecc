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
    classify_frame,
    pointing_target,
    station_tolerance_deg,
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
    # A held point whose target is unclear (two stations about as near the combined ray, or its one station
    # near the edge of the ray's reach; see target_is_clear) is not read until she has pointed this long [s];
    # the debouncer repeats the held pose once a second, each time with more frames. Then the best target is
    # taken.
    unclear_wait_s: float = 2.5
    # two stations are told apart when their angles off the ray differ by this much [deg] plus twice the
    # heading's standard error
    station_margin_deg: float = 3.0


@dataclass
class FrameGeometry:
    """Where one frame puts the person and her pointing ray (map frame, NaN if unknown); the target is chosen
    from the rays of all her pointing's frames (:func:`held_ray`)."""

    human_x: float = math.nan  # [m]
    human_y: float = math.nan  # [m]
    hips_depth_m: float = math.nan  # [m] optical depth of the hips
    depth_method: str = "none"  # feet | torso | shoulders | none
    ray_origin: np.ndarray | None = None  # (3,) map frame [m], shoulder
    ray_direction: np.ndarray | None = None  # (3,) shoulder -> wrist


def locate(points: np.ndarray, frame: FrameResult, info: CameraInfo | None,
           robot_pose: tuple[float, float, float] | None, params: ReaderParams = ReaderParams()) -> FrameGeometry:
    """The person's map position and (for go_to) her pointing ray, from one frame.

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
    return geo


def _has_ray(g) -> bool:
    return (g is not None and g.ray_origin is not None and g.ray_direction is not None
            and bool(np.all(np.isfinite(g.ray_origin)) and np.all(np.isfinite(g.ray_direction)))
            and math.hypot(g.ray_direction[0], g.ray_direction[1]) > 1e-9)


def held_ray(geometries) -> tuple[np.ndarray, np.ndarray, float] | None:
    """One pointing ray (map-frame origin, unit direction, heading's standard error [rad]) from frames' rays.

    Each frame's ray is only as good as its landmarks' depths (a few centimetres of noise at the wrist turn
    its heading by several degrees), so the frames are combined before a target is chosen: the median
    origin, the mean of the frames' horizontal unit headings and the median dip below the horizon. The
    standard error is the headings' circular standard deviation over the root of their number. None when
    no frame had a ray.

    >>> import math
    >>> geos = [FrameGeometry(ray_origin=np.array([0.0, 0.0, 1.4]),
    ...                       ray_direction=np.array([math.cos(a), math.sin(a), -0.36])) for a in (-0.1, 0.0, 0.1)]
    >>> origin, direction, se = held_ray(geos)
    >>> [round(float(v), 2) for v in direction], round(math.degrees(se), 1)
    ([0.94, 0.0, -0.34], 2.7)
    """
    rays = [(g.ray_origin, g.ray_direction) for g in geometries if _has_ray(g)]
    if not rays:
        return None
    origins = np.array([o for o, _ in rays], dtype=float)
    d = np.array([r for _, r in rays], dtype=float)
    horizontal = np.hypot(d[:, 0], d[:, 1])
    mean_y, mean_x = float(np.mean(d[:, 1] / horizontal)), float(np.mean(d[:, 0] / horizontal))
    heading = math.atan2(mean_y, mean_x)
    spread = math.sqrt(max(0.0, -2.0 * math.log(max(math.hypot(mean_x, mean_y), 1e-12))))  # circular std [rad]
    se = spread / math.sqrt(len(rays))
    if d.shape[1] == 2:
        return np.median(origins, axis=0), np.array([math.cos(heading), math.sin(heading)]), se
    dip = float(np.median(np.arctan2(-d[:, 2], horizontal)))  # [rad] below the horizon
    direction = np.array([math.cos(heading) * math.cos(dip), math.sin(heading) * math.cos(dip), -math.sin(dip)])
    return np.median(origins, axis=0), direction, se


def target_is_clear(origin, direction, heading_se_rad: float, stations, params: ReaderParams) -> bool:
    """Whether a combined pointing ray picks its target beyond doubt (see :attr:`ReaderParams.unclear_wait_s`).

    Unclear: the two stations nearest the ray (among those the ray could select, each one's
    :func:`~services.pose.vocabulary.station_tolerance_deg` widened by twice the heading's standard error)
    differ in angle by less than ``station_margin_deg`` plus twice the error; or the one station there lies
    within twice the error of its tolerance's edge.

    >>> from services.pose.vocabulary import Station
    >>> stations = [Station("a", 5.0, 0.0), Station("b", 5.0, 0.6)]  # 0 and 6.8 deg from the origin
    >>> target_is_clear((0.0, 0.0), (1.0, 0.0), math.radians(0.5), stations, ReaderParams())
    True
    >>> target_is_clear((0.0, 0.0), (1.0, 0.02), math.radians(2.0), stations, ReaderParams())
    False
    >>> target_is_clear((0.0, 0.0), (1.0, 0.0), math.radians(5.0), stations[:1], ReaderParams())  # one, in line
    True
    """
    se_deg = math.degrees(heading_se_rad)
    heading = math.atan2(direction[1], direction[0])
    near = []  # (angle off the ray [deg], the station's tolerance [deg]) of those within reach
    for st in stations:
        dist = math.hypot(st.x - origin[0], st.y - origin[1])
        if not 1e-6 < dist <= params.pointing.max_range_m:
            continue
        off = abs(math.degrees(math.remainder(math.atan2(st.y - origin[1], st.x - origin[0]) - heading, 2 * math.pi)))
        tolerance = station_tolerance_deg(dist, params.pointing)
        if off <= tolerance + 2.0 * se_deg:
            near.append((off, tolerance))
    near.sort(key=lambda c: c[0] / c[1])
    if not near:
        return True  # no station near: the floor point
    if len(near) == 1:  # one station: clear unless the error could carry the ray out of its reach
        return abs(near[0][0] - near[0][1]) >= 2.0 * se_deg
    return abs(near[1][0] - near[0][0]) >= params.station_margin_deg + 2.0 * se_deg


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
        # this pointing's frames (stamp, side, geometry), kept across the debouncer's restarts (a flickering
        # label restarts its hold, not her pointing): cleared by another command, the other arm or a pause
        self.rays: collections.deque[tuple[float, str, FrameGeometry]] = collections.deque(maxlen=128)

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
        geo = locate(points, frame, info, robot_pose, self.params) if frame.command != "none" else None
        self._keep_ray(landmarks.stamp, frame, geo)
        before = self.debouncer.out_of_order
        held = self.debouncer.update(landmarks.stamp, frame.label, frame.confidence, geo)
        if self.debouncer.out_of_order != before:
            self.counts["stamp went backwards"] += 1
        if held is None:
            return frame, None
        return frame, self._command(held, frame, landmarks)

    def _keep_ray(self, stamp: float, frame: FrameResult, geo: FrameGeometry | None) -> None:
        if self.rays and (stamp < self.rays[-1][0] or stamp - self.rays[-1][0] > self.params.debounce.max_gap_s
                          or (frame.command not in ("go_to", "none"))
                          or (frame.command == "go_to" and frame.pointing != self.rays[-1][1])):
            self.rays.clear()
        if frame.command == "go_to" and _has_ray(geo):
            self.rays.append((stamp, frame.pointing, geo))

    def _command(self, held: Held, frame: FrameResult, landmarks: PoseLandmarks) -> HumanCommand | None:
        positions = np.array([(g.human_x, g.human_y) for g in held.payloads if g is not None],
                             dtype=float).reshape(-1, 2)
        positions = positions[np.all(np.isfinite(positions), axis=1)]
        hx, hy = ((float(np.median(positions[:, 0])), float(np.median(positions[:, 1]))) if len(positions)
                  else (math.nan, math.nan))
        cmd = HumanCommand(command=frame.command, confidence=float(np.clip(held.confidence, 0.0, 1.0)),
                           human=landmarks.human, human_x=hx, human_y=hy, package=frame.package, stamp=landmarks.stamp)
        if frame.command == "go_to":
            with_ray = sum(_has_ray(g) for g in held.payloads)
            ray = held_ray(g for _, _, g in self.rays) if with_ray >= self.params.min_target_fraction * len(
                held.payloads) else None
            target = (PointingTarget() if ray is None
                      else pointing_target(ray[0], ray[1], self.stations, self.params.pointing))
            if target.kind == "none":
                self.counts["go_to without target"] += 1
                return None
            pointed_s = self.rays[-1][0] - self.rays[0][0]
            if (pointed_s < self.params.unclear_wait_s - 1e-9
                    and not target_is_clear(ray[0], ray[1], ray[2], self.stations, self.params)):
                self.counts["go_to target unclear (waiting for more frames)"] += 1
                return None
            cmd.target_x, cmd.target_y = target.x, target.y
        return cmd
