"""``waggle plan``: plan a path on a map (CLI), or run a robot's behaviour (service).

Two modes, one entry point (:func:`main`)::

    waggle plan --map FILE --from X,Y --to X,Y [--json PATH] [--png PATH] [--radius M]
    waggle plan --robot ID [--map FILE|testbed] [--pose X,Y,YAW] [--rate HZ] [zenoh flags]

**CLI.** Loads any ROS map_server map (or ``testbed``, the simulator's
built-in hall), inflates it by the robot radius and runs A*. Coordinates
are map metres. It prints one JSON object
``{"status", "reason", "length_m", "cells_expanded", "plan_ms"}``;
``--json`` also writes the path, ``--png`` draws the map with the path. Exit
status: 0 ok, 1 unreachable, 2 bad input (a missing or malformed map, or an
invalid start/goal: one-line error on stderr; for an invalid goal the JSON
is printed too).

**Service.** A thin shell over :class:`services.plan.behaviour.Behaviour`:
it subscribes the robot's odometry, detections and camera info (latest
values), track estimates, classified shapes, decoded goals and human
commands (bounded queues: none may be skipped), feeds them to the state
machine, and at ``--rate`` Hz of sim (or sensor) time publishes the
:class:`~shared.messages.BehaviourState` on ``waggle/<robot>/plan/state`` and,
while it is in control of the base (driving, following, stopped; see
:class:`~services.plan.behaviour.Decision`), a :class:`~shared.messages.CmdVel`
on ``waggle/<robot>/base/cmd_vel``. A ``stop`` command is acted on in the
same step it arrives, without waiting for the next tick.

With ``--role messenger`` (the default for robot ids starting with
"messenger") it runs :class:`~services.plan.behaviour.MessengerBehaviour`
instead: the messenger's state (approaching, drawing, from the human's
commands and the dance service's GestureProgress) and the emergency stop;
the dance service does the driving.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from shared import keys
from shared.maps import MapError, OccupancyMap, load_map
from shared.messages import (
    CameraInfo,
    Classification,
    Detections,
    GestureProgress,
    Goal,
    HumanCommand,
    Odometry,
    TrackEstimate,
)
from shared.service import Service, Transport, run_service, service_parser
from shared.service import parse_pose as shared_parse_pose

from .astar import PlanResult, plan_path
from .behaviour import Behaviour, BehaviourParams, MessengerBehaviour
from .costmap import Costmap, CostmapParams, build_costmap, occupancy_from_polygons
from .dwa import RobotLimits
from .navigate import NavParams

NAME = "plan"
TESTBED = "testbed"


class CliError(Exception):
    """Bad command-line input: printed as one line, exit status 2."""


class _OneLineParser(argparse.ArgumentParser):
    def error(self, message: str):  # noqa: D401 - argparse API
        raise CliError(message)


def parse_xy(text: str, flag: str) -> tuple[float, float]:
    """``"X,Y"`` -> (x, y) [m]; NaN/inf pass through (the planner reports them as invalid).

    >>> parse_xy("1.5,-2", "--to")
    (1.5, -2.0)
    """
    parts = str(text).split(",")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise CliError(f"{flag} {text!r}: expected two numbers X,Y") from None
    if len(values) != 2:
        raise CliError(f"{flag} {text!r}: expected two numbers X,Y")
    return values  # type: ignore[return-value]


def parse_pose(text: str) -> tuple[float, float, float]:
    """``"X,Y,YAW"`` [m, m, rad] -> a tuple of finite numbers; CliError otherwise."""
    try:
        return shared_parse_pose(text)
    except ValueError as exc:
        raise CliError(str(exc)) from None


def builtin_testbed_map(resolution: float = 0.05) -> OccupancyMap:
    """The simulator's built-in testbed hall as an occupancy grid (its solid boxes rasterised)."""
    from sim_bridge.static import testbed_world

    world = testbed_world()
    polygons = [b.footprint() for b in world.boxes if b.is_solid]
    return occupancy_from_polygons(polygons, world.x_min, world.y_min, world.x_max, world.y_max, resolution,
                                   source=TESTBED)


