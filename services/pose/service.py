"""``waggle pose --robot ID [--backend sim|mediapipe]``: a human's body pose -> debounced commands.

Inputs (robot ``ID``'s domain):

* ``--backend sim`` (default): landmarks rendered by the simulator on
  ``keys.sim_landmarks(ID)``; ``--backend mediapipe``: RGB frames on
  ``keys.rgb(ID)``, run through MediaPipe (needs the ``human`` extra);
* ``keys.detections(ID)`` (``--backend mediapipe``): detect's person boxes; the
  largest is cropped and enlarged for MediaPipe, which on the whole frame needs
  a person near enough to fill it (``python -m services.pose.envelope``);
* ``keys.camera_info(ID)``: the camera geometry (to place the person and the
  pointing ray on the map);
* ``keys.odom(ID)``: the robot's odometry; its map pose is the start pose
  (``--pose X,Y,YAW``) composed with the odometry.

Outputs: ``keys.landmarks(ID)`` (every landmark set it reads) and
``keys.human_command(ID)`` (a :class:`~shared.messages.HumanCommand` when a
pose has held 0.5 s of message stamps, repeated every second while it is held).

Every input is validated: a landmark message with the wrong number of points,
an image that is not rgb8, camera info or odometry that does not decode are
counted in the status (``rejected``) and logged (rate-limited), and never give
a command.
"""

from __future__ import annotations

import argparse
import collections
import math
import sys
from pathlib import Path

import yaml

from services.pose.backends import INSTALL_HINT, MediaPipeBackend, SimBackend, mediapipe_available
from services.pose.reader import CommandReader, ReaderParams
from services.pose.vocabulary import Station
from shared import keys
from shared.localization import OdomOnMap
from shared.messages import CameraInfo, Detections, HumanCommand, Image, MessageError, Odometry, Pose2D, PoseLandmarks
from shared.service import Service, Transport, parse_pose, run_service, service_parser

NAME = "pose"
PERSON_LABEL = "person"  # detect's class for people
BOX_MAX_AGE_S = 0.2  # [s] a person box this much older or newer than a frame still places her in it
BACKENDS = ("sim", "mediapipe")


def parse_station(text: str) -> Station:
    """``"NAME=X,Y"`` -> a :class:`Station`.

    >>> parse_station("dock=4,1.5")
    Station(name='dock', x=4.0, y=1.5)
    """
    name, sep, xy = text.partition("=")
    parts = xy.split(",")
    try:
        x, y = (float(p) for p in parts)
    except ValueError:
        raise ValueError(f"--station {text!r}: expected NAME=X,Y") from None
    if not sep or not name.strip() or not (math.isfinite(x) and math.isfinite(y)):
        raise ValueError(f"--station {text!r}: expected NAME=X,Y")
    return Station(name.strip(), x, y)


def load_stations(path: str | Path) -> list[Station]:
    """Stations from a YAML file with a ``stations:`` mapping ``name: [x, y]`` or ``[x, y, yaw_deg]``.

    A robot config or a simulator scenario file works as it is (the yaw is ignored).

    Raises ValueError (naming the file and the entry) on anything malformed; OSError if unreadable.
    """
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML ({exc.__class__.__name__})") from None
    if data is None:
        return []
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping with a 'stations' key")
    raw = data.get("stations", {}) or {}
    if not isinstance(raw, dict):
        raise ValueError(f"{path}: 'stations' must map names to [x, y]")
    out = []
    for name, xy in raw.items():
        ok = (isinstance(xy, (list, tuple)) and len(xy) in (2, 3)
              and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in xy))
        if not ok or not all(math.isfinite(float(v)) for v in xy):
            raise ValueError(f"{path}: stations.{name}: expected [x, y] in metres (or [x, y, yaw_deg]), got {xy!r}")
        out.append(Station(str(name), float(xy[0]), float(xy[1])))
    return out


