"""Every message that travels over zenoh, as a typed dataclass.

Each message is encoded with msgpack as a map that carries the type name
(``_t``), the schema version (``_v``), a sequence number (``seq``) and a
stamp (``stamp``, seconds of *sim or sensor* time, never the wall clock of
the receiver). Decoding checks the type, every field's type and shape, that
floats are finite (unless a field explicitly allows NaN), and value ranges.
Anything wrong raises :class:`MessageError` and nothing else, so a service
can catch exactly one exception type and carry on.

Examples
--------
>>> msg = CmdVel(linear=0.1, angular=-0.2, seq=3, stamp=1.5)
>>> decode(encode(msg), CmdVel) == msg
True
>>> decode(b"not msgpack", CmdVel)
Traceback (most recent call last):
...
shared.messages.MessageError: CmdVel: payload is not a msgpack map
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, ClassVar, TypeVar

import msgpack
import numpy as np

from shared.message_checks import Misfit, message_checker
from shared.vocabulary import CLASSIFIER_OUTPUTS, HUMAN_COMMANDS

# Every field is required on the wire, so any change to a message's fields bumps this: a peer on another
# version is then rejected with one clear line instead of a missing-field error per message.
# 2: Classification.reason.
SCHEMA_VERSION = 2

#: Largest image we accept: 4K RGB. Anything bigger is a bug or an attack.
MAX_IMAGE_BYTES = 3840 * 2160 * 3
#: Physical sanity bound on positions [m]; no robot works 10 km from its origin.
MAX_ABS_POSITION_M = 10_000.0

T = TypeVar("T", bound="Message")


class MessageError(ValueError):
    """A payload that cannot be decoded into the expected message type."""


@dataclass
class Message:
    """Fields every message carries."""

    seq: int = 0  # sequence number, per publisher
    stamp: float = 0.0  # [s] sim/sensor time the content refers to

    #: Fields whose floats may be NaN (meaning "unknown").
    nan_ok: ClassVar[frozenset[str]] = frozenset()

    def validate(self) -> None:
        """Type-specific range checks; raise MessageError on violation."""
        if self.seq < 0:
            raise MessageError(f"{type(self).__name__}: seq must be >= 0")
        if self.stamp < 0:
            raise MessageError(f"{type(self).__name__}: stamp must be >= 0")


_REGISTRY: dict[str, type[Message]] = {}


def message(cls: type[T]) -> type[T]:
    """Class decorator: make a dataclass message and register it by name."""
    cls = dataclass(cls)
    _REGISTRY[cls.__name__] = cls
    return cls


def _require(cond: bool, cls_name: str, text: str) -> None:
    if not cond:
        raise MessageError(f"{cls_name}: {text}")


# --------------------------------------------------------------------------
# Message types
# --------------------------------------------------------------------------


@message
class Image(Message):
    """A raw image. RGB is ``rgb8`` (H, W, 3) uint8; depth is ``depth_mm``
    (H, W) uint16 millimetres, 0 meaning no reading."""

    encoding: str = "rgb8"
    shape: list[int] = field(default_factory=list)
    dtype: str = "uint8"
    data: bytes = b""
    frame_seq: int = 0  # camera frame counter; RGB and depth of one frame share it

    ENCODINGS: ClassVar[dict[str, tuple[str, int]]] = {"rgb8": ("uint8", 3), "depth_mm": ("uint16", 2)}

    def validate(self) -> None:
        super().validate()
        name = type(self).__name__
        _require(self.encoding in self.ENCODINGS, name, f"unknown encoding {self.encoding!r}")
        dtype, ndim = self.ENCODINGS[self.encoding]
        _require(self.dtype == dtype, name, f"{self.encoding} needs dtype {dtype}, got {self.dtype!r}")
        _require(len(self.shape) == ndim, name, f"{self.encoding} needs {ndim} dims, got {self.shape}")
        _require(all(0 < s <= 8192 for s in self.shape), name, f"bad shape {self.shape}")
        if ndim == 3:
            _require(self.shape[2] == 3, name, "rgb8 needs 3 channels")
        nbytes = int(np.prod(self.shape)) * np.dtype(dtype).itemsize
        _require(nbytes <= MAX_IMAGE_BYTES, name, "image too large")
        _require(len(self.data) == nbytes, name, f"data has {len(self.data)} bytes, shape needs {nbytes}")

    @classmethod
    def from_array(cls, array: np.ndarray, encoding: str, **kw: Any) -> Image:
        dtype, _ = cls.ENCODINGS[encoding]
        array = np.ascontiguousarray(array, dtype=dtype)
        return cls(encoding=encoding, shape=list(array.shape), dtype=dtype, data=array.tobytes(), **kw)

    def to_array(self) -> np.ndarray:
        return np.frombuffer(self.data, dtype=self.dtype).reshape(self.shape)


@message
class CameraInfo(Message):
    """Pinhole intrinsics and the camera's mounting on its robot."""

    width: int = 640
    height: int = 480
    fx: float = 0.0  # [px]
    fy: float = 0.0  # [px]
    cx: float = 0.0  # [px]
    cy: float = 0.0  # [px]
    mount_height_m: float = 0.0  # [m] optical centre above the floor
    tilt_down_rad: float = 0.0  # [rad] pitch below horizontal, positive looks down
    mount_x_m: float = 0.0  # [m] forward offset from the robot centre
    has_depth: bool = False

    def validate(self) -> None:
        super().validate()
        name = type(self).__name__
        _require(0 < self.width <= 8192 and 0 < self.height <= 8192, name, "bad image size")
        _require(self.fx > 0 and self.fy > 0, name, "focal lengths must be > 0")
        _require(0 <= self.cx <= self.width and 0 <= self.cy <= self.height, name, "principal point off image")
        _require(0 <= self.mount_height_m < 5, name, "mount height out of range")
        _require(abs(self.tilt_down_rad) < math.pi / 2, name, "tilt out of range")


