"""``waggle dance --robot ID``: the messenger's gesture-forming service.

Subscribes its own odometry (latest), camera detections and camera info
(latest) and the human commands read by its pose service (queue); publishes
``cmd_vel`` and ``GestureProgress``. Behaviour:

* ``go_to`` (with a map target) → approach the package robot, then draw a
  triangle telling the target's distance and direction from the package
  robot (``gesture_code:`` of the robot config: both robots read the same
  section); ``follow_messenger`` → approach, circle; ``follow_me`` →
  approach, square; ``stop`` → abort at once (zero command, progress
  ``aborted``); anything else is ignored.
* The approach uses the latest detection labelled ``--target-label``
  (``package_robot``) no older than 0.5 s. With ``--map`` (compose passes
  the robot's map) the messenger finds the package robot and drives to a
  gesture spot in front of it on the map, around obstacles, searching when
  it does not see it (:mod:`services.dance.rendezvous`); without a map it
  drives the straight line on the box's bearing and turns slowly to search.
  While it approaches, ``GestureProgress`` carries a readable status in
  ``phase`` (``approach: ...``). ``--no-approach`` skips it (already facing
  the package robot).
* The messenger's map pose is its odometry composed with ``--odom-origin``
  (its start pose on the map, also settable as ``dance: odom_origin`` in the
  robot config).

Which shape each command asks for is :data:`shared.vocabulary.SHAPE_FOR_COMMAND`.
All control is pure, in :mod:`services.dance.shapes` (the plan),
:mod:`services.dance.controller` (drawing it), :mod:`services.dance.approach`
and :mod:`services.dance.frames`; this module only moves messages.
"""

from __future__ import annotations

import argparse
import collections
import math
import statistics
import sys
from dataclasses import dataclass

from services.dance.approach import (
    Approach,
    FaceOpenParams,
    FacePersonParams,
    GestureApproachParams,
    back_off_command,
    face_open_command,
    face_person_command,
    mapped_returns,
    rear_range_m,
)
from services.dance.clear_way import ClearWay, ClearWayParams
from services.dance.controller import DanceController
from services.dance.frames import target_in_package_frame
from services.dance.people import people_boxes, people_on_map
from services.dance.rendezvous import Rendezvous, RendezvousParams
from services.dance.room import roomiest_plan
from services.dance.shapes import DanceParams, plan_shape
from services.dance.sighting import package_robot_box, pixel_bearing, sight_package_robot
from services.plan.dwa import DWAState
from services.plan.scan_obstacles import ScanObstacleParams, unmapped_returns
from shared import keys
from shared.bodies import BODIES
from shared.gesture_code import CodeRangeError, GestureCode, load_gesture_code
from shared.localization import OdomOnMap
from shared.messages import (
    Box,
    CameraInfo,
    CmdVel,
    Detections,
    GestureProgress,
    HumanCommand,
    LaserScan,
    Odometry,
    Pose2D,
)
from shared.service import Service, Transport, parse_pose, pose_arg, run_service, service_parser
from shared.vocabulary import MEANING_OF_SHAPE, MEANS_FOLLOW_HUMAN, SHAPE_FOR_COMMAND

NAME = "dance"
MAX_DETECTION_AGE_S = 0.5  # [s]
RANGE_MEDIAN_FRAMES = 10  # about the approach's 1 s settle at the messenger's 10 Hz camera, when it stands still
ROOM_MARGIN_M = 0.05  # [m] a square's or circle's path keeps the messenger's body this much off the walls
APPROACH_STATUS_PERIOD_S = 1.0  # [s] the approach's status goes out this often (and whenever it changes kind)


@dataclass(frozen=True)
class DanceServiceParams:
    """Service settings."""

    target_label: str = "package_robot"
    approach: bool = True
    odom_origin: tuple[float, float, float] = (0.0, 0.0, 0.0)  # messenger's odom frame on the map (x, y, yaw)


