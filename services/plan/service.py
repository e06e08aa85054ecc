"""``waggle plan``: plan a path on a map (CLI), or run a robot's behaviour (service).

Two modes, one entry point (:func:`main`)::

    waggle plan --map FILE --from X,Y --to X,Y [--json PATH] [--png PATH] [--radius M]
    waggle plan --robot ID [--map FILE|testbed] [--pose X,Y,YAW] [--rate HZ] [zenoh flags]

**CLI.** With ``--from``/``--to``: one A* plan on a map, printed as JSON
(:mod:`services.plan.cli`). ``--map testbed`` is the simulator's hall, shipped
as a map_server map (:data:`shared.maps.TESTBED_MAP`).

**Service.** A thin shell over :class:`services.plan.behaviour.Behaviour`:
it subscribes the robot's odometry, detections, camera info and lidar scan (latest
values), track estimates, classified shapes, decoded goals and human
commands (bounded queues: none may be skipped), feeds them to the state
machine, and at ``--rate`` Hz of sim (or sensor) time publishes the
:class:`~shared.messages.BehaviourState` on ``waggle/<robot>/plan/state`` and,
while it is in control of the base (driving, following, stopped; see
:class:`~services.plan.behaviour.Decision`), a :class:`~shared.messages.CmdVel`
on ``waggle/<robot>/base/cmd_vel``. A ``stop`` command is acted on in the
same step it arrives, without waiting for the next tick.

With ``--role messenger`` (the default for robot ids starting with
"messenger") it runs :class:`~services.plan.messenger_behaviour.MessengerBehaviour`
instead: the messenger's state (approaching, drawing, from the human's
commands and the dance service's GestureProgress) and the emergency stop;
the dance service does the driving.
"""

from __future__ import annotations

import argparse
import math
import sys

from shared import keys
from shared.localization import OdomOnMap
from shared.maps import MapError, OccupancyMap, load_any_map
from shared.messages import (
    CameraInfo,
    Classification,
    Detections,
    GestureProgress,
    Goal,
    HumanCommand,
    LaserScan,
    Odometry,
    Pose2D,
    TrackEstimate,
)
from shared.service import Service, Transport, run_service, service_parser
from shared.service import parse_pose as shared_parse_pose

from . import cli
from .behaviour import Behaviour, BehaviourParams
from .cli import CliError
from .messenger_behaviour import MessengerBehaviour
from .navigate import NavParams

NAME = "plan"


def parse_pose(text: str) -> tuple[float, float, float]:
    """``"X,Y,YAW"`` [m, m, rad] -> a tuple of finite numbers; CliError otherwise."""
    try:
        return shared_parse_pose(text)
    except ValueError as exc:
        raise CliError(str(exc)) from None


# --------------------------------------------------------------------------
# Service
# --------------------------------------------------------------------------


ROLES = ("package", "messenger")


def default_role(robot: str) -> str:
    """``messenger`` for robot ids starting with "messenger", else ``package`` (override with --role)."""
    return "messenger" if robot.startswith("messenger") else "package"