@message
class CmdVel(Message):
    """A velocity command for a differential-drive base."""

    linear: float = 0.0  # [m/s] forward
    angular: float = 0.0  # [rad/s] counter-clockwise
    #: An emergency stop: the base brakes at its emergency deceleration (>= 3.5 m/s^2, so that
    #: 0.7 m/s stops within 0.2 s) instead of its normal limits; linear and angular are then 0.
    emergency: bool = False

    def validate(self) -> None:
        super().validate()
        _require(not self.emergency or (self.linear == 0.0 and self.angular == 0.0), "CmdVel",
                 "an emergency stop must command zero velocity")
        # Values beyond the robot's limits are clamped by the base; values
        # beyond any plausible robot are garbage and rejected.
        _require(abs(self.linear) <= 10.0, "CmdVel", f"linear {self.linear} m/s is not plausible")
        _require(abs(self.angular) <= 20.0, "CmdVel", f"angular {self.angular} rad/s is not plausible")


@message
class Odometry(Message):
    """Wheel odometry of one robot, in its own odom frame (starts at 0,0,0)."""

    x: float = 0.0  # [m]
    y: float = 0.0  # [m]
    yaw: float = 0.0  # [rad]
    linear: float = 0.0  # [m/s]
    angular: float = 0.0  # [rad/s]

    def validate(self) -> None:
        super().validate()
        _require(abs(self.x) < MAX_ABS_POSITION_M and abs(self.y) < MAX_ABS_POSITION_M, "Odometry",
                 "position out of range")


@message
class LaserScan(Message):
    """A planar range scan in the robot's frame (``sensor_msgs/LaserScan``'s core fields).

    Beam ``i`` points ``angle_min_rad + i * angle_increment_rad`` from the robot's heading (left positive);
    its range is measured from the robot's centre. 0 means no return (nothing within ``range_max_m``).
    """

    angle_min_rad: float = 0.0  # [rad]
    angle_increment_rad: float = 0.0  # [rad]
    range_min_m: float = 0.0  # [m]
    range_max_m: float = 0.0  # [m]
    ranges: list[float] = field(default_factory=list)  # [m]

    def validate(self) -> None:
        super().validate()
        n = len(self.ranges)
        _require(0 < n <= 4096, "LaserScan", f"{n} beams (1..4096)")
        _require(0.0 < self.angle_increment_rad and n * self.angle_increment_rad <= 2 * math.pi + 1e-6,
                 "LaserScan", "beams must span at most one turn with a positive increment")
        _require(abs(self.angle_min_rad) <= 2 * math.pi, "LaserScan", "angle_min out of range")
        _require(0.0 <= self.range_min_m < self.range_max_m <= 100.0, "LaserScan", "range limits out of order")
        r = np.asarray(self.ranges)  # numbers give a numeric 1-D array; a string or a nested list does not
        _require(r.ndim == 1 and r.dtype.kind in "biuf" and bool(np.isfinite(r).all())
                 and bool(((r >= 0.0) & (r <= 1.5 * self.range_max_m)).all()),
                 "LaserScan", "ranges must be finite, >= 0 and within range_max")