class DanceService(Service):
    """Thin wrapper: commands in, controllers stepped on each new odometry sample, cmd_vel out."""

    def __init__(self, transport: Transport, robot: str, code: GestureCode, settings: DanceServiceParams,
                 dance: DanceParams | None = None, approach: GestureApproachParams | None = None,
                 worker: str | None = None, occupancy=None) -> None:
        super().__init__(transport, robot, NAME, worker)
        self.code = code
        self.settings = settings
        self.dance_params = dance or DanceParams()
        self.approach_params = approach or GestureApproachParams()
        self.odom = self.latest(keys.odom(robot), Odometry, drives_clock=True)
        self.detections = self.latest(keys.detections(robot), Detections)
        self.camera = self.latest(keys.camera_info(robot), CameraInfo)
        self.scan_in = self.latest(keys.scan(robot), LaserScan)  # its lidar, when it has one: ranges the package robot
        self.last_scan: LaserScan | None = None
        self.commands = self.queue(keys.human_command(robot), HumanCommand, maxlen=16)
        # the odometry frame on the map: the odometry origin until the localize service corrects it
        self.frame = OdomOnMap(settings.odom_origin, self.latest(keys.map_to_odom(robot), Pose2D))
        self.mode = "idle"  # idle | approaching | drawing | clearing
        self.stopped = False  # a human stopped it: no motion at all until her next command
        self.last_drawn: str | None = None  # the last shape it finished drawing (what the package robot does now)
        # [m] the map target of the last triangle it finished: where the package robot went (None after any other)
        self.sent_to: tuple[float, float] | None = None
        self._drawing_target: tuple[float, float] | None = None
        self._package_xy: tuple[float, float] | None = None  # [m] where the rendezvous last placed the package robot
        self._people_seen: list[tuple[float, float]] = []  # [m] where the rendezvous saw people lately, latest first
        self.clearing: ClearWay | None = None  # stepping out of the package robot's way after a square
        self.face_person = FacePersonParams()
        self.face_open = FaceOpenParams()
        self.scan_obstacles = ScanObstacleParams()  # its lidar's returns off the map, kept clear of while driving
        self._idle_since: float | None = None  # [s] idle with nobody in view since
        self._facing_person = False
        self._backoff_from: tuple[float, float] | None = None  # odometry (x, y) [m] where it began backing off
        self._backing_off = False
        self.pending: HumanCommand | None = None
        self.approacher: Approach | Rendezvous | None = None
        # with a map: one rendezvous planner (its costmap built once), restarted for every command
        self._rendezvous = None if occupancy is None else Rendezvous.on_map(
            occupancy, RendezvousParams(standoff_m=self.approach_params.standoff_m), self.approach_params)
        self._status_sent: tuple[str, float] = ("", -math.inf)
        self.controller: DanceController | None = None
        self.last_odom: Odometry | None = None
        self.last_detections: Detections | None = None
        self.camera_info: CameraInfo | None = None
        self.package_range_m = math.nan
        self.false_boxes = 0  # package-robot boxes the lidar showed nothing behind (false detections)
        self.lidar_ranged = False  # the latest package-robot sighting was ranged by the lidar (it confirms a body)
        self._open_turn: tuple[float, float] = (math.nan, 0.0)  # (scan stamp, turn to open floor [rad/s]) idle
        # [m] the last ranges while approaching; the gesture is placed with their median (box noise)
        self._recent_ranges: collections.deque[float] = collections.deque(maxlen=RANGE_MEDIAN_FRAMES)

    # -- inputs ------------------------------------------------------------
    def on_command(self, cmd: HumanCommand) -> None:
        if cmd.command == "stop":
            if self.controller is not None:
                self.controller.abort()
            if self.mode != "idle":
                self.log.info("stop: aborting %s", self.mode)
            self.mode, self.pending, self.approacher, self.clearing = "idle", None, None, None
            self.stopped = True
            self._send(CmdVel())
            if self.controller is not None:
                self.publish(keys.gesture_progress(self.robot), self.controller.progress(self.clock.now()))
                self.controller = None
            return
        shape = SHAPE_FOR_COMMAND.get(cmd.command)
        if shape is None:
            return
        if self.mode == "clearing":  # a new command wins over stepping aside
            self.mode, self.clearing = "idle", None
        if self.mode != "idle":
            self.reject("busy", f"{cmd.command} while {self.mode}")
            return
        if shape == "triangle" and not (math.isfinite(cmd.target_x) and math.isfinite(cmd.target_y)):
            self.reject("go_to without target", "HumanCommand go_to needs target_x/target_y")
            return
        self.pending, self.stopped = cmd, False
        if self.settings.approach:
            self.mode, self.approacher = "approaching", self._new_approach()
            self._recent_ranges.clear()
            self.log.info("%s: approaching the package robot", cmd.command)
        else:
            self._start_drawing(self.clock.now())

    def _new_approach(self) -> Approach | Rendezvous:
        if self._rendezvous is None:
            return Approach(self.approach_params)
        r = self._rendezvous
        r.navigator.clear()
        # a package robot told to follow the human faces her, not this robot
        follows = MEANING_OF_SHAPE.get(self.last_drawn or "") == MEANS_FOLLOW_HUMAN
        out = Rendezvous(navigator=r.navigator, params=r.params, approach_params=r.approach_params,
                         follows_person=follows, expected_xy=self.sent_to)
        cmd = self.pending
        if cmd is not None and math.isfinite(cmd.human_x) and math.isfinite(cmd.human_y):
            # she who gave this command stands where her command says (after a square, she is the one the
            # package robot follows; in any case a person there, not a package robot)
            out.saw_person(cmd.human_x, cmd.human_y, self.clock.now())
        return out

    def _approach_step(self, odom: Odometry, bearing: float | None, rng: float | None, now: float) -> bool:
        """Step the approach and send its command; True once it stands ready to draw."""
        if isinstance(self.approacher, Approach):
            self._send(self.approacher.step(bearing, rng, now))
            return self.approacher.done
        x, y, yaw = self.frame.to_map(odom.x, odom.y, odom.yaw)
        out = self.approacher.step((x, y, yaw, odom.linear, odom.angular), bearing, rng, now,
                                   people=self._people_on_map((x, y, yaw), now),
                                   lidar_ranged=self.lidar_ranged, obstacles=self._scan_obstacles((x, y, yaw), now))
        self._send(out.cmd)
        kind = self.approacher.mode
        if self._status_due(kind, now):
            if kind != self._status_sent[0]:
                self.log.info("approach: %s", out.status)
            self._status_sent = (kind, now)
            shape = SHAPE_FOR_COMMAND[self.pending.command]
            self.publish(keys.gesture_progress(self.robot),
                         GestureProgress(shape=shape, phase=f"approach: {out.status}"[:200], stamp=max(0.0, now)))
        return out.done

    def _scan_obstacles(self, pose: tuple[float, float, float], now: float):
        """Map points [m] of its latest scan's returns off the map (None without a fresh scan or a map)."""
        scan = self.last_scan
        if scan is None or self._rendezvous is None or now - scan.stamp > self.scan_obstacles.max_age_s:
            return None
        return unmapped_returns(scan.angle_min_rad, scan.angle_increment_rad, scan.ranges, pose,
                                self._rendezvous.navigator.static.clearance_at, self.scan_obstacles)

    def _status_due(self, kind: str, now: float) -> bool:
        """Whether a status of ``kind`` goes out now: it changed kind, or the last went out a period ago."""
        last_kind, last_at = self._status_sent
        return kind != last_kind or now - last_at >= APPROACH_STATUS_PERIOD_S

    def _people_boxes(self, det: Detections, cam: CameraInfo) -> list:
        """Its latest person boxes, less those its scan shows are fixtures of the map (services/dance/people.py)."""
        odom, scan = self.last_odom, self.last_scan
        pose = None if odom is None else self.frame.to_map(odom.x, odom.y, odom.yaw)
        clearance_at = None if self._rendezvous is None else self._rendezvous.navigator.static.clearance_at
        fresh = scan is not None and abs(det.frame_stamp - scan.stamp) <= MAX_DETECTION_AGE_S
        return people_boxes(det.boxes, cam, scan if fresh else None, pose, clearance_at)

    def _person_bearing(self, now: float) -> tuple[float | None, Box | None]:
        """Bearing [rad] of the largest fresh person box, and the box (None, None: no one)."""
        det, cam = self.last_detections, self.camera_info
        if det is None or cam is None or now - det.frame_stamp > MAX_DETECTION_AGE_S:
            return None, None
        boxes = [b for b in self._people_boxes(det, cam) if b.y2 - b.y1 >= self.face_person.min_box_height_px]
        if not boxes:
            return None, None
        b = max(boxes, key=lambda b: b.score * (b.y2 - b.y1))
        return pixel_bearing(0.5 * (b.x1 + b.x2), 0.5 * (b.y1 + b.y2), cam), b

    def _back_off(self, box: Box | None) -> float:
        """Speed [m/s] to back away from the person it faces while her face is cut off (FacePersonParams)."""
        odom, scan = self.last_odom, self.last_scan
        if box is None or odom is None or self.stopped:
            self._backoff_from = None
            return 0.0
        rear = math.inf if scan is None else rear_range_m(scan.angle_min_rad, scan.angle_increment_rad, scan.ranges)
        if self._backoff_from is None:
            self._backoff_from = (odom.x, odom.y)
        backed = math.hypot(odom.x - self._backoff_from[0], odom.y - self._backoff_from[1])
        v = back_off_command(box.y1, rear, backed, self.face_person)
        if v == 0.0 and box.y1 > self.face_person.head_margin_px:
            self._backoff_from = None  # her head is in view: a later cut-off may back off again
        return v

    def _people_on_map(self, pose: tuple[float, float, float], now: float) -> list[tuple[float, float]]:
        """Where the people in its latest detections stand on the map (ranged by their box's height)."""
        det, cam = self.last_detections, self.camera_info
        if det is None or cam is None or now - det.frame_stamp > MAX_DETECTION_AGE_S:
            return []
        return people_on_map(self._people_boxes(det, cam), cam, pose)

    def _idle_step(self, now: float) -> None:
        """Idle: turn to a person off the middle of the view; with nobody in view for a while and a wall of the map
        ahead, or anything right beside it, to open floor where she can stand to command it (never after a stop)."""
        person, box = self._person_bearing(now)
        w = 0.0 if self.stopped else face_person_command(person, self.face_person)
        v = self._back_off(box) if w == 0.0 else 0.0
        if v != 0.0:
            if not self._backing_off:
                self.log.info("backing off: the person in view has her face cut off by the top of the image")
            self._backing_off = True
            self._send(CmdVel(linear=v))
            return
        if self._backing_off:
            self._backing_off = False
            self._send(CmdVel())
        if person is not None:
            self._idle_since = None
        elif self._idle_since is None:
            self._idle_since = now
        opening = False
        scan = self.last_scan
        odom = self.last_odom
        if (w == 0.0 and not self.stopped and person is None and scan is not None and odom is not None
                and self._rendezvous is not None and now - self._idle_since >= self.face_open.after_s):
            if self._open_turn[0] != scan.stamp:  # once per scan (5 Hz), not per odometry sample
                # only the map's walls count as in the way (the package robot it faces, or a person, does not),
                # and whatever stands right beside it
                walls = mapped_returns(scan.ranges, scan.angle_min_rad, scan.angle_increment_rad,
                                       self.frame.to_map(odom.x, odom.y, odom.yaw),
                                       self._rendezvous.navigator.static.clearance_at)
                self._open_turn = (scan.stamp, face_open_command(scan.angle_min_rad, scan.angle_increment_rad,
                                                                 scan.ranges, self.face_open, walls))
            w = self._open_turn[1]
            opening = w != 0.0
        if w != 0.0 or self._facing_person:
            if w != 0.0 and not self._facing_person:
                self.log.info("turning to open floor" if opening else "turning to the person in view")
            self._send(CmdVel(angular=w))
        self._facing_person = w != 0.0

    def _target_bearing_range(self, now: float) -> tuple[float | None, float | None]:
        self.lidar_ranged = False  # set below only when the lidar ranges the box it returns
        det, cam = self.last_detections, self.camera_info
        if det is None or cam is None or now - det.frame_stamp > MAX_DETECTION_AGE_S:
            return None, None
        box = package_robot_box(det.boxes, self.settings.target_label)
        if box is None:
            return None, None
        scan, odom = self.last_scan, self.last_odom
        if scan is not None and abs(scan.stamp - det.frame_stamp) > MAX_DETECTION_AGE_S:
            scan = None
        on_map = self._rendezvous is not None and odom is not None
        seen = sight_package_robot(box, cam, scan, self.frame.to_map(odom.x, odom.y, odom.yaw) if on_map else None,
                                   self._rendezvous.navigator.static.clearance_at if on_map else None,
                                   self.approach_params)
        if seen.false_box:
            self.false_boxes += 1
            return None, None
        self.lidar_ranged = seen.lidar_ranged
        return seen.bearing_rad, seen.range_m

    # -- drawing -----------------------------------------------------------
    def _start_drawing(self, now: float) -> None:
        cmd = self.pending
        shape = SHAPE_FOR_COMMAND[cmd.command]
        if shape == "triangle":
            odom = self.last_odom
            if odom is None:
                self.reject("no odometry", "cannot place the target without a pose")
                self.mode = "idle"
                return
            pose = self.frame.to_map(odom.x, odom.y, odom.yaw)
            rng = self.package_range_m if math.isfinite(self.package_range_m) else self.approach_params.standoff_m
            r, theta = target_in_package_frame(cmd.target_x, cmd.target_y, pose, rng, self.dance_params)
            r_told = self.code.clamp_distance(r)
            if abs(r_told - r) > 1e-6:
                self.log.warning("target %.2f m away: the %s code can only tell %.2f m", r, self.code.name, r_told)
            try:
                speed = self.code.speed_for_distance(r_told)
            except CodeRangeError as exc:
                self.reject("target not expressible", str(exc))
                self.mode = "idle"
                return
            plan = plan_shape("triangle", theta, speed, self.dance_params)
            self.log.info("triangle: r=%.2f m theta=%.1f deg -> v=%.3f m/s, T=%.1f s", r_told, math.degrees(theta),
                          speed, plan.gesture_duration_s)
        else:
            plan = self._roomy_plan(shape)
            self.log.info("%s for %s", shape, cmd.command)
        self.controller = DanceController(plan, self.dance_params)
        self._drawing_target = (cmd.target_x, cmd.target_y) if shape == "triangle" else None
        self._package_xy = getattr(self.approacher, "package_xy", None)
        remembered = getattr(self.approacher, "remembered_people", None)
        self._people_seen = remembered() if remembered is not None else []
        self.mode, self.approacher, self.pending = "drawing", None, None

    def _roomy_plan(self, shape: str):
        """A square or circle turned so that its path keeps the messenger off the map's walls (room.py)."""
        odom = self.last_odom
        if self._rendezvous is None or odom is None:
            return plan_shape(shape, 0.0, 0.0, self.dance_params)
        need = BODIES["messenger"].obstacle_radius_m + ROOM_MARGIN_M
        plan, room = roomiest_plan(shape, self._rendezvous.navigator.static,
                                   self.frame.to_map(odom.x, odom.y, odom.yaw), need, self.dance_params)
        if room < need:
            self.log.warning("no room for a whole %s here: its path comes within %.2f m of a wall", shape, room)
        return plan

    def _send(self, cmd: CmdVel) -> None:
        cmd.stamp = max(0.0, self.clock.now())
        self.publish(keys.cmd_vel(self.robot), cmd)

    # -- loop --------------------------------------------------------------
    def step(self) -> None:
        self.frame.poll()
        cam = self.camera.take()
        if cam is not None:
            self.camera_info = cam
        det = self.detections.take()
        if det is not None:
            self.last_detections = det
        scan = self.scan_in.take()
        if scan is not None:
            self.last_scan = scan
        for cmd in self.commands.drain():
            self.on_command(cmd)
        odom = self.odom.take()
        if odom is None:
            return
        if self.last_odom is not None and odom.stamp < self.last_odom.stamp:
            self.reject("odometry went back in time", f"{odom.stamp} < {self.last_odom.stamp}")
            return
        self.last_odom = odom
        self.processed += 1
        now = odom.stamp
        if self.mode != "idle":
            self._idle_since = None  # idle counts afresh from the end of each command
        if self.mode == "idle":
            self._idle_step(now)
        if self.mode == "approaching":
            bearing, rng = self._target_bearing_range(now)
            if rng is not None:
                self._recent_ranges.append(rng)
                self.package_range_m = float(statistics.median(self._recent_ranges))
            if self._approach_step(odom, bearing, rng, now):
                self._start_drawing(now)
        if self.mode == "drawing":
            cmd, progress = self.controller.step(odom, now)
            self._send(cmd)
            self.publish(keys.gesture_progress(self.robot), progress)
            if self.controller.done:
                self.log.info("%s done", self.controller.plan.shape)
                self.last_drawn = self.controller.plan.shape
                self.sent_to = self._drawing_target
                self.mode, self.controller = "idle", None
                if MEANING_OF_SHAPE.get(self.last_drawn) == MEANS_FOLLOW_HUMAN:
                    self._start_clearing(odom, now)
        if self.mode == "clearing":
            x, y, yaw = self.frame.to_map(odom.x, odom.y, odom.yaw)
            cmd, status = self.clearing.step(DWAState(x, y, yaw, odom.linear, odom.angular), now)
            self._send(cmd)
            self._clearing_status(status, now)
            if self.clearing.done:
                self.log.info("%s", status)
                self.mode, self.clearing = "idle", None

    def _start_clearing(self, odom: Odometry, now: float) -> None:
        """After a square: step out of the package robot's way to the person it is to follow (needs the map and
        where the package robot was seen)."""
        if self._rendezvous is None or self._package_xy is None:
            return
        x, y, yaw = self.frame.to_map(odom.x, odom.y, odom.yaw)
        self.clearing = ClearWay(self._rendezvous.navigator, ClearWayParams())
        status = self.clearing.start(DWAState(x, y, yaw, odom.linear, odom.angular), self._package_xy,
                                     self._people_on_map((x, y, yaw), now), now, remembered=self._people_seen)
        self.log.info("%s", status)
        self.mode = "idle" if self.clearing.done else "clearing"
        self._clearing_status(status, now)

    def _clearing_status(self, status: str, now: float) -> None:
        kind = status.split(":")[0]
        if self._status_due(kind, now):
            self._status_sent = (kind, now)
            # a finished square's progress (the shape stays drawn), its detail saying where it goes
            self.publish(keys.gesture_progress(self.robot),
                         GestureProgress(shape=self.last_drawn or "", phase=status[:200], fraction=1.0, done=True,
                                         stamp=max(0.0, now)))