def load_any_map(spec: str) -> OccupancyMap:
    """A map_server YAML path, or ``testbed``. Raises MapError naming the file and field."""
    if spec == TESTBED:
        return builtin_testbed_map()
    return load_map(spec)


# --------------------------------------------------------------------------
# CLI: one plan
# --------------------------------------------------------------------------


def draw_png(path: str | Path, costmap: Costmap, occupancy: OccupancyMap, result: PlanResult,
             start_xy: tuple[float, float], goal_xy: tuple[float, float]) -> None:
    """Write the map (free white, obstacle black, unknown grey, inflation pink) with the path in blue."""
    import cv2

    grid = occupancy.grid
    img = np.full(grid.shape + (3,), 255, dtype=np.uint8)
    img[costmap.blocked] = (200, 200, 255)  # BGR pink: inflation zone
    img[grid == -1] = (160, 160, 160)
    img[(grid >= 50)] = (0, 0, 0)
    scale = max(1, int(math.ceil(800 / max(grid.shape[1], 1))))
    img = cv2.resize(img, (grid.shape[1] * scale, grid.shape[0] * scale), interpolation=cv2.INTER_NEAREST)

    def px(x: float, y: float) -> tuple[int, int]:
        col = (x - costmap.origin_x) / costmap.resolution * scale
        row = (y - costmap.origin_y) / costmap.resolution * scale
        return int(round(col)), int(round(row))

    if result.ok and len(result.path_xy) > 1:
        pts = np.array([px(x, y) for x, y in result.path_xy], dtype=np.int32)
        cv2.polylines(img, [pts.reshape(-1, 1, 2)], False, (255, 80, 0), max(1, scale), cv2.LINE_AA)
    for (x, y), colour in ((start_xy, (0, 170, 0)), (goal_xy, (0, 0, 230))):
        if math.isfinite(x) and math.isfinite(y):
            cv2.circle(img, px(x, y), max(3, 2 * scale), colour, -1, cv2.LINE_AA)
    img = img[::-1]  # grid row 0 is the bottom of the map
    if not cv2.imwrite(str(path), np.ascontiguousarray(img)):
        raise OSError(f"cannot write {path}")


def _cli_parser() -> argparse.ArgumentParser:
    parser = _OneLineParser(prog="waggle plan", description="plan a path with A* on a ROS map_server map",
                            epilog="service mode: waggle plan --robot ID [--map FILE|testbed] [--pose X,Y,YAW]")
    parser.add_argument("--map", required=True, help="map_server YAML, or 'testbed' for the built-in hall")
    parser.add_argument("--from", dest="start", required=True, metavar="X,Y", help="start [m, map frame]")
    parser.add_argument("--to", dest="goal", required=True, metavar="X,Y", help="goal [m, map frame]")
    parser.add_argument("--radius", type=float, default=RobotLimits().radius_m, help="robot radius [m] (default %(default)s)")
    parser.add_argument("--margin", type=float, default=CostmapParams().safety_margin_m, help="extra clearance [m]")
    parser.add_argument("--json", dest="json_path", metavar="PATH", help="also write the result with its path as JSON")
    parser.add_argument("--png", metavar="PATH", help="draw the map with the path")
    return parser