@message
class Pose2D(Message):
    """A pose in the map frame (ground truth on ``sim/`` keys, or a robot's belief)."""

    x: float = 0.0  # [m]
    y: float = 0.0  # [m]
    yaw: float = 0.0  # [rad]
    name: str = ""

    def validate(self) -> None:
        super().validate()
        _require(abs(self.x) < MAX_ABS_POSITION_M and abs(self.y) < MAX_ABS_POSITION_M, "Pose2D",
                 "position out of range")


@message
class SimPoses(Message):
    """Ground-truth poses of every body in the world. Evaluation only."""

    poses: list[Pose2D] = field(default_factory=list)


@message
class Clock(Message):
    """The simulator's clock; ``stamp`` is the sim time."""

    real_time_factor: float = 1.0  # sim seconds per wall second (0 = as fast as possible)


@message
class Box(Message):
    """One detection (or ground-truth box) in pixel coordinates."""

    label: str = ""
    score: float = 1.0
    x1: float = 0.0  # [px]
    y1: float = 0.0  # [px]
    x2: float = 0.0  # [px]
    y2: float = 0.0  # [px]
    track_id: int = -1

    def validate(self) -> None:
        super().validate()
        _require(0.0 <= self.score <= 1.0, "Box", f"score {self.score} not in [0, 1]")
        _require(self.x2 >= self.x1 and self.y2 >= self.y1, "Box", "box corners out of order")
        _require(max(abs(self.x1), abs(self.x2), abs(self.y1), abs(self.y2)) < 1e5, "Box",
                 "box coordinates out of range")


@message
class Detections(Message):
    """Detector output for one camera frame."""

    frame_seq: int = 0
    frame_stamp: float = 0.0  # [s] stamp of the source frame
    width: int = 0
    height: int = 0
    boxes: list[Box] = field(default_factory=list)
    worker: str = ""


@message
class TrackEstimate(Message):
    """A Kalman-filtered position of a watched target on the observer's ground plane."""

    label: str = ""
    x: float = 0.0  # [m] forward of the observer
    y: float = 0.0  # [m] left of the observer
    vx: float = 0.0  # [m/s]
    vy: float = 0.0  # [m/s]
    covariance: list[float] = field(default_factory=lambda: [0.0] * 16)  # 4x4 row-major, state (x, y, vx, vy)
    map_x: float = math.nan  # [m] NaN when the observer has no map pose
    map_y: float = math.nan  # [m]
    range_m: float = 0.0  # [m] measured camera-to-target distance
    valid: bool = True  # False while coasting without measurements

    nan_ok: ClassVar[frozenset[str]] = frozenset({"map_x", "map_y"})

    def validate(self) -> None:
        super().validate()
        _require(len(self.covariance) == 16, "TrackEstimate", "covariance must have 16 entries")


@message
class GestureTrace(Message):
    """One segmented gesture: the watched robot's top-view path, observer frame."""

    t: list[float] = field(default_factory=list)  # [s]
    x: list[float] = field(default_factory=list)  # [m]
    y: list[float] = field(default_factory=list)  # [m]
    t_start: float = 0.0  # [s]
    t_end: float = 0.0  # [s]
    observer_x: float = math.nan  # [m] observer's map pose when the gesture ended, NaN if unknown
    observer_y: float = math.nan
    observer_yaw: float = math.nan  # [rad]

    nan_ok: ClassVar[frozenset[str]] = frozenset({"observer_x", "observer_y", "observer_yaw"})

    @property
    def duration_s(self) -> float:
        return self.t_end - self.t_start

    def validate(self) -> None:
        super().validate()
        _require(len(self.t) == len(self.x) == len(self.y), "GestureTrace", "t, x and y differ in length")
        _require(self.t_end >= self.t_start, "GestureTrace", "t_end before t_start")
        _require(all(b >= a for a, b in zip(self.t, self.t[1:], strict=False)), "GestureTrace", "t is not sorted")
        _require(all(abs(v) < MAX_ABS_POSITION_M for v in self.x + self.y), "GestureTrace", "point out of range")