def _config_origin(path: str | None) -> tuple[float, float, float] | None:
    if not path:
        return None
    import yaml

    try:
        with open(path, encoding="utf-8") as handle:
            doc = yaml.safe_load(handle) or {}
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML") from exc
    origin = (doc.get("dance") or {}).get("odom_origin") if isinstance(doc, dict) else None
    if origin is None:
        return None
    try:
        return parse_pose(",".join(str(v) for v in origin))
    except ValueError as exc:
        raise ValueError(f"{path}: dance.odom_origin: {exc}") from None


def build_parser() -> argparse.ArgumentParser:
    """``waggle dance --robot ID [--map FILE|testbed] [--no-approach] [--odom-origin X,Y,YAW] [--standoff M]``."""
    parser = service_parser(NAME, "the messenger: approach the package robot and draw gesture shapes")
    parser.add_argument("--no-approach", action="store_true", help="skip the approach (already facing it)")
    parser.add_argument("--odom-origin", type=pose_arg, default=None, help="odometry frame's map pose X,Y,YAW")
    parser.add_argument("--map", default=None,
                        help="map_server YAML or 'testbed': navigate to the package robot around obstacles "
                             "(without: the straight line on its bearing)")
    parser.add_argument("--target-label", default="package_robot", help="detection label of the package robot")
    parser.add_argument("--standoff", type=float, default=GestureApproachParams().standoff_m,
                        help="approach distance [m]")
    return parser


def build(transport: Transport, args: argparse.Namespace) -> DanceService:
    """The service for parsed flags (``waggle dance`` runs it over zenoh, ``waggle trials`` in-process)."""
    if not 0.5 <= args.standoff <= 10.0:
        raise ValueError("--standoff must be in [0.5, 10] m")
    origin = args.odom_origin or _config_origin(args.config) or (0.0, 0.0, 0.0)
    settings = DanceServiceParams(target_label=args.target_label, approach=not args.no_approach, odom_origin=origin)
    occupancy = None
    if args.map:
        from shared.maps import MapError, load_any_map

        try:
            occupancy = load_any_map(args.map)
        except (MapError, OSError) as exc:
            raise ValueError(str(exc)) from None
    return DanceService(transport, args.robot, load_gesture_code(args.config), settings,
                        approach=GestureApproachParams(standoff_m=args.standoff), worker=args.worker,
                        occupancy=occupancy)


def main(argv: list[str] | None = None) -> int:
    return run_service(argv, build_parser(), build)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