class PlanService(Service):
    """Feeds the behaviour state machine and publishes its commands (see the module docstring).

    ``role="package"``: the full :class:`~services.plan.behaviour.Behaviour`.
    ``role="messenger"``: :class:`~services.plan.messenger_behaviour.MessengerBehaviour`
    (state and emergency stop only; the dance service drives the messenger).
    """

    def __init__(self, transport: Transport, robot: str, occupancy: OccupancyMap | None = None,
                 params: BehaviourParams | None = None, rate_hz: float = 10.0, worker: str | None = None,
                 role: str = "package") -> None:
        super().__init__(transport, robot, NAME, worker)
        if role not in ROLES:
            raise ValueError(f"role {role!r} not one of {ROLES}")
        self.role = role
        self.behaviour = Behaviour(occupancy, params) if role == "package" else MessengerBehaviour(params)
        self.period_s = 1.0 / rate_hz
        self.commands = self.queue(keys.human_command(robot), HumanCommand, maxlen=16)
        self.odom = self.latest(keys.odom(robot), Odometry, drives_clock=True)
        if role == "package":
            # the odometry frame on the map: the start pose until the localize service corrects it
            self.frame = OdomOnMap(self.behaviour.origin, self.latest(keys.map_to_odom(robot), Pose2D))
            self.tracks = self.queue(keys.track_estimate(robot), TrackEstimate, maxlen=64, drives_clock=True)
            self.shapes = self.queue(keys.shape(robot), Classification, maxlen=8)
            self.goals = self.queue(keys.goal(robot), Goal, maxlen=8)
            # Boxes for following without depth (box-size ranging); sensor streams, newest only.
            self.detections = self.latest(keys.detections(robot), Detections)
            self.camera_info = self.latest(keys.camera_info(robot), CameraInfo)
            self.scan = self.latest(keys.scan(robot), LaserScan)  # its lidar: obstacles no track reports
        else:
            self.progress = self.queue(keys.gesture_progress(robot), GestureProgress, maxlen=32)
        self._info: CameraInfo | None = None
        self._last_tick = -math.inf
        self.ticks = 0
        self._last_state = ""

    def _feed(self, now: float) -> bool:
        """Hand every pending input to the behaviour; True if an emergency stop arrived."""
        b = self.behaviour
        stop = False
        for cmd in self.commands.drain():  # first: a stop must win over whatever else arrived
            if cmd.command == "go_to" and not (math.isfinite(cmd.target_x) and math.isfinite(cmd.target_y)):
                self.reject("bad HumanCommand", "go_to without a finite target")
            if b.on_command(cmd, now) and cmd.command == "stop":
                stop = True
                self.log.warning("emergency stop (%s, confidence %.2f)", cmd.human or "human", cmd.confidence)
        odom = self.odom.take()  # drives the clock in both roles
        if self.role == "messenger":
            for progress in self.progress.drain():
                b.on_progress(progress, now)
            return stop
        if self.frame.poll():
            b.origin = self.frame.origin
        self._feed_package(b, now, odom)
        return stop

    def _feed_package(self, b: Behaviour, now: float, odom: Odometry | None) -> None:
        if odom is not None and not b.on_odometry(odom, now):
            self.reject("bad Odometry", "non-finite values")
        for track in self.tracks.drain():
            if not b.on_track(track, now):
                self.reject("bad TrackEstimate", "non-finite values")
        scan = self.scan.take()
        if scan is not None and not b.on_scan(scan, now):
            self.reject("bad LaserScan", "non-finite angles")
        info = self.camera_info.take()
        if info is not None:
            self._info = info
        dets = self.detections.take()
        if dets is not None:
            if self._info is None:
                self.reject("Detections before CameraInfo", "cannot range boxes without intrinsics")
            elif not b.on_detections(dets, self._info, now):
                self.reject("bad Detections", f"image size {dets.width}x{dets.height} != camera "
                                              f"{self._info.width}x{self._info.height}")
        for shape in self.shapes.drain():
            b.on_classification(shape, now)
            self.log.info("gesture %s (%.2f): %s -> %s", shape.shape, shape.confidence, b.detail, b.state)
        for goal in self.goals.drain():
            if not (math.isfinite(goal.x) and math.isfinite(goal.y)):
                self.reject("bad Goal", "non-finite goal")
                continue
            b.on_goal(goal, now)
            self.log.info("goal (%.2f, %.2f): %s", goal.x, goal.y, b.detail)

    def step(self) -> None:
        stop = self._feed(self.now())
        now = self.now()  # the inputs just taken may have advanced the clock
        if stop or now - self._last_tick >= self.period_s - 1e-9:
            self.tick(now)

    def tick(self, now: float) -> None:
        decision = self.behaviour.tick(now)
        while self.behaviour.notes:
            self.log.info("at sim %.1f s: %s", now, self.behaviour.notes.popleft())
        self._last_tick = now
        self.ticks += 1
        self.processed += 1
        if decision.in_control:  # otherwise leave the base to whoever drives it (see Decision)
            self.publish(keys.cmd_vel(self.robot), decision.cmd)
        if decision.state.state != self._last_state:
            self.log.info("state %s -> %s at sim %.1f s: %s", self._last_state, decision.state.state, now,
                          decision.state.detail)
            self._last_state = decision.state.state
        self.publish(keys.behaviour_state(self.robot), decision.state)