class PoseService(Service):
    """Reads one human's pose from the robot's camera and publishes debounced commands."""

    def __init__(self, transport: Transport, robot: str, backend: str = "sim", *, start_pose=(0.0, 0.0, 0.0),
                 stations=(), params: ReaderParams | None = None, worker: str | None = None,
                 mediapipe_backend: MediaPipeBackend | None = None, max_humans: int = 16) -> None:
        if backend not in BACKENDS:
            raise ValueError(f"unknown backend {backend!r}; one of {BACKENDS}")
        super().__init__(transport, robot, NAME, worker)
        self.backend_name = backend
        self.start_pose = tuple(float(v) for v in start_pose)
        self.params = params or ReaderParams()
        self.stations = tuple(stations)
        self.max_humans = max_humans
        #: One reader (classifier state + debounce) per human name, most recently seen last.
        self.readers: collections.OrderedDict[str, CommandReader] = collections.OrderedDict()
        self.info: CameraInfo | None = None
        self.odom: Odometry | None = None
        self.commands = 0
        self._info_inbox = self.latest(keys.camera_info(robot), CameraInfo)
        self._odom_inbox = self.latest(keys.odom(robot), Odometry)
        # the odometry frame on the map: the start pose until the robot's localize service corrects it
        self.frame = OdomOnMap(self.start_pose, self.latest(keys.map_to_odom(robot), Pose2D))
        if backend == "sim":
            self.backend = SimBackend()
            # One key carries every human the camera sees: a short queue, then the newest per human.
            self._input = self.queue(keys.sim_landmarks(robot), PoseLandmarks, maxlen=32, drives_clock=True)
        else:
            self.backend = mediapipe_backend or MediaPipeBackend(static_image_mode=False)
            self._input = self.latest(keys.rgb(robot), Image, drives_clock=True)
            # detect's person boxes: MediaPipe reads a person far better from an enlarged crop of her box
            self._boxes_inbox = self.latest(keys.detections(robot), Detections)
            self.boxes: Detections | None = None
        self._seen_counts: dict[tuple[str, str], int] = {}

    def robot_pose(self) -> tuple[float, float, float]:
        """The robot's map pose: the newest odometry on the map (the start pose before any odometry)."""
        if self.odom is None:
            return self.frame.origin
        return self.frame.to_map(self.odom.x, self.odom.y, self.odom.yaw)

    def reader(self, human: str) -> CommandReader:
        """The reader of one human (created on first sight; the longest-unseen is dropped past ``max_humans``)."""
        reader = self.readers.get(human)
        if reader is None:
            if len(self.readers) >= self.max_humans:
                gone, _ = self.readers.popitem(last=False)
                self.log.info("forgetting human %r (more than %d seen)", gone, self.max_humans)
            reader = self.readers[human] = CommandReader(self.params, self.stations)
        self.readers.move_to_end(human)
        return reader

    def _landmark_sets(self) -> list[PoseLandmarks]:
        """The newest valid landmark set of each human that arrived since the last step."""
        if self.backend_name == "sim":
            newest: dict[str, PoseLandmarks] = {}
            for msg in self._input.drain():
                newest[msg.human] = self.backend.process(msg)
            return list(newest.values())
        msg = self._input.take()
        if msg is None:
            return []
        if (boxes := self._boxes_inbox.take()) is not None:
            self.boxes = boxes
        if msg.encoding != "rgb8":
            self.reject("image not rgb8", f"pose needs rgb8, got {msg.encoding!r}")
            return []
        try:
            box = self.person_box(msg.stamp)
            lm = self.backend.process_image(msg) if box is None else self.backend.process_box(
                msg.to_array(), box, stamp=msg.stamp, human="human")
        except MessageError as exc:
            self.reject("image not rgb8", str(exc))
            return []
        return [] if lm is None else [lm]

    def person_box(self, stamp: float) -> tuple[float, float, float, float] | None:
        """The largest person box detect gave for a frame within :data:`BOX_MAX_AGE_S` of ``stamp`` (None: none,
        and MediaPipe gets the whole frame)."""
        if self.boxes is None or abs(self.boxes.frame_stamp - stamp) > BOX_MAX_AGE_S:
            return None
        people = [b for b in self.boxes.boxes if b.label == PERSON_LABEL]
        if not people:
            return None
        b = max(people, key=lambda b: (b.x2 - b.x1) * (b.y2 - b.y1))
        return (b.x1, b.y1, b.x2, b.y2)

    def step(self) -> None:
        self.frame.poll()
        if (info := self._info_inbox.take()) is not None:
            self.info = info
        if (odom := self._odom_inbox.take()) is not None:
            self.odom = odom
        for lm in self._landmark_sets():
            self.handle(lm)

    def handle(self, lm: PoseLandmarks) -> HumanCommand | None:
        """Publish one landmark set, read it, and publish the command it completes (if any)."""
        self.processed += 1
        self.publish(keys.landmarks(self.robot), lm)
        human = lm.human or "human"
        reader = self.reader(human)
        _, cmd = reader.update(lm, self.info, self.robot_pose())
        for reason, count in reader.counts.items():
            new = count - self._seen_counts.get((human, reason), 0)
            if new > 0:
                self._seen_counts[(human, reason)] = count
                self.rejects[reason] += new - 1
                self.reject(reason, f"{human} at stamp {lm.stamp:.3f}")
        if cmd is None:
            return None
        self.commands += 1
        self.publish(keys.human_command(self.robot), cmd)
        log = self.log.warning if cmd.command == "stop" else self.log.info
        log("command %s%s from %s (confidence %.2f, human at %.2f, %.2f)", cmd.command,
            f" {cmd.package}" if cmd.command == "package" else "", human, cmd.confidence, cmd.human_x, cmd.human_y)
        return cmd

    def close(self) -> None:
        super().close()
        self.backend.close()