@message
class Classification(Message):
    """The shape of one gesture trace, with the trace itself for the decoder."""

    shape: str = "unknown"  # one of shared.vocabulary.CLASSIFIER_OUTPUTS
    confidence: float = 0.0
    extent: float = 0.0
    method: str = "robust"
    trace: GestureTrace = field(default_factory=GestureTrace)
    reason: str = ""  # why the shape is unknown (the classifier's words), so a robot's state can say it

    def validate(self) -> None:
        super().validate()
        _require(self.shape in CLASSIFIER_OUTPUTS, "Classification",
                 f"shape {self.shape!r} not one of {CLASSIFIER_OUTPUTS}")
        _require(0.0 <= self.confidence <= 1.0, "Classification", "confidence not in [0, 1]")
        self.trace.validate()


@message
class Goal(Message):
    """A navigation goal in the map frame, decoded from a triangle gesture."""

    x: float = 0.0  # [m]
    y: float = 0.0  # [m]
    r_m: float = 0.0  # [m] decoded distance
    theta_rad: float = 0.0  # [rad] decoded direction, observer frame
    code: str = "paper"
    duration_s: float = 0.0  # [s] measured gesture duration

    def validate(self) -> None:
        super().validate()
        _require(abs(self.x) < MAX_ABS_POSITION_M and abs(self.y) < MAX_ABS_POSITION_M, "Goal", "goal out of range")
        _require(0 <= self.r_m < 1000, "Goal", "distance out of range")


LANDMARK_COUNT = 33  # MediaPipe BlazePose


@message
class PoseLandmarks(Message):
    """33 MediaPipe-format landmarks: normalised image x, y, relative z, visibility."""

    human: str = ""
    points: list[list[float]] = field(default_factory=list)  # 33 x [x, y, z, visibility]
    width: int = 640
    height: int = 480
    source: str = "sim"

    def validate(self) -> None:
        super().validate()
        _require(len(self.points) == LANDMARK_COUNT, "PoseLandmarks",
                 f"needs {LANDMARK_COUNT} points, got {len(self.points)}")
        _require(all(len(p) == 4 for p in self.points), "PoseLandmarks", "each point needs 4 values")
        _require(all(0.0 <= p[3] <= 1.0 for p in self.points), "PoseLandmarks", "visibility not in [0, 1]")
        _require(all(abs(v) < 100 for p in self.points for v in p[:3]), "PoseLandmarks", "coordinate out of range")


@message
class HumanCommand(Message):
    """A debounced command read from a human's body pose."""

    command: str = "none"  # one of shared.vocabulary.HUMAN_COMMANDS
    confidence: float = 0.0
    human: str = ""
    human_x: float = math.nan  # [m] map frame, NaN if unknown
    human_y: float = math.nan
    target_x: float = math.nan  # [m] map target for go_to
    target_y: float = math.nan
    package: int = 0  # 1-3 for "package", else 0

    nan_ok: ClassVar[frozenset[str]] = frozenset({"human_x", "human_y", "target_x", "target_y"})

    def validate(self) -> None:
        super().validate()
        _require(self.command in HUMAN_COMMANDS, "HumanCommand",
                 f"command {self.command!r} not one of {HUMAN_COMMANDS}")
        _require(0.0 <= self.confidence <= 1.0, "HumanCommand", "confidence not in [0, 1]")
        _require(0 <= self.package <= 3, "HumanCommand", "package must be 0-3")


@message
class BehaviourState(Message):
    """The explicit behaviour state of one robot."""

    state: str = "idle"
    detail: str = ""

    STATES: ClassVar[tuple[str, ...]] = (
        "idle", "watching", "receiving_gesture", "going_to_goal",
        "following_messenger", "following_human", "stopped",
        # messenger-side states
        "approaching", "drawing",
    )

    def validate(self) -> None:
        super().validate()
        _require(self.state in self.STATES, "BehaviourState", f"unknown state {self.state!r}")


@message
class GestureProgress(Message):
    """The messenger's progress while drawing a shape."""

    shape: str = ""
    phase: str = ""
    fraction: float = 0.0
    done: bool = False
    aborted: bool = False