def _service_parser() -> argparse.ArgumentParser:
    parser = service_parser(NAME, "the package robot's behaviour: gestures, goals and human commands -> cmd_vel")
    parser.epilog = ("one-shot planning instead: waggle plan --map FILE|testbed --from X,Y --to X,Y "
                     "[--json PATH] [--png PATH] [--radius M]")
    parser.add_argument("--map", default=None,
                        help="map_server YAML or 'testbed' (without a map: no goals, following only)")
    parser.add_argument("--pose", default="0,0,0", help="map pose of the odometry origin X,Y,YAW [m, m, rad]")
    parser.add_argument("--rate", type=float, default=10.0, help="control rate [Hz of sim time] (default 10)")
    parser.add_argument("--role", choices=ROLES, default=None,
                        help="package: full behaviour; messenger: state + emergency stop only, the dance service "
                             "drives (default: messenger for robot ids starting with 'messenger', else package)")
    return parser


HUMAN_COMMANDS = ("go_to", "follow_me", "follow_messenger")


def plan_config(path: str | None) -> dict:
    """BehaviourParams overrides from the ``plan:`` section of the robot config YAML.

    ``human_commands``: which human commands this robot takes directly (``stop`` always);
    ``face_messenger``: turn towards the messenger after reaching a goal.
    """
    if not path:
        return {}
    import yaml

    try:
        with open(path, encoding="utf-8") as handle:
            doc = yaml.safe_load(handle) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f"{path}: cannot read robot config ({exc.__class__.__name__})") from None
    section = doc.get("plan") or {} if isinstance(doc, dict) else {}
    if not isinstance(section, dict):
        raise ValueError(f"{path}: field 'plan' must be a mapping")
    out: dict = {}
    for name, value in section.items():
        if name == "human_commands":
            if not (isinstance(value, list) and all(v in HUMAN_COMMANDS + ("stop",) for v in value)):
                raise ValueError(f"{path}: field 'plan.human_commands' must list some of {', '.join(HUMAN_COMMANDS)}")
            out[name] = tuple(v for v in value if v != "stop")
        elif name == "face_messenger":
            if not isinstance(value, bool):
                raise ValueError(f"{path}: field 'plan.face_messenger' must be true or false")
            out[name] = value
        else:
            raise ValueError(f"{path}: field 'plan.{name}' unknown (allowed: human_commands, face_messenger)")
    return out


def _settings(args: argparse.Namespace) -> tuple[OccupancyMap | None, BehaviourParams]:
    """The map and behaviour parameters from the flags and the robot config; ValueError naming the bad one."""
    try:
        start = parse_pose(args.pose)
        if not (math.isfinite(args.rate) and 1.0 <= args.rate <= 100.0):
            raise CliError(f"--rate {args.rate}: expected Hz in [1, 100]")
        occupancy = load_any_map(args.map) if args.map else None
    except (CliError, MapError) as exc:
        raise ValueError(str(exc)) from None
    return occupancy, BehaviourParams(nav=NavParams(), start_pose=start, **plan_config(args.config))


def build_parser() -> argparse.ArgumentParser:
    """The service's flags (``waggle plan --robot ID``; the one-shot planner has its own, services.plan.cli)."""
    return _service_parser()


def build(transport: Transport, args: argparse.Namespace, settings: tuple | None = None) -> PlanService:
    """The service for parsed flags (``waggle plan`` runs it over zenoh, ``waggle trials`` in-process).

    ``settings``: what :func:`_settings` made of the same flags, when the caller already has it (the map
    is loaded once)."""
    occupancy, params = settings or _settings(args)
    role = args.role or default_role(args.robot)
    return PlanService(transport, args.robot, occupancy, params, rate_hz=args.rate, worker=args.worker, role=role)


def _service_main(argv: list[str]) -> int:
    parser = _service_parser()
    args, _ = parser.parse_known_args(argv)
    try:
        settings = _settings(args)  # before any zenoh session opens: a bad flag, map or config is one line, exit 2
    except ValueError as exc:
        print(f"waggle plan: {exc}", file=sys.stderr)
        return 2
    return run_service(argv, parser, lambda transport, ns: build(transport, ns, settings))


def main(argv: list[str] | None = None) -> int:
    """Dispatch: the one-shot planner when ``--from``/``--to`` are given, else the service."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if any(a.split("=")[0] in ("--from", "--to") for a in argv):
        return cli.main(argv)
    if not argv:
        print("waggle plan: give --map FILE --from X,Y --to X,Y (plan once) or --robot ID (the service); see --help",
              file=sys.stderr)
        return 2
    return _service_main(argv)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