def build_parser() -> argparse.ArgumentParser:
    parser = service_parser(NAME, "read a human's body pose and publish debounced commands "
                                  "(go_to, follow, package, stop)")
    parser.add_argument("--backend", choices=BACKENDS, default="sim",
                        help="landmarks from the simulator (default) or MediaPipe on RGB")
    parser.add_argument("--pose", default="0,0,0",
                        help="the robot's start pose on the map, X,Y,YAW [m, m, rad] (default 0,0,0)")
    parser.add_argument("--station", action="append", default=[], metavar="NAME=X,Y",
                        help="a named place to point at (repeatable)")
    parser.add_argument("--stations", default=None, metavar="FILE",
                        help="YAML with 'stations: {name: [x, y]}' (default: --config's)")
    parser.add_argument("--hold", type=float, default=0.5,
                        help="seconds of stamps a pose must hold (default 0.5; the stop has its own, shorter hold, "
                             "DebounceParams.stop_hold_s)")
    return parser


def _settings(args: argparse.Namespace) -> tuple[tuple[float, float, float], list, ReaderParams]:
    """Start pose, stations and reader parameters from the flags; ValueError/OSError naming the bad one."""
    start = parse_pose(args.pose)
    stations = [parse_station(s) for s in args.station]
    stations_file = args.stations or args.config
    if stations_file:
        stations += load_stations(stations_file)
    if not (math.isfinite(args.hold) and 0.0 < args.hold <= 10.0):
        raise ValueError(f"--hold {args.hold}: expected seconds in (0, 10]")
    if args.backend == "mediapipe" and not mediapipe_available():
        raise ValueError(f"--backend mediapipe needs the 'human' extra: {INSTALL_HINT}")
    params = ReaderParams()
    params = ReaderParams(classifier=params.classifier, pointing=params.pointing, body=params.body,
                          debounce=type(params.debounce)(hold_s=args.hold))
    return start, stations, params


def build(transport: Transport, args: argparse.Namespace, settings: tuple | None = None) -> PoseService:
    """The service for parsed flags (``waggle pose`` runs it over zenoh, ``waggle trials`` in-process);
    ``settings``: what :func:`_settings` made of the same flags, when the caller already has it."""
    start, stations, params = settings or _settings(args)
    return PoseService(transport, args.robot, args.backend, start_pose=start, stations=stations, params=params,
                       worker=args.worker)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args, _ = parser.parse_known_args(argv)
    # Check what run_service cannot: our own flags, before any zenoh session opens.
    try:
        settings = _settings(args)
    except (ValueError, OSError) as exc:
        print(f"waggle pose: {exc}", file=sys.stderr)
        return 2
    return run_service(argv, parser, lambda transport, ns: build(transport, ns, settings))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