@message
class Collision(Message):
    """A physical contact reported by the simulator."""

    a: str = ""
    b: str = ""
    impulse: float = 0.0


@message
class HumanControl(Message):
    """Sim only: move or re-pose a simulated human now (the demo acts as the human through it).

    Empty ``body`` keeps the pose; NaN ``x``/``y``/``heading_rad`` keep those.
    """

    human: str = ""
    body: str = ""
    x: float = math.nan  # [m] map frame: walk there at ``walk_speed_m_s``
    y: float = math.nan
    heading_rad: float = math.nan
    walk_speed_m_s: float = 0.8  # [m/s]

    nan_ok: ClassVar[frozenset[str]] = frozenset({"x", "y", "heading_rad"})

    def validate(self) -> None:
        super().validate()
        _require(bool(self.human), "HumanControl", "human must be named")
        _require(0.0 < self.walk_speed_m_s <= 3.0, "HumanControl", "walk speed out of range")
        for v in (self.x, self.y):
            _require(math.isnan(v) or abs(v) < MAX_ABS_POSITION_M, "HumanControl", "position out of range")


@message
class ServiceStatus(Message):
    """Periodic health of one running service."""

    robot: str = ""
    service: str = ""
    worker: str = ""
    processed: int = 0
    rejected: dict[str, int] = field(default_factory=dict)
    uptime_s: float = 0.0


# --------------------------------------------------------------------------
# Codec
# --------------------------------------------------------------------------


_PLAIN_TYPES = frozenset({float, int, str, bool, bytes, type(None)})  # msgpack packs these as they are


def _to_plain(value: Any) -> Any:
    if isinstance(value, Message):
        return {f.name: _to_plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, (list, tuple)):
        if _PLAIN_TYPES.issuperset(map(type, value)):  # a scan's ranges, a trace: no recursion per item
            return list(value)
        return [_to_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _to_plain(v) for k, v in value.items()}
    if isinstance(value, np.generic):
        return value.item()
    return value


def encode(msg: Message) -> bytes:
    """Serialise a message (validating it first, so we never send garbage)."""
    msg.validate()
    body = _to_plain(msg)
    body["_t"] = type(msg).__name__
    body["_v"] = SCHEMA_VERSION
    return msgpack.packb(body, use_bin_type=True)


def _from_plain(body: Any, cls: type[T], where: str) -> T:
    try:
        return message_checker(cls)(body)
    except Misfit as misfit:
        raise MessageError(f"{where}{''.join(reversed(misfit.path))}: {misfit.text}") from None


def _unpack(payload: bytes | bytearray | memoryview, name: str) -> dict:
    try:
        body = msgpack.unpackb(bytes(payload), raw=False, strict_map_key=True)
    except Exception as exc:  # msgpack raises several unrelated types
        raise MessageError(f"{name}: payload is not a msgpack map") from exc
    if not isinstance(body, dict):
        raise MessageError(f"{name}: payload is not a msgpack map")
    return body


def decode(payload: bytes | bytearray | memoryview, cls: type[T]) -> T:
    """Parse and validate a payload as ``cls``; raise only MessageError."""
    name = cls.__name__
    body = _unpack(payload, name)
    if body.get("_t") != name:
        raise MessageError(f"{name}: payload is a {body.get('_t')!r}")
    return _checked(body, cls)


def decode_any(payload: bytes | bytearray | memoryview) -> Message:
    """Parse and validate a payload as whatever message type it names (its ``_t``), unpacking it once
    (a recorder takes every key of a domain); raise only MessageError."""
    body = _unpack(payload, "message")
    cls = _REGISTRY.get(body.get("_t"))
    if cls is None:
        raise MessageError(f"payload names no known message type ({body.get('_t')!r})")
    return _checked(body, cls)


def _checked(body: dict, cls: type[T]) -> T:
    name = cls.__name__
    if body.get("_v") != SCHEMA_VERSION:
        raise MessageError(f"{name}: schema version {body.get('_v')!r}, expected {SCHEMA_VERSION}")
    try:
        return _from_plain(body, cls, name)
    except MessageError:
        raise
    except Exception as exc:  # a validate() tripping on a value we did not foresee
        raise MessageError(f"{name}: {exc}") from exc


def message_types() -> dict[str, type[Message]]:
    """All registered message classes by name."""
    return dict(_REGISTRY)