def _cli_main(argv: list[str]) -> int:
    try:
        args = _cli_parser().parse_args(argv)
        start, goal = parse_xy(args.start, "--from"), parse_xy(args.goal, "--to")
        if not (math.isfinite(args.radius) and 0 <= args.radius < 5):
            raise CliError(f"--radius {args.radius}: expected metres in [0, 5)")
        if not (math.isfinite(args.margin) and 0 <= args.margin < 5):
            raise CliError(f"--margin {args.margin}: expected metres in [0, 5)")
    except CliError as exc:
        print(f"waggle plan: {exc}", file=sys.stderr)
        return 2
    try:
        occupancy = load_any_map(args.map)
        t0 = time.perf_counter()
        costmap = build_costmap(occupancy, CostmapParams(robot_radius_m=args.radius, safety_margin_m=args.margin))
        result = plan_path(costmap, start, goal)
        plan_ms = (time.perf_counter() - t0) * 1e3
    except MapError as exc:
        print(f"waggle plan: bad map: {exc}", file=sys.stderr)
        return 2
    except ValueError as exc:  # e.g. a rotated map
        print(f"waggle plan: {exc}", file=sys.stderr)
        return 2
    summary = result.summary() | {"plan_ms": round(plan_ms, 3)}
    print(json.dumps(summary))
    try:
        if args.json_path:
            full = summary | {"map": occupancy.source, "from": list(start), "to": list(goal),
                              "radius_m": args.radius, "path": np.round(result.path_xy, 4).tolist()}
            Path(args.json_path).write_text(json.dumps(full) + "\n")
        if args.png:
            draw_png(args.png, costmap, occupancy, result, start, goal)
    except OSError as exc:
        print(f"waggle plan: cannot write output: {exc}", file=sys.stderr)
        return 2
    if result.status == "invalid":
        print(f"waggle plan: invalid: {result.reason}", file=sys.stderr)
        return 2
    return 0 if result.ok else 1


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
    ``role="messenger"``: :class:`~services.plan.behaviour.MessengerBehaviour`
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
            self.tracks = self.queue(keys.track_estimate(robot), TrackEstimate, maxlen=64, drives_clock=True)
            self.shapes = self.queue(keys.shape(robot), Classification, maxlen=8)
            self.goals = self.queue(keys.goal(robot), Goal, maxlen=8)
            # Boxes for following without depth (box-size ranging); sensor streams, newest only.
            self.detections = self.latest(keys.detections(robot), Detections)
            self.camera_info = self.latest(keys.camera_info(robot), CameraInfo)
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
        self._feed_package(b, now, odom)
        return stop

    def _feed_package(self, b: Behaviour, now: float, odom: Odometry | None) -> None:
        if odom is not None and not b.on_odometry(odom, now):
            self.reject("bad Odometry", "non-finite values")
        for track in self.tracks.drain():
            if not b.on_track(track, now):
                self.reject("bad TrackEstimate", "non-finite values")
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
    parser.add_argument("--map", default=None, help="map_server YAML or 'testbed' (without a map: no goals, following only)")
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


def _service_main(argv: list[str]) -> int:
    parser = _service_parser()
    args, _ = parser.parse_known_args(argv)
    try:
        start = parse_pose(args.pose)
        if not (math.isfinite(args.rate) and 1.0 <= args.rate <= 100.0):
            raise CliError(f"--rate {args.rate}: expected Hz in [1, 100]")
        occupancy = load_any_map(args.map) if args.map else None
    except (CliError, MapError) as exc:
        print(f"waggle plan: {exc}", file=sys.stderr)
        return 2
    try:
        params = BehaviourParams(nav=NavParams(), start_pose=start, **plan_config(args.config))
    except ValueError as exc:
        print(f"waggle plan: {exc}", file=sys.stderr)
        return 2

    def factory(transport: Transport, ns: argparse.Namespace) -> PlanService:
        role = ns.role or default_role(ns.robot)
        return PlanService(transport, ns.robot, occupancy, params, rate_hz=args.rate, worker=ns.worker, role=role)

    return run_service(argv, parser, factory)


def main(argv: list[str] | None = None) -> int:
    """Dispatch: the one-shot planner when ``--from``/``--to`` are given, else the service."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if any(a.split("=")[0] in ("--from", "--to") for a in argv):
        return _cli_main(argv)
    if not argv:
        print("waggle plan: give --map FILE --from X,Y --to X,Y (plan once) or --robot ID (the service); see --help",
              file=sys.stderr)
        return 2
    return _service_main(argv)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
