"""The package robot's behaviour: an explicit state machine, one per robot.

States (:attr:`shared.messages.BehaviourState.STATES`):

==================== ============================================ =========================
state                entered when                                 motion
==================== ============================================ =========================
idle                 start; goal reached; gave up                 none
watching             a messenger is tracked                       none
receiving_gesture    the tracked messenger moves (drawing), or a  none
                     triangle was read and its goal is awaited
going_to_goal        a goal (decoded triangle, or a human's       A* + DWA, P final approach
                     ``go_to``) was planned successfully
following_messenger  a circle was read, or ``follow_messenger``   P follow at a set distance
following_human      a square was read, or ``follow_me``          P follow at a set distance
stopped              a human's ``stop``: from any state, at once  emergency stop
==================== ============================================ =========================

Rules:

* **Emergency stop.** A ``stop`` command wins over everything: the very next
  :meth:`Behaviour.tick` (and every one after) outputs a zero
  :class:`~shared.messages.CmdVel` with ``emergency=True``, which the base
  brakes at its emergency deceleration (:class:`RobotLimits`
  ``estop_decel_m_s2`` documents 4 m/s^2: 0.7 m/s to rest in 0.175 s; the
  requirement, 0.2 s, needs at least 3.5 m/s^2, which is what the
  simulator's base applies). Only a new
  explicit human command (``go_to``, ``follow_me``, ``follow_messenger``)
  leaves ``stopped``; gestures and decoded goals are ignored while stopped.
* **Gestures** (their meanings are :data:`shared.vocabulary.MEANING_OF_SHAPE`).
  circle -> follow the messenger; square -> follow the human;
  triangle -> expect a goal (from the decode service); unknown or
  low-confidence shapes cause no motion and no state change beyond a status.
* **Goals.** Planned at once with A*; an invalid or unreachable goal causes
  no motion and a status naming the reason.
* **Never act on stale or bad data.** No fresh odometry: no motion. A follow
  target not seen for ``track_timeout_s``: no motion (``target lost``), and
  after ``follow_lost_s`` back to watching. Every command is checked against
  the map and the tracked obstacles before it is sent (DWA's check); when
  DWA finds no admissible velocity the robot brakes at the emergency rate.
* **Following** uses the depth track (TrackEstimate) when there is one, and
  otherwise the detection box (:meth:`Behaviour.on_detections`, box-size
  ranging as in the paper).
* **Commands only while in control** (see :class:`~services.plan.behaviour_params.Decision`).

:class:`services.plan.messenger_behaviour.MessengerBehaviour` is the
messenger robot's counterpart: state and emergency stop only. Squaring up
to a messenger before its gesture is its own small machine,
:class:`services.plan.square_up.SquareUp`.

The machine is pure logic over messages and the caller's clock (sim or
sensor time); :mod:`services.plan.service` wires it to zenoh.

Examples
--------
>>> from shared.messages import Classification, HumanCommand
>>> b = Behaviour()
>>> b.tick(0.0).state.state
'idle'
>>> b.on_classification(Classification(shape="circle", confidence=0.9), now=0.1)
True
>>> b.state
'following_messenger'
>>> b.on_command(HumanCommand(command="stop", confidence=0.9), now=0.2)
True
>>> out = b.tick(0.2); out.state.state, out.cmd.emergency, out.cmd.linear
('stopped', True, 0.0)
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass

import numpy as np

from shared.maps import OccupancyMap
from shared.messages import (
    BehaviourState,
    CameraInfo,
    Classification,
    CmdVel,
    Detections,
    Goal,
    HumanCommand,
    LaserScan,
    Odometry,
    TrackEstimate,
)
from shared.vocabulary import MEANING_OF_SHAPE, MEANS_FOLLOW_HUMAN, MEANS_FOLLOW_MESSENGER, MEANS_GO_TO_GOAL, UNKNOWN

from .behaviour_params import (  # re-exported: what callers import from here
    FOLLOW_HUMAN,
    FOLLOW_MESSENGER,
    GOING,
    IDLE,
    RECEIVING,
    STOPPED,
    WATCHING,
    BehaviourParams,
    Decision,
)
from .costmap import Disc
from .dwa import DWAState
from .follow import BoxRange, box_range_bearing
from .following import Following
from .look_round import LookRound
from .navigate import Navigator
from .scan_obstacles import remember, unmapped_returns
from .square_up import SquareUp


@dataclass
class _BoxTarget:
    where: BoxRange
    received: float  # [s] caller time when it arrived
    stamp: float  # [s] sensor time of the frame
    range_rate: float = 0.0  # [m/s] smoothed d(range)/dt


@dataclass
class _Track:
    msg: TrackEstimate
    received: float  # [s] caller time when it arrived
    vx_map: float = 0.0  # [m/s] map-frame velocity by finite differences of map_x/map_y
    vy_map: float = 0.0


class Behaviour(Following):
    """One robot's state machine; see the module docstring."""

    def __init__(self, occupancy: OccupancyMap | None = None, params: BehaviourParams | None = None) -> None:
        self.params = params or BehaviourParams()
        self.navigator = Navigator(occupancy, self.params.nav) if occupancy is not None else None
        # the odometry frame on the map: the start pose until the localize service corrects it (the service sets it)
        self.origin: tuple[float, float, float] = tuple(self.params.start_pose)
        self.state = IDLE
        self.detail = "waiting for a messenger"
        self.entered_at = 0.0
        self._odom: Odometry | None = None
        self._odom_received = -math.inf
        # [m, m, s] map points of its scan's returns off the map's walls, with those it can no longer see
        self._scan_points = np.zeros((0, 3))
        self._scan_received = -math.inf
        self._tracks: dict[str, list[_Track]] = {}  # per label: several people or robots may be tracked
        self._boxes: dict[str, _BoxTarget] = {}  # per label: the best box of the latest frame (no-depth fallback)
        self._seen_heading: dict[str, float] = {}  # per label: [rad] map heading it was last seen at, from here
        self._expect_goal_until = -math.inf
        self._last_target_seen = -math.inf
        # following: (when planned [s], the target's map position [m], the route or None) round an obstacle
        self._follow_path: tuple[float, tuple[float, float], object] | None = None
        self._was_controlling = False
        self._messenger_seen_at: tuple[float, float] | None = None  # [m] map frame, where it was last tracked
        self._facing = False  # turning towards the messenger's last position
        self._turning = False  # this tick turns in place to keep the messenger in view
        self._messenger_last_seen = 0.0  # [s] when a messenger track last arrived
        self._messenger_moved_at = -math.inf  # [s] when a messenger was last seen moving at gesture speed
        self._messenger_at_gesture: tuple[float, float] | None = None  # [m] where it was when its gesture was read
        self._gesture_read_at = -math.inf  # [s] when that was
        # Once per gesture, face a messenger that came to rest in front of it head-on (services/plan/square_up.py).
        p = self.params
        self._square_up = SquareUp(p.head_on_tolerance_rad, p.head_on_range_m, p.head_on_moved_m, p.gesture_speed_m_s)
        self._look = LookRound(p.search_after_s, p.search_rate_rad_s, p.search_pause_s)
        self.notes: collections.deque[str] = collections.deque(maxlen=16)  # things worth a log line (service drains)

    # ------------------------------------------------------------------ state
    def _enter(self, state: str, detail: str, now: float) -> None:
        if state != self.state:
            self.entered_at = now
            if self.navigator is not None and state != GOING:
                self.navigator.clear()
            if state in (FOLLOW_MESSENGER, FOLLOW_HUMAN):
                self._last_target_seen = now
                self._follow_path = None
        self.state = state
        self.detail = detail

    # ------------------------------------------------------------------ pose
    def pose(self, now: float) -> DWAState | None:
        """The robot's map pose and velocities from odometry and :attr:`origin`; None if stale or absent."""
        odom = self._odom
        if odom is None or now - self._odom_received > self.params.odom_timeout_s:
            return None
        sx, sy, syaw = self.origin
        c, s = math.cos(syaw), math.sin(syaw)
        return DWAState(x=sx + c * odom.x - s * odom.y, y=sy + s * odom.x + c * odom.y,
                        yaw=math.remainder(syaw + odom.yaw, 2 * math.pi), v=odom.linear, w=odom.angular)

    # ------------------------------------------------------------------ inputs
    def on_odometry(self, odom: Odometry, now: float) -> bool:
        """Latest odometry (odom frame; composed with ``start_pose``)."""
        values = (odom.x, odom.y, odom.yaw, odom.linear, odom.angular)
        if not all(math.isfinite(v) for v in values):
            return False
        self._odom = odom
        self._odom_received = now
        return True

    def on_scan(self, scan: LaserScan, now: float) -> bool:
        """Its own lidar: the returns off the map's walls are obstacles while it drives (scan_obstacles)."""
        if not (math.isfinite(scan.angle_min_rad) and math.isfinite(scan.angle_increment_rad)):
            return False
        pose = self.pose(now)
        if pose is None or self.navigator is None:
            return True
        sp = self.params.scan_obstacles
        new = unmapped_returns(scan.angle_min_rad, scan.angle_increment_rad, scan.ranges,
                               (pose.x, pose.y, pose.yaw), self.navigator.static.clearance_at, sp)
        angle_max = scan.angle_min_rad + scan.angle_increment_rad * max(len(scan.ranges) - 1, 0)
        self._scan_points = remember(self._scan_points, new, now, (pose.x, pose.y, pose.yaw), scan.angle_min_rad,
                                     angle_max, scan.range_min_m, sp)
        self._scan_received = now
        return True

    def on_track(self, track: TrackEstimate, now: float) -> bool:
        """A tracked robot or person (observer frame, and map frame when known)."""
        if not all(math.isfinite(v) for v in (track.x, track.y, track.vx, track.vy)):
            return False
        label = track.label
        p = self.params
        pose = self.pose(now)
        if pose is not None:
            self._seen_heading[label] = pose.yaw + math.atan2(track.y, track.x)
        known = [t for t in self._tracks.get(label, []) if now - t.received <= p.track_timeout_s * 4]
        old = self._associate(known, track)
        entry = _Track(msg=track, received=now)
        if old is not None:
            known.remove(old)
            if math.isfinite(track.map_x) and math.isfinite(old.msg.map_x):
                dt = track.stamp - old.msg.stamp
                if dt > 1e-3:
                    a = p.velocity_smoothing
                    vx = (1 - a) * old.vx_map + a * (track.map_x - old.msg.map_x) / dt
                    vy = (1 - a) * old.vy_map + a * (track.map_y - old.msg.map_y) / dt
                    scale = min(1.0, p.max_target_speed_m_s / max(math.hypot(vx, vy), 1e-9))
                    entry.vx_map, entry.vy_map = vx * scale, vy * scale
                else:
                    entry.vx_map, entry.vy_map = old.vx_map, old.vy_map
        known.append(entry)
        self._tracks[label] = known[-p.max_tracks_per_label:]
        if label in self.params.messenger_labels and track.valid:
            self._messenger_last_seen = now
            self._look.seen()
            pose = self.pose(now)
            seen = None
            if pose is not None:  # in this robot's own map frame, whatever frame the tracker used
                c, s_ = math.cos(pose.yaw), math.sin(pose.yaw)
                seen = (pose.x + c * track.x - s_ * track.y, pose.y + s_ * track.x + c * track.y)
                # while turning back to it, a "messenger" far from where it was is a false detection
                if not (self._facing and self._messenger_seen_at is not None
                        and math.dist(seen, self._messenger_seen_at) > self.params.messenger_gate_m):
                    self._messenger_seen_at = seen
            self._square_up.saw(seen, math.hypot(track.vx, track.vy))
            if math.hypot(track.vx, track.vy) >= self.params.gesture_speed_m_s:
                self._messenger_moved_at = now
            if self.state == IDLE:
                self._enter(WATCHING, f"watching {label}", now)
            elif (self.state == WATCHING and not self._turning
                  and math.hypot(track.vx, track.vy) >= self.params.gesture_speed_m_s):
                # (not while this robot turns: a track just picked up mid-turn has a poor velocity yet)
                self._enter(RECEIVING, f"{label} is moving: reading its gesture", now)
        return True

    def on_detections(self, detections: Detections, info: CameraInfo, now: float) -> bool:
        """Detection boxes: the follow fallback when there is no depth track (box-size ranging, as in the paper).

        Keeps, per label, the highest-scoring box's range and bearing
        (:func:`services.plan.follow.box_range_bearing`) and its range rate.
        """
        p = self.params
        if detections.width != info.width or detections.height != info.height:
            return False
        best: dict[str, object] = {}
        for box in detections.boxes:
            if box.label in p.target_height_m and box.score >= p.min_box_score:
                if box.label not in best or box.score > best[box.label].score:
                    best[box.label] = box
        stamp = detections.frame_stamp if detections.frame_stamp > 0 else now  # sensor time of the frame
        for label, box in best.items():
            where = box_range_bearing(box, info, p.target_height_m[label], p.near_surface_m.get(label, 0.0),
                                      p.target_width_m.get(label, math.nan))
            if not math.isfinite(where.range_m):
                continue
            old = self._boxes.get(label)
            target = _BoxTarget(where=where, received=now, stamp=stamp)
            if old is not None and now - old.received <= p.track_timeout_s and stamp > old.stamp:
                rate = (where.range_m - old.where.range_m) / (stamp - old.stamp)
                a = p.velocity_smoothing
                target.range_rate = (1 - a) * old.range_rate + a * max(-p.max_target_speed_m_s,
                                                                       min(p.max_target_speed_m_s, rate))
            self._boxes[label] = target
            pose = self.pose(now)
            if pose is not None:
                self._seen_heading[label] = pose.yaw + where.bearing_rad
        return True

    def on_classification(self, result: Classification, now: float) -> bool:
        """A classified gesture. Returns True if it changed what the robot does."""
        self._square_up.reset()  # square up again for the next one
        self._messenger_at_gesture, self._gesture_read_at = self._messenger_seen_at, now
        if self.state == STOPPED:
            self.detail = f"stopped: ignored a {result.shape} gesture (only a human command resumes)"
            return False
        if result.shape == UNKNOWN or result.confidence < self.params.min_shape_confidence:
            why = f": {result.reason}" if result.reason else ""
            self.detail = f"ignored gesture {result.shape!r} (confidence {result.confidence:.2f}{why}): no motion"
            return False
        meaning = MEANING_OF_SHAPE.get(result.shape)  # what the shape tells this robot (shared.vocabulary)
        if meaning == MEANS_FOLLOW_MESSENGER:
            self._enter(FOLLOW_MESSENGER, f"{result.shape}: following the messenger", now)
        elif meaning == MEANS_FOLLOW_HUMAN:
            self._enter(FOLLOW_HUMAN, f"{result.shape}: following the human", now)
        elif meaning == MEANS_GO_TO_GOAL:
            self._expect_goal_until = now + self.params.goal_wait_s
            if self.state != GOING:
                self._enter(RECEIVING, f"{result.shape}: waiting for its goal", now)
        else:  # a meaning added to the vocabulary but not to the behaviour
            self.detail = f"no behaviour for shape {result.shape!r} ({meaning}): no motion"
            return False
        return True

    def on_goal(self, goal: Goal, now: float) -> bool:
        """A map goal (decoded from a triangle). Plans at once; False if refused."""
        if self.state == STOPPED:
            self.detail = "stopped: ignored a decoded goal (only a human command resumes)"
            return False
        return self._go_to(goal.x, goal.y, now, "goal")

    def on_command(self, command: HumanCommand, now: float) -> bool:
        """A debounced human command. ``stop`` acts immediately from any state."""
        p = self.params
        if command.command == "stop":
            if command.confidence < p.min_stop_confidence:
                return False
            self._enter(STOPPED, f"emergency stop by {command.human or 'a human'}", now)
            return True
        if command.confidence < p.min_command_confidence or command.command in ("none", "package"):
            return False
        if command.command not in p.human_commands:
            return False
        if command.command == "follow_me":
            self._enter(FOLLOW_HUMAN, f"following {command.human or 'the human'} (follow me)", now)
            return True
        if command.command == "follow_messenger":
            self._enter(FOLLOW_MESSENGER, "following the messenger (human command)", now)
            return True
        if command.command == "go_to":
            return self._go_to(command.target_x, command.target_y, now, "go_to target")
        return False

    def _go_to(self, x: float, y: float, now: float, what: str) -> bool:
        after = IDLE if self.state in (GOING, FOLLOW_HUMAN, FOLLOW_MESSENGER, STOPPED) else self.state
        if self.navigator is None:
            self._enter(after, f"{what} refused: no map loaded; no motion", now)
            return False
        if not (math.isfinite(x) and math.isfinite(y)):
            self._enter(after, f"{what} invalid: ({x}, {y}) is not finite; no motion", now)
            return False
        pose = self.pose(now)
        if pose is None:
            self._enter(after, f"{what} ({x:.2f}, {y:.2f}) refused: no fresh odometry; no motion", now)
            return False
        result = self.navigator.set_goal((x, y), pose, now, self._discs(now))
        if not result.ok:
            self._enter(after, f"{what} ({x:.2f}, {y:.2f}) {result.status}: {result.reason}; no motion", now)
            return False
        self._expect_goal_until = -math.inf
        self._enter(GOING, f"going to ({x:.2f}, {y:.2f}): {result.length_m:.1f} m route", now)
        return True

    # ------------------------------------------------------------------ obstacles
    def _associate(self, known: list[_Track], track: TrackEstimate) -> _Track | None:
        """The remembered track this estimate continues (nearest within the gate), or None.

        Positions are compared in the map frame when both have one, else in the observer frame.
        """
        best, best_d = None, self.params.association_gate_m
        for t in known:
            if math.isfinite(track.map_x) and math.isfinite(t.msg.map_x):
                d = math.hypot(track.map_x - t.msg.map_x, track.map_y - t.msg.map_y)
            else:
                d = math.hypot(track.x - t.msg.x, track.y - t.msg.y)
            if d <= best_d:
                best, best_d = t, d
        return best

    def _all_tracks(self) -> list[_Track]:
        return [t for tracks in self._tracks.values() for t in tracks]

    def _fresh_tracks(self, now: float) -> list[_Track]:
        return [t for t in self._all_tracks()
                if t.msg.valid and now - t.received <= self.params.track_timeout_s]

    def _obstacles(self, now: float, exclude: tuple[str, ...] = ()) -> tuple[np.ndarray, list[Disc]]:
        rows, discs = [], []
        for t in self._fresh_tracks(now):
            if t.msg.label in exclude or not (math.isfinite(t.msg.map_x) and math.isfinite(t.msg.map_y)):
                continue
            r = self.params.obstacle_radius_m.get(t.msg.label, self.params.default_obstacle_radius_m)
            rows.append((t.msg.map_x, t.msg.map_y, r, t.vx_map, t.vy_map))
            discs.append(Disc(t.msg.map_x, t.msg.map_y, r))
        return (np.array(rows) if rows else np.zeros((0, 5))), discs

    def _with_scan(self, now: float, dynamic: np.ndarray, discs: list[Disc],
                   target_xy: tuple[float, float] | None = None) -> tuple[np.ndarray, list[Disc]]:
        """The obstacles with what its scan shows off the map (a robot it does not track: the messenger that just
        drew, or one that came up beside it, out of its camera's view), less the returns by ``target_xy`` [m]
        (the target it follows); nothing of a scan older than ``max_age_s``."""
        sp = self.params.scan_obstacles
        pts = self._scan_points[:, :2]
        if target_xy is not None and len(pts):
            pts = pts[np.hypot(pts[:, 0] - target_xy[0], pts[:, 1] - target_xy[1]) > sp.target_clear_m]
        if not len(pts) or now - self._scan_received > sp.max_age_s:
            return dynamic, discs
        dynamic = np.vstack([dynamic, np.column_stack([pts, np.full(len(pts), sp.radius_m), np.zeros((len(pts), 2))])])
        return dynamic, discs + [Disc(float(x), float(y), sp.radius_m) for x, y in pts]  # replans go round them

    def _discs(self, now: float) -> list[Disc]:
        return self._obstacles(now)[1]

    # ------------------------------------------------------------------ output
    def tick(self, now: float) -> Decision:
        """Decide this period's command; call at the control rate (e.g. 10 Hz)."""
        v, w, emergency = self._decide(now)
        if not (math.isfinite(v) and math.isfinite(w)):  # never publish garbage
            v, w = 0.0, 0.0
        controlling = self.state in (GOING, FOLLOW_MESSENGER, FOLLOW_HUMAN, STOPPED) or self._turning
        in_control = controlling or self._was_controlling
        self._was_controlling = controlling
        cmd = CmdVel(linear=float(v), angular=float(w), emergency=emergency, stamp=max(now, 0.0))
        return Decision(cmd=cmd, state=BehaviourState(state=self.state, detail=self.detail[:200], stamp=max(now, 0.0)),
                        in_control=in_control)

    def _decide(self, now: float) -> tuple[float, float, bool]:
        p = self.params
        if self.state == STOPPED:
            return 0.0, 0.0, True
        self._turning = False
        if self.state in (WATCHING, RECEIVING):
            w = self._face_messenger(now)
            if w is not None:
                self._turning = True
                return 0.0, w, False
        if self.state == IDLE:
            w = self._look_round(now)
            if w is not None:
                self._turning = True
                return 0.0, w, False
        if self.state == WATCHING:
            last = max((t.received for t in self._all_tracks() if t.msg.label in p.messenger_labels and t.msg.valid),
                       default=self.entered_at)
            last = max(last, self.entered_at)
            if now - last > p.watch_timeout_s:
                self._enter(IDLE, f"no messenger seen for {now - last:.0f} s", now)
            return 0.0, 0.0, False
        if self.state == RECEIVING:
            if self._expect_goal_until > -math.inf and now > self._expect_goal_until:
                self._expect_goal_until = -math.inf
                self._enter(WATCHING, "triangle read but no goal arrived: no motion", now)
            elif (self._expect_goal_until == -math.inf
                  and now - max(self.entered_at, self._messenger_moved_at) > p.gesture_timeout_s):
                self._enter(WATCHING, "no gesture classified: back to watching", now)
            return 0.0, 0.0, False
        if self.state == GOING:
            return self._drive(now)
        if self.state in (FOLLOW_MESSENGER, FOLLOW_HUMAN):
            return self._follow(now)
        return 0.0, 0.0, False

    def _drive(self, now: float) -> tuple[float, float, bool]:
        pose = self.pose(now)
        if pose is None or self.navigator is None:
            self.detail = "going to goal: no fresh odometry, holding still"
            return 0.0, 0.0, False
        dynamic, discs = self._with_scan(now, *self._obstacles(now))
        out = self.navigator.step(pose, now, dynamic, discs)
        if out.status == "arrived":
            face = self.params.face_messenger and self._messenger_seen_at is not None
            if face:
                mx, my = self._messenger_seen_at
                self._enter(WATCHING, f"{out.detail}; turning to face where the messenger was last seen "
                                      f"({mx:.2f}, {my:.2f})", now)
            else:
                self._enter(IDLE, out.detail, now)
            self._facing = face
            return 0.0, 0.0, False
        if out.status in ("unreachable", "idle"):
            self._enter(IDLE, f"{out.detail}; no motion", now)
            return 0.0, 0.0, False
        self.detail = f"{out.status}: {out.detail}"
        if out.brake:  # an obstacle appeared inside the braking distance: brake at the emergency rate
            return 0.0, 0.0, True
        return out.v, out.w, False

    def _look_round(self, now: float) -> float | None:
        """Idle without a messenger in sight: the turn rate of a look round (:mod:`services.plan.look_round`)."""
        pose = self.pose(now)
        if pose is None:
            return None
        w = self._look.step(now, pose.yaw, self._messenger_last_seen)
        if w is not None or self._look.detail.startswith("looked round"):
            self.detail = self._look.detail
        return w

    def _face_messenger(self, now: float) -> float | None:
        """Turn rate [rad/s] that keeps the messenger in view, or None when no turn is needed.

        After a goal (``_facing``) the robot turns towards where it last saw the messenger until it faces
        that spot; otherwise a tracked messenger (the track nearest that spot) is kept within
        ``keep_in_view_rad``, and while a gesture is being read a lost one is looked for where it was.
        """
        p = self.params
        pose = self.pose(now)
        if pose is None:
            return None
        seen = self._messenger_seen_at

        def towards(x: float, y: float) -> float:
            return math.remainder(math.atan2(y - pose.y, x - pose.x) - pose.yaw, 2 * math.pi)

        fresh = [t for t in self._fresh_tracks(now) if t.msg.label in p.messenger_labels and t.msg.valid]
        if self._facing and seen is not None:
            error, tolerance = towards(*seen), p.face_tolerance_rad
            if abs(error) <= tolerance:
                self._facing = False
                self.entered_at = now  # the watch timeout counts from when it faces the spot
                self.detail = "facing where the messenger was last seen"
                return None
        elif fresh:
            def distance_to_seen(t: _Track) -> float:
                if seen is None:
                    return -t.received
                c, s_ = math.cos(pose.yaw), math.sin(pose.yaw)
                return math.dist((pose.x + c * t.msg.x - s_ * t.msg.y, pose.y + s_ * t.msg.x + c * t.msg.y), seen)

            target = min(fresh, key=distance_to_seen).msg
            error = math.atan2(target.y, target.x)
            square = self._square_up.step(error, math.hypot(target.x, target.y), math.hypot(target.vx, target.vy),
                                          self._messenger_seen_at)
            self.notes.extend(square.notes)
            if square.detail:
                self.detail = square.detail
            # squaring up: face it head-on; otherwise only keep it in view
            tolerance = p.keep_in_view_rad if square.tolerance_rad is None else square.tolerance_rad
        elif self.state == RECEIVING and seen is not None:
            error, tolerance = towards(*seen), p.face_tolerance_rad
        else:
            return None
        if abs(error) <= tolerance:
            return None
        return max(-p.face_rate_rad_s, min(p.face_rate_rad_s, 1.5 * error))
