"""``waggle demo``: the paper's whole task flow, end to end, as separate processes over zenoh.

It starts the simulator bridge and one full stack per robot (every service
its own process, each robot in its own zenoh domain, exactly as
``compose.yaml`` defines them, through :mod:`shared.supervisor`), then plays
the human and judges what the robots do:

1. ``startup``: every service of both robots is alive (liveliness, per domain).
2. ``point``: the human points at a destination; the messenger reads ``go_to``.
3. ``triangle``: the messenger approaches the package robot, faces it and draws the triangle.
4. ``decode``: the package robot classifies the triangle and decodes a map goal.
5. ``go_to_goal``: the package robot plans and drives to the decoded goal.
6. ``circle``: the human orders "follow the messenger"; the messenger draws a circle;
   the package robot reads it and follows the messenger.
7. ``follow_messenger``: it holds its set distance behind the messenger.
8. ``square``: the human orders "follow me"; the messenger draws a square; the package
   robot reads it and follows the human.
9. ``follow_human``: the human walks away and the package robot follows.
10. ``stop``: the human crosses her arms (stop); everything halts.
11. ``isolation``: subscribers on ``**`` in each robot's domain (liveliness all along,
    data during phases 3-4 and 9-10) saw no key of the other robot's stack.

The judge reads ground truth on the simulator's truth domain and each
robot's published state on that robot's domain, through one session per
domain, so it never bridges two robots. The human is played through the
simulator's ``sim/control/human/<name>`` key (event-driven, like a person who
waits to see what the robots do). Robots learn nothing from the judge.

Output: one progress line per phase (sim time and what each robot
believes), ``report.json``, ``topview.png`` and ``gestures.json`` (every classified trace) in ``--out``. Exit 0 on
success; otherwise 1 with the failed phase, what was expected and what was
seen. The mission geometry (who gestures, where she points, where she walks)
comes from the scenario's ``mission:`` section (see ``sim_bridge/scenarios/mission.yaml``).
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from shared import keys
from shared.messages import (
    BehaviourState,
    Classification,
    GestureProgress,
    Goal,
    HumanCommand,
    HumanControl,
    MessageError,
    SimPoses,
    decode,
    encode,
)

log = logging.getLogger("waggle.demo")

DEFAULT_SCENARIO = Path(__file__).with_name("scenarios") / "mission.yaml"
PACKAGE_SERVICES = ("pose", "detect", "track", "classify", "decode", "plan")
MESSENGER_SERVICES = ("pose", "detect", "track", "dance", "plan")
CLEARANCE_CELL_M = 0.05  # [m] cell of the judge's wall-distance field (where the human can walk)


class DemoError(RuntimeError):
    """A phase that did not do what was expected: which phase, expected, seen."""

    def __init__(self, phase: str, expected: str, seen: str) -> None:
        super().__init__(f"phase {phase!r} failed: expected {expected}; saw {seen}")
        self.phase, self.expected, self.seen = phase, expected, seen


# --------------------------------------------------------------------------
# Mission description
# --------------------------------------------------------------------------


@dataclass
class Mission:
    """What the human does, from the scenario's ``mission:`` section."""

    package: str = "package"
    messenger: str = "messenger"
    human: str = "alice"
    point_body: str = "point_right"  # the pose that points at the destination
    destination: tuple[float, float] = (7.5, 4.4)  # [m] where she points (the intended goal)
    walk_to: tuple[float, float] = (5.0, 1.8)  # [m] where she walks while the package robot follows her
    goal_tolerance_m: float = 0.5  # [m] decoded goal error accepted
    follow_messenger_m: float = 2.5  # [m] the package robot's set distance (its default)
    follow_human_m: float = 3.0  # [m] (the package robot's default)
    follow_tolerance_m: float = 0.4  # [m]
    gesture_code: dict = field(default_factory=dict)  # the robots' shared gesture_code config section
    stop_body: str = "stop_crossed"  # arms crossed: in view of the package robot's down-tilted camera at 3 m
    package_human_commands: list = field(default_factory=list)  # besides stop, what the package robot takes from a human


def load_mission(data: dict, stations: dict[str, tuple[float, float, float]]) -> Mission:
    section = data.get("mission") or {}
    if not isinstance(section, dict):
        raise ValueError("scenario field 'mission' must be a mapping")
    mission = Mission()
    for name, value in section.items():
        if not hasattr(mission, name):
            raise ValueError(f"scenario field 'mission.{name}': unknown (allowed: {', '.join(vars(mission))})")
        if name in ("destination", "walk_to"):
            if isinstance(value, str):
                if value not in stations:
                    raise ValueError(f"scenario field 'mission.{name}': unknown station {value!r}")
                value = stations[value][:2]
            if not (isinstance(value, (list, tuple)) and len(value) == 2):
                raise ValueError(f"scenario field 'mission.{name}': must be [x, y] or a station name")
            value = (float(value[0]), float(value[1]))
        setattr(mission, name, value)
    return mission


# --------------------------------------------------------------------------
# The judge's view of the world
# --------------------------------------------------------------------------


@dataclass
class Seen:
    """Everything the judge has observed, appended by zenoh callbacks (under ``lock``)."""

    lock: threading.Lock = field(default_factory=threading.Lock)
    sim_t: float = 0.0
    poses: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    trails: dict[str, list[tuple[float, float, float, float]]] = field(default_factory=dict)  # name -> [(t, x, y, yaw)]
    speeds: dict[str, float] = field(default_factory=dict)  # [m/s] from successive truth poses
    states: dict[str, BehaviourState] = field(default_factory=dict)
    commands: dict[str, list[HumanCommand]] = field(default_factory=dict)
    progress: list[GestureProgress] = field(default_factory=list)
    shapes: list[Classification] = field(default_factory=list)
    goals: list[Goal] = field(default_factory=list)
    bad: int = 0
    # isolation: per robot domain, key owner -> [samples, one example key] seen by the subscribers on ``**``
    owners: dict[str, dict[str, list]] = field(default_factory=dict)


def key_owner(key: str) -> str:
    """Whose a key is: the robot id of ``waggle/<robot>/...``, else its first chunk (``sim`` for the world's own).

    >>> key_owner("waggle/messenger/camera/rgb"), key_owner("sim/clock"), key_owner("waggle")
    ('messenger', 'sim', 'waggle')
    """
    parts = key.split("/")
    if parts[0] == keys.ROOT and len(parts) > 1:
        return parts[1]
    return parts[0]


def isolation_breaches(domain_robot: str, owners: dict[str, list]) -> dict[str, list]:
    """The owners seen in ``domain_robot``'s domain that are neither that robot nor the simulated world.

    >>> isolation_breaches("package", {"package": [9, "waggle/package/odom"], "sim": [2, "sim/clock"]})
    {}
    >>> isolation_breaches("package", {"messenger": [1, "waggle/messenger/base/cmd_vel"]})
    {'messenger': [1, 'waggle/messenger/base/cmd_vel']}
    """
    return {o: v for o, v in owners.items() if o not in (domain_robot, keys.SIM_ROOT)}


class Judge:
    """One zenoh session per domain; callbacks only store what they see."""

    def __init__(self, endpoints: dict[str, str], mission: Mission, truth_domain: str = "sim") -> None:
        from shared.service import ZenohTransport, open_session
        from shared.zenoh_config import ZenohSettings

        self.mission = mission
        self.seen = Seen()
        self.sessions = {d: open_session(ZenohSettings(connect=[ep], multicast=False)) for d, ep in endpoints.items()}
        self.transports = {d: ZenohTransport(s) for d, s in self.sessions.items()}
        self.truth = self.transports[truth_domain]
        self.truth.subscribe(keys.sim_truth_poses(), self._on_poses)
        for robot in (mission.package, mission.messenger):
            t = self.transports[robot]
            t.subscribe(keys.behaviour_state(robot), self._store(robot, BehaviourState, self._on_state))
            t.subscribe(keys.human_command(robot), self._store(robot, HumanCommand, self._on_command))
        self.transports[mission.messenger].subscribe(keys.gesture_progress(mission.messenger),
                                                     self._store(mission.messenger, GestureProgress, self._on_progress))
        pkg = self.transports[mission.package]
        pkg.subscribe(keys.shape(mission.package), self._store(mission.package, Classification, self._on_shape))
        pkg.subscribe(keys.goal(mission.package), self._store(mission.package, Goal, self._on_goal))
        # Isolation: in each robot's domain, liveliness on ``**`` all along and data on ``**`` during the
        # busiest phases (every camera frame of a robot passes; the payloads are never copied or decoded).
        self.robot_domains = (mission.package, mission.messenger)
        self._everything: dict[str, object] = {}
        self._handles: list = []
        for robot in self.robot_domains:
            self.seen.owners[robot] = {}
            self._handles.append(self.sessions[robot].liveliness().declare_subscriber("**", self._owner_seen(robot),
                                                                                       history=True))

    def _owner_seen(self, domain: str) -> Callable:
        def callback(sample) -> None:
            key = str(sample.key_expr)
            with self.seen.lock:
                entry = self.seen.owners[domain].setdefault(key_owner(key), [0, key])
                entry[0] += 1

        return callback

    def watch_everything(self, on: bool) -> None:
        """Start (or stop) the data subscribers on ``**`` in each robot's domain."""
        for robot in self.robot_domains:
            handle = self._everything.pop(robot, None)
            if handle is not None:
                handle.undeclare()
            if on:
                self._everything[robot] = self.sessions[robot].declare_subscriber("**", self._owner_seen(robot))

    def isolation(self) -> dict:
        """Per robot domain: the owners of every key seen there, and the breaches (keys of another robot)."""
        with self.seen.lock:
            return {robot: {"owners": {o: v[0] for o, v in sorted(self.seen.owners[robot].items())},
                            "breaches": {o: v[1] for o, v in isolation_breaches(robot, self.seen.owners[robot]).items()}}
                    for robot in self.robot_domains}

    def _store(self, robot: str, cls, handler: Callable):
        def callback(_key: str, payload: bytes) -> None:
            try:
                msg = decode(payload, cls)
            except MessageError:
                with self.seen.lock:
                    self.seen.bad += 1
                return
            with self.seen.lock:
                handler(robot, msg)

        return callback

    def _on_poses(self, _key: str, payload: bytes) -> None:
        try:
            msg = decode(payload, SimPoses)
        except MessageError:
            return
        with self.seen.lock:
            s = self.seen
            for p in msg.poses:
                if "/" in p.name:
                    continue
                trail = s.trails.setdefault(p.name, [])
                if trail and msg.stamp > trail[-1][0]:
                    dt = msg.stamp - trail[-1][0]
                    s.speeds[p.name] = math.hypot(p.x - trail[-1][1], p.y - trail[-1][2]) / dt
                if not trail or msg.stamp > trail[-1][0]:
                    trail.append((msg.stamp, p.x, p.y, p.yaw))
                s.poses[p.name] = (p.x, p.y, p.yaw)
            s.sim_t = max(s.sim_t, msg.stamp)

    def _on_state(self, robot: str, msg: BehaviourState) -> None:
        self.seen.states[robot] = msg

    def _on_command(self, robot: str, msg: HumanCommand) -> None:
        if msg.command != "none":
            self.seen.commands.setdefault(robot, []).append(msg)

    def _on_progress(self, _robot: str, msg: GestureProgress) -> None:
        self.seen.progress.append(msg)

    def _on_shape(self, _robot: str, msg: Classification) -> None:
        self.seen.shapes.append(msg)

    def _on_goal(self, _robot: str, msg: Goal) -> None:
        self.seen.goals.append(msg)

    # --- acting as the human ------------------------------------------------
    def human(self, body: str = "", x: float = math.nan, y: float = math.nan, heading_rad: float = math.nan,
              walk_speed_m_s: float = 0.8) -> None:
        msg = HumanControl(human=self.mission.human, body=body, x=x, y=y, heading_rad=heading_rad,
                           walk_speed_m_s=walk_speed_m_s, stamp=self.now())
        self.truth.publish(keys.sim_human_control(self.mission.human), encode(msg))

    # --- reading ----------------------------------------------------------------
    def now(self) -> float:
        with self.seen.lock:
            return self.seen.sim_t

    def pose(self, name: str) -> tuple[float, float, float] | None:
        with self.seen.lock:
            return self.seen.poses.get(name)

    def state(self, robot: str) -> str:
        with self.seen.lock:
            st = self.seen.states.get(robot)
            return f"{st.state} ({st.detail})" if st and st.detail else (st.state if st else "no state yet")

    def alive(self, robot: str) -> set[str]:
        found = self.transports[robot].alive(keys.alive_pattern(robot), timeout_s=0.5)
        return {keys.parse_alive(k)[1] for k in found}

    def close(self) -> None:
        self.watch_everything(False)
        for handle in self._handles:
            handle.undeclare()
        for t in self.transports.values():
            t.close()
        for s in self.sessions.values():
            s.close()


# --------------------------------------------------------------------------
# Phases
# --------------------------------------------------------------------------


@dataclass
class PhaseResult:
    name: str
    ok: bool
    sim_t_start: float
    sim_t_end: float
    detail: str


class Mission_Runner:  # noqa: N801 - reads as "the mission runner"
    """Plays the human, waits for each phase and judges it."""

    def __init__(self, judge: Judge, mission: Mission, static, wall_deadline: float,
                 alive_check: Callable[[], str | None]) -> None:
        self.judge = judge
        self.m = mission
        self.static = static
        self.wall_deadline = wall_deadline
        self.alive_check = alive_check
        self.phases: list[PhaseResult] = []
        self.intended = mission.destination
        self.arm_offset_rad = 0.0  # direction of the pointing arm relative to her heading [rad]
        self.decoded: tuple[float, float] | None = None
        self.reached = False
        self._clearance: np.ndarray | None = None  # [m] per cell of CLEARANCE_CELL_M, built on first use

    # waiting -----------------------------------------------------------------
    def wait(self, phase: str, what: str, predicate: Callable[[], object], sim_timeout_s: float):
        """Wait until ``predicate()`` is truthy, for at most ``sim_timeout_s`` of sim time."""
        start = self.judge.now()
        while True:
            value = predicate()
            if value:
                return value
            now = self.judge.now()
            if now - start > sim_timeout_s:
                raise DemoError(phase, what, f"nothing within {sim_timeout_s:.0f} s of sim time; "
                                f"{self.m.package}: {self.judge.state(self.m.package)}, "
                                f"{self.m.messenger}: {self.judge.state(self.m.messenger)}; {self.where()}")
            if time.monotonic() > self.wall_deadline:
                raise DemoError(phase, what, "the demo's wall-time budget ran out")
            problem = self.alive_check()
            if problem:
                raise DemoError(phase, what, problem)
            time.sleep(0.05)

    def hold(self, seconds: float) -> None:
        """Let ``seconds`` of sim time pass."""
        start = self.judge.now()
        self.wait("hold", f"{seconds} s of sim time", lambda: self.judge.now() - start >= seconds, seconds + 30)

    def run_phase(self, name: str, body: Callable[[], str]) -> None:
        start = self.judge.now()
        try:
            detail = body()
        except DemoError as exc:
            self.phases.append(PhaseResult(name, False, round(start, 2), round(self.judge.now(), 2),
                                           f"expected {exc.expected}; saw {exc.seen}"))
            self._say(name, False, self.phases[-1].detail)
            raise
        self.phases.append(PhaseResult(name, True, round(start, 2), round(self.judge.now(), 2), detail))
        self._say(name, True, detail)

    def _say(self, name: str, ok: bool, detail: str) -> None:
        t = self.judge.now()
        beliefs = f"[{self.m.package}: {self.judge.state(self.m.package)} | {self.m.messenger}: {self.judge.state(self.m.messenger)}]"
        print(f"[sim {t:7.1f} s] {'ok  ' if ok else 'FAIL'} {name:<17} {detail}  {beliefs}", flush=True)

    # helpers ------------------------------------------------------------------------
    def where(self) -> str:
        """Where everyone truly is (x, y [m], heading [deg]), for failure messages."""
        parts = []
        for name in (self.m.package, self.m.messenger, self.m.human):
            p = self.judge.pose(name)
            if p is not None:
                parts.append(f"{name} at ({p[0]:.2f}, {p[1]:.2f}, {math.degrees(p[2]):.0f} deg)")
        return "truth: " + ", ".join(parts)

    def _distance(self, a: str, b: str) -> float:
        pa, pb = self.judge.pose(a), self.judge.pose(b)
        return math.inf if pa is None or pb is None else math.hypot(pa[0] - pb[0], pa[1] - pb[1])

    def _commands(self, robot: str, command: str, since: float) -> list[HumanCommand]:
        with self.judge.seen.lock:
            return [c for c in self.judge.seen.commands.get(robot, []) if c.command == command and c.stamp >= since]

    def _progress_done(self, shape: str, since: float) -> GestureProgress | None:
        with self.judge.seen.lock:
            for p in self.judge.seen.progress:
                if p.shape == shape and p.done and not p.aborted and p.stamp >= since:
                    return p
        return None

    def _shape(self, shape: str, since: float) -> Classification | None:
        with self.judge.seen.lock:
            for c in self.judge.seen.shapes:
                if c.stamp >= since and c.shape == shape:
                    return c
        return None

    def _shapes_since(self, since: float) -> list[str]:
        with self.judge.seen.lock:
            return [f"{c.shape} ({c.confidence:.2f})" for c in self.judge.seen.shapes if c.stamp >= since]

    def _state_is(self, robot: str, state: str) -> bool:
        with self.judge.seen.lock:
            st = self.judge.seen.states.get(robot)
            return st is not None and st.state == state

    def _free(self, x: float, y: float, clearance_m: float = 0.45, robots: bool = True) -> bool:
        st = self.static
        if not (st.x_min + clearance_m < x < st.x_max - clearance_m and st.y_min + clearance_m < y < st.y_max - clearance_m):
            return False
        if self._clearance_m(x, y) <= clearance_m:
            return False
        for name in (self.m.package, self.m.messenger) if robots else ():
            p = self.judge.pose(name)
            if p is not None and math.hypot(p[0] - x, p[1] - y) < 0.9:
                return False
        return True

    def _clearance_m(self, x: float, y: float) -> float:
        """Distance [m] from (x, y) to the nearest solid wall or box (a distance field built once: a real map
        has thousands of boxes, too many to test one by one for every candidate walk)."""
        if self._clearance is None:
            import cv2

            st = self.static
            cols, rows = int(math.ceil((st.x_max - st.x_min) / CLEARANCE_CELL_M)), int(math.ceil((st.y_max - st.y_min) / CLEARANCE_CELL_M))
            free = np.full((rows, cols), 255, dtype=np.uint8)
            for b in st.boxes:
                if b.is_solid:
                    cells = np.round((b.footprint()[:, :2] - (st.x_min, st.y_min)) / CLEARANCE_CELL_M).astype(np.int32)
                    cv2.fillPoly(free, [cells], 0)
            self._clearance = cv2.distanceTransform(free, cv2.DIST_L2, 5) * CLEARANCE_CELL_M
        st = self.static
        col = int((x - st.x_min) / CLEARANCE_CELL_M)
        row = int((y - st.y_min) / CLEARANCE_CELL_M)
        rows, cols = self._clearance.shape
        if not (0 <= row < rows and 0 <= col < cols):
            return 0.0
        return float(self._clearance[row, col])

    def _clear_walk(self, x0: float, y0: float, x1: float, y1: float, robot_clearance_m: float = 0.7) -> bool:
        """A straight walk that keeps clear of walls and of both robots."""
        length = math.hypot(x1 - x0, y1 - y0)
        for s in np.linspace(0.0, 1.0, max(2, int(length / 0.2) + 1)):
            x, y = x0 + s * (x1 - x0), y0 + s * (y1 - y0)
            if not self._free(x, y, robots=False):
                return False
            for name in (self.m.package, self.m.messenger):
                p = self.judge.pose(name)
                if p is not None and math.hypot(p[0] - x, p[1] - y) < robot_clearance_m:
                    return False
        return True

    def _in_sight(self, mx: float, my: float, x: float, y: float, blocker: str | None = None) -> bool:
        """The other robot does not stand in the line of sight from (mx, my) to (x, y)."""
        p = self.judge.pose(blocker or self.m.package)
        if p is None:
            return True
        dx, dy = x - mx, y - my
        s = max(0.0, min(1.0, ((p[0] - mx) * dx + (p[1] - my) * dy) / (dx * dx + dy * dy)))
        return math.hypot(mx + s * dx - p[0], my + s * dy - p[1]) > 0.4

    def _walk(self, phase: str, x: float, y: float, heading_rad: float = math.nan, speed_m_s: float = 0.8) -> None:
        """Walk to (x, y) and wait until there (and turned, if a heading is given)."""
        self.judge.human(body="neutral", x=x, y=y, heading_rad=heading_rad, walk_speed_m_s=speed_m_s)

        def there():
            h = self.judge.pose(self.m.human)
            if h is None or math.hypot(h[0] - x, h[1] - y) > 0.1:
                return False
            return math.isnan(heading_rad) or abs(math.remainder(h[2] - heading_rad, 2 * math.pi)) < math.radians(5)

        self.wait(phase, f"the human to walk to ({x:.1f}, {y:.1f})", there, 60.0)

    def human_walks_in_front_of_messenger(self, phase: str) -> None:
        """The human walks round the robots to where the messenger's camera sees her, and faces it."""
        # the messenger's low camera sees a person's shoulders only from about 2.6 m on
        self.human_walks_in_front_of(phase, self.m.messenger, distances=(2.9, 3.2, 2.7, 3.5),
                                     offsets=(0, 8, -8, 15, -15, 22, -22, 26, -26))

    def human_walks_in_front_of(self, phase: str, robot: str, distances, offsets, face_away: bool = False) -> None:
        """The human walks round the robots into ``robot``'s camera view, facing it (or facing away)."""
        other = self.m.package if robot == self.m.messenger else self.m.messenger
        mx, my, myaw = self.judge.pose(robot)
        px, py, _ = self.judge.pose(other)
        hx, hy, _ = self.judge.pose(self.m.human)
        to_package = math.atan2(py - my, px - mx)
        best = None
        for dist in distances:
            for offset_deg in offsets:
                a = myaw + math.radians(offset_deg)
                x, y = mx + dist * math.cos(a), my + dist * math.sin(a)
                if not self._free(x, y) or not self._in_sight(mx, my, x, y, blocker=other):
                    continue
                # a straight walk, or one via a point beside the messenger
                routes = [[(x, y)]] + [[(mx + 1.6 * math.cos(b), my + 1.6 * math.sin(b)), (x, y)]
                                       for b in np.radians(np.arange(0, 360, 30))]
                for route in routes:
                    legs = [(hx, hy)] + route
                    if all(self._clear_walk(*legs[i], *legs[i + 1]) for i in range(len(route))):
                        walk = sum(math.hypot(legs[i + 1][0] - legs[i][0], legs[i + 1][1] - legs[i][1])
                                   for i in range(len(route)))
                        # straight ahead of its camera, out of the line between the robots (the package robot
                        # must keep seeing the messenger), and no further than needed
                        off_line = abs(math.remainder(a - to_package, 2 * math.pi))
                        score = walk + 0.2 * abs(offset_deg) - (3.0 if off_line > math.radians(40) else 0.0)
                        if best is None or score < best[0]:
                            best = (score, route)
                        break
        if best is None:
            raise DemoError(phase, "a spot in front of the messenger the human can walk to", f"none; {self.where()}")
        route = best[1]
        for wx, wy in route[:-1]:
            self._walk(phase, wx, wy)
        x, y = route[-1]
        facing = math.atan2(my - y, mx - x)
        self._walk(phase, x, y, heading_rad=facing + math.pi if face_away else facing)
        self.hold(1.0)

    # the phases --------------------------------------------------------------------
    def startup(self, services: dict[str, tuple[str, ...]], timeout_wall_s: float) -> str:
        deadline = time.monotonic() + timeout_wall_s
        missing: dict[str, set[str]] = {}
        while time.monotonic() < deadline:
            problem = self.alive_check()
            if problem:
                raise DemoError("startup", "every service to start", problem)
            missing = {r: set(s) - self.judge.alive(r) for r, s in services.items()}
            if not any(missing.values()) and self.judge.pose(self.m.package) and self.judge.pose(self.m.human):
                return "alive: " + "; ".join(f"{r}: {', '.join(sorted(s))}" for r, s in services.items())
            time.sleep(0.3)
        raise DemoError("startup", "every service alive and the world running",
                        "missing " + "; ".join(f"{r}: {', '.join(sorted(s))}" for r, s in missing.items() if s) or "no truth poses")

    def point(self) -> str:
        # she turns so that her pointing arm aims at the destination, as a person would
        hx, hy, _ = self.judge.pose(self.m.human)
        aim = math.atan2(self.intended[1] - hy, self.intended[0] - hx)
        self.judge.human(heading_rad=aim - self.arm_offset_rad)
        self.hold(2.0)
        since = self.judge.now()
        self.judge.human(body=self.m.point_body)
        cmd = self.wait("point", f"the messenger to read go_to from {self.m.human}'s {self.m.point_body}",
                        lambda: (self._commands(self.m.messenger, "go_to", since) or [None])[-1], 20.0)
        self.hold(1.0)
        self.judge.human(body="neutral")
        err = math.hypot(cmd.target_x - self.intended[0], cmd.target_y - self.intended[1])
        self.intended = (cmd.target_x, cmd.target_y) if err < 1.0 else self.intended
        return (f"messenger read go_to -> ({cmd.target_x:.2f}, {cmd.target_y:.2f}) "
                f"(confidence {cmd.confidence:.2f}; {err:.2f} m from where she pointed)")

    def draw(self, phase: str, shape: str, since: float, timeout_s: float = 200.0) -> GestureProgress:
        return self.wait(phase, f"the messenger to approach and draw a {shape}",
                         lambda: self._progress_done(shape, since), timeout_s)

    def triangle(self) -> str:
        since = self.phases[-1].sim_t_start
        done = self.draw("triangle", "triangle", since)
        d = self._distance(self.m.package, self.m.messenger)
        return (f"triangle drawn (ended at sim {done.stamp:.1f} s, messenger {d:.2f} m from the package robot; "
                f"{self._stance(since)})")

    def _truth_at(self, name: str, stamp: float) -> tuple[float, float, float] | None:
        """Where ``name`` truly was (x, y [m], yaw [rad]) at the truth sample nearest ``stamp``."""
        with self.judge.seen.lock:
            trail = self.judge.seen.trails.get(name)
            return min(trail, key=lambda e: abs(e[0] - stamp))[1:] if trail else None

    def _stance(self, since: float) -> str:
        """How head-on the two robots truly stood when the messenger started its gesture (diagnostics)."""
        with self.judge.seen.lock:
            start = next((p.stamp for p in self.judge.seen.progress if p.stamp >= since and p.phase != "lead_still"
                          and p.shape), None)
        package, messenger = ((self._truth_at(r, start) if start is not None else None)
                              for r in (self.m.package, self.m.messenger))
        if package is None or messenger is None:
            return "stance unknown"
        (px, py, pyaw), (mx, my, myaw) = package, messenger
        to_m, to_p = math.atan2(my - py, mx - px), math.atan2(py - my, px - mx)
        off_p = math.degrees(math.remainder(pyaw - to_m, 2 * math.pi))
        off_m = math.degrees(math.remainder(myaw - to_p, 2 * math.pi))
        return (f"at its start the package robot faced it {off_p:+.1f} deg off head-on, "
                f"it faced the package robot {off_m:+.1f} deg off, {math.hypot(px - mx, py - my):.2f} m apart")

    def decode_goal(self) -> str:
        since = self.phases[-2].sim_t_start
        shape = self.wait("decode", "the package robot to classify a triangle", lambda: self._shape("triangle", since), 30.0)

        def goal():
            with self.judge.seen.lock:
                return next((g for g in reversed(self.judge.seen.goals) if g.stamp >= since), None)

        g = self.wait("decode", "a decoded goal", goal, 20.0)
        self.decoded = (g.x, g.y)
        err = math.hypot(g.x - self.intended[0], g.y - self.intended[1])
        if err > self.m.goal_tolerance_m:
            raise DemoError("decode", f"a goal within {self.m.goal_tolerance_m} m of ({self.intended[0]:.2f}, {self.intended[1]:.2f})",
                            f"({g.x:.2f}, {g.y:.2f}), {err:.2f} m off (r={g.r_m:.2f} m, theta={math.degrees(g.theta_rad):.1f} deg, T={g.duration_s:.2f} s)")
        return (f"triangle (confidence {shape.confidence:.2f}) -> goal ({g.x:.2f}, {g.y:.2f}): r={g.r_m:.2f} m, "
                f"theta={math.degrees(g.theta_rad):.1f} deg, T={g.duration_s:.2f} s; {err:.2f} m from intended; "
                f"{self._direction_budget(shape, g)}")

    def _direction_budget(self, shape: Classification, goal: Goal) -> str:
        """Where a direction error came from (diagnostics, from ground truth): the theta the intended goal
        needed from where the package robot truly stood, the theta the messenger truly drew (its true path
        over the gesture, in the package robot's true frame, fitted as the decoder fits) and the decoded one."""
        from services.decode.decoder import DecodeError, decode_arrays

        trace = shape.trace
        with self.judge.seen.lock:
            messenger = [e for e in self.judge.seen.trails.get(self.m.messenger, [])
                         if trace.t_start <= e[0] <= trace.t_end]
        package = self._truth_at(self.m.package, trace.t_end)
        if len(messenger) < 20 or package is None:
            return "direction budget unknown"
        px, py, pyaw = package
        c, s_ = math.cos(pyaw), math.sin(pyaw)
        t = np.array([e[0] for e in messenger])
        dx, dy = np.array([e[1] - px for e in messenger]), np.array([e[2] - py for e in messenger])
        try:
            drawn = decode_arrays(t, c * dx + s_ * dy, -s_ * dx + c * dy, trace.t_start, trace.t_end).theta_rad
        except DecodeError:
            return "direction budget unknown"
        needed = math.atan2(self.intended[1] - py, self.intended[0] - px) - pyaw

        def deg(a: float) -> float:
            return math.degrees(math.remainder(a, 2 * math.pi))

        return (f"theta needed {deg(needed):.1f}, drawn {deg(drawn):.1f}, decoded {deg(goal.theta_rad):.1f} deg "
                f"(messenger {deg(drawn - needed):+.1f}, package robot {deg(goal.theta_rad - drawn):+.1f}); "
                f"r needed {math.hypot(self.intended[0] - px, self.intended[1] - py):.2f} m")

    def go_to_goal(self) -> str:
        self.wait("go_to_goal", "the package robot to set off for the goal",
                  lambda: self._state_is(self.m.package, "going_to_goal"), 20.0)
        gx, gy = self.decoded

        def arrived():
            p = self.judge.pose(self.m.package)
            return (not self._state_is(self.m.package, "going_to_goal")) and p is not None and math.hypot(p[0] - gx, p[1] - gy) < 0.5

        self.wait("go_to_goal", "the package robot to reach the decoded goal", arrived, 150.0)
        self.reached = True
        p = self.judge.pose(self.m.package)
        return f"reached ({p[0]:.2f}, {p[1]:.2f}), {math.hypot(p[0] - gx, p[1] - gy):.2f} m from the decoded goal"

    def order(self, phase: str, body: str, command: str, shape: str, state: str) -> str:
        self.human_walks_in_front_of_messenger(phase)
        since = self.judge.now()
        self.judge.human(body=body)
        self.wait(phase, f"the messenger to read {command}", lambda: self._commands(self.m.messenger, command, since), 20.0)
        self.hold(1.0)
        self.judge.human(body="neutral")
        if command == "follow_me":
            # to be followed she steps into the package robot's view while the messenger draws
            self.human_walks_in_front_of(phase, self.m.package, distances=(3.2, 3.6), offsets=(22, -22, 28, -28),
                                         face_away=True)
        self.draw(phase, shape, since)
        c = self.wait(phase, f"the package robot to classify a {shape}", lambda: self._shape(shape, since), 30.0)
        self.wait(phase, f"the package robot to start {state}", lambda: self._state_is(self.m.package, state), 15.0)
        return f"messenger drew a {shape}; package robot read {shape} ({c.confidence:.2f}) -> {state}" + (
            f" (all shapes read: {', '.join(self._shapes_since(since))})")

    def follow_messenger(self) -> str:
        self.hold(10.0)
        d = self._distance(self.m.package, self.m.messenger)
        with self.judge.seen.lock:
            speed = self.judge.seen.speeds.get(self.m.package, 0.0)
        # It does not back away from the messenger (which comes up to it to gesture): a messenger that stopped
        # nearer than the set distance is held where it is (still, and never closer than 1 m).
        held_near = 1.0 <= d < self.m.follow_messenger_m and speed < 0.05
        if not (abs(d - self.m.follow_messenger_m) <= self.m.follow_tolerance_m or held_near) or not self._state_is(
                self.m.package, "following_messenger"):
            raise DemoError("follow_messenger", f"following at {self.m.follow_messenger_m} +- {self.m.follow_tolerance_m} m "
                            "(or holding still nearer, never under 1 m)",
                            f"{d:.2f} m at {speed:.2f} m/s, state {self.judge.state(self.m.package)}")
        return f"following the messenger at {d:.2f} m (set {self.m.follow_messenger_m} m)"

    def follow_human(self) -> str:
        start = self.judge.pose(self.m.package)
        # she walks on, away from the package robot, as far as the room lets her (at most 3 m)
        hx, hy, heading = self.judge.pose(self.m.human)
        x, y = self.m.walk_to
        for step in (3.0, 2.5, 2.0, 1.5):
            cx, cy = hx + step * math.cos(heading), hy + step * math.sin(heading)
            if self._clear_walk(hx, hy, cx, cy):
                x, y = cx, cy
                break
        self._walk("follow_human", x, y, speed_m_s=0.5)
        self.hold(8.0)
        p = self.judge.pose(self.m.package)
        moved = math.hypot(p[0] - start[0], p[1] - start[1])
        d = self._distance(self.m.package, self.m.human)
        with self.judge.seen.lock:
            speed = self.judge.seen.speeds.get(self.m.package, 0.0)
        if abs(d - self.m.follow_human_m) > self.m.follow_tolerance_m or moved < 0.5:
            raise DemoError("follow_human", f"following the human at {self.m.follow_human_m} +- {self.m.follow_tolerance_m} m",
                            f"{d:.2f} m at {speed:.2f} m/s after moving {moved:.2f} m, state {self.judge.state(self.m.package)}")
        return f"followed the human {moved:.2f} m; now {d:.2f} m behind her (set {self.m.follow_human_m} m)"

    def stop(self) -> str:
        # she turns round to face the package robot (it follows her), then gives the stop
        hx, hy, _ = self.judge.pose(self.m.human)
        px, py, _ = self.judge.pose(self.m.package)
        self.judge.human(heading_rad=math.atan2(py - hy, px - hx))
        self.hold(2.0)
        since = self.judge.now()
        self.judge.human(body=self.m.stop_body)

        def halted():
            with self.judge.seen.lock:
                speeds = [self.judge.seen.speeds.get(r, 0.0) for r in (self.m.package, self.m.messenger)]
            return self._state_is(self.m.package, "stopped") and max(speeds) < 0.02

        self.wait("stop", "every robot to halt on the human's stop", halted, 5.0)
        heard = [r for r in (self.m.package, self.m.messenger) if self._commands(r, "stop", since)]
        return f"stop seen by {', '.join(heard) or 'nobody?'}; halted {self.judge.now() - since:.2f} s of sim time after the gesture"

    def isolation(self) -> str:
        """No key of one robot's stack was seen in the other robot's domain (``**`` subscribers)."""
        found = self.judge.isolation()
        for robot, seen in found.items():
            if seen["breaches"]:
                raise DemoError("isolation", f"no other robot's keys in {robot}'s domain",
                                "; ".join(f"{o}'s {k}" for o, k in seen["breaches"].items()))
            if not seen["owners"].get(robot):
                raise DemoError("isolation", f"the subscriber on ** in {robot}'s domain to see {robot}'s own keys",
                                f"owners {seen['owners']}")
        return "; ".join(f"{robot}'s domain: " + ", ".join(f"{n} samples of {o}" for o, n in seen["owners"].items())
                         for robot, seen in found.items()) + "; nothing of the other robot"


# --------------------------------------------------------------------------
# Output
# --------------------------------------------------------------------------


def write_gestures(path: Path, judge: Judge) -> None:
    """Every gesture the package robot classified, with its trace (observer frame), for replaying the decoder
    offline (``services.decode.decoder.decode_trace``)."""
    import dataclasses

    with judge.seen.lock:
        shapes = list(judge.seen.shapes)
        goals = list(judge.seen.goals)
    out = [{"shape": c.shape, "confidence": c.confidence, "stamp": c.stamp, "trace": dataclasses.asdict(c.trace)}
           for c in shapes]
    path.write_text(json.dumps({"gestures": out, "goals": [dataclasses.asdict(g) for g in goals]}, default=float))


def write_topview(path: Path, static, judge: Judge, intended, decoded) -> None:
    import cv2

    from sim_bridge.topview import HUMAN_COLOUR, ROBOT_COLOURS, TopView, save_png

    view = TopView(static)
    img = view.background.copy()
    with judge.seen.lock:
        trails = {k: list(v) for k, v in judge.seen.trails.items()}
    for name, trail in trails.items():
        if len(trail) < 2:
            continue
        colour = ROBOT_COLOURS.get(name, HUMAN_COLOUR)
        pts = np.round(view.px([t[1] for t in trail], [t[2] for t in trail]) * 16).astype(np.int32)
        cv2.polylines(img, [pts], False, colour, 2, cv2.LINE_AA, 4)
        end = tuple(int(v) for v in view.px(trail[-1][1], trail[-1][2]))
        cv2.circle(img, end, 6, colour, -1, cv2.LINE_AA)
        cv2.putText(img, name, (end[0] + 8, end[1] - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (20, 20, 20), 1, cv2.LINE_AA)
    for xy, colour, label in ((intended, (30, 160, 30), "intended goal"), (decoded, (220, 30, 30), "decoded goal")):
        if xy is None:
            continue
        c = tuple(int(v) for v in view.px(*xy))
        cv2.drawMarker(img, c, colour, cv2.MARKER_TILTED_CROSS, 18, 3)
        cv2.putText(img, label, (c[0] + 10, c[1] + 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, colour, 1, cv2.LINE_AA)
    save_png(path, img)


# --------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------


def _prepare_scenario(args, out_dir: Path):
    from sim_bridge.scenario import ScenarioError, example_path, parse_scenario

    path = Path(args.scenario) if args.scenario else DEFAULT_SCENARIO
    if not path.is_file() and not path.suffix:
        path = example_path(str(args.scenario))
    if not path.is_file():
        raise ScenarioError(f"{path}: scenario file not found")
    data = yaml.safe_load(path.read_text())
    if not isinstance(data, dict):
        raise ScenarioError(f"{path}: a scenario must be a mapping of fields")
    if args.map:
        map_path = Path(args.map).resolve()
        if not map_path.is_file():
            raise ScenarioError(f"{map_path}: map file not found")
        data["map"] = str(map_path)
    # the sim reads the same file; relative map paths must keep working from out_dir
    if isinstance(data.get("map"), str) and not data["map"].startswith(("builtin:", "team:")) and not os.path.isabs(data["map"]):
        data["map"] = str((path.parent / data["map"]).resolve())
    scenario = parse_scenario({k: v for k, v in data.items() if k != "mission"}, source=str(path), base_dir=path.parent)
    run_file = out_dir / "scenario.yaml"
    run_file.write_text(yaml.safe_dump({k: v for k, v in data.items() if k != "mission"}, sort_keys=False))
    return path, data, scenario, run_file


def pointing_arm_offset(world, mission: Mission) -> float:
    """Where the mission's pointing pose aims, relative to the person's heading [rad] (the human's
    own knowledge of her body, measured on a private copy of the world)."""
    world.command_human(mission.human, body=mission.point_body)
    world.step(1.0)
    lm = world.human_landmarks(mission.human)
    side = (11, 15) if "left" in mission.point_body else (12, 16)
    d = lm[side[1]] - lm[side[0]]
    heading = world.true_pose(mission.human)[2]
    return math.atan2(math.sin(math.atan2(d[1], d[0]) - heading), math.cos(math.atan2(d[1], d[0]) - heading))


def write_robot_config(path: Path, scenario_data: dict, stations: dict, start_pose) -> Path:
    """One robot's config file. Both robots get the same ``gesture_code`` section (from the
    scenario's ``gesture_code:``, else the default): that is how they agree on the code
    without any network, as two real robots flashed with the same config would."""
    config = {
        "gesture_code": dict(scenario_data.get("mission", {}).get("gesture_code", {}) or {}),
        "stations": {name: [float(x), float(y)] for name, (x, y, _yaw) in stations.items()},
        "dance": {"odom_origin": [float(v) for v in start_pose]},
        # the package robot takes its orders from the messenger; from a human only the stop (always obeyed)
        "plan": {"human_commands": list(scenario_data.get("mission", {}).get("package_human_commands", []) or [])},
    }
    path.write_text(yaml.safe_dump(config, sort_keys=False))
    return path


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="waggle demo", description="Run the simulated mission end to end (the main job).")
    p.add_argument("--scenario", help=f"scenario file or shipped name (default {DEFAULT_SCENARIO.stem})")
    p.add_argument("--map", help="run on this ROS map_server YAML instead of the scenario's map")
    p.add_argument("--rate", type=float, default=1.5, help="sim real-time factor (default 1.5: faster than real time)")
    p.add_argument("--out", default="demo_out", help="folder for report.json, topview.png and logs (default demo_out)")
    p.add_argument("--base-port", type=int, default=0, help="first zenoh port (default: a free block)")
    p.add_argument("--wall-timeout", type=float, default=175.0, help="give up after this many wall seconds")
    p.add_argument("--seed", type=int, help="override the scenario's seed")
    p.add_argument("--log-level", default=os.environ.get("WAGGLE_LOG_LEVEL", "WARNING"))
    return p


def _free_port_block(count: int = 101) -> int:
    import socket

    for base in range(17450, 30000, 200):
        ok = True
        for port in (base, base + 1, base + 2, base + 100):
            with socket.socket() as s:
                try:
                    s.bind(("127.0.0.1", port))
                except OSError:
                    ok = False
                    break
        if ok:
            return base
    raise RuntimeError("no free block of loopback ports")


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=getattr(logging, args.log_level.upper(), logging.WARNING), format="%(levelname)s %(name)s: %(message)s")
    wall_start = time.monotonic()
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    from sim_bridge.scenario import ScenarioError
    from sim_bridge.world import World

    try:
        source, data, scenario, run_file = _prepare_scenario(args, out_dir)
        world = World.from_scenario(scenario)
        mission = load_mission(data, world.stations)
    except (ScenarioError, ValueError, OSError) as exc:
        print(f"waggle demo: {exc}", file=sys.stderr)
        return 2
    static = world.static
    stations = dict(world.stations)
    starts = {r.name: r.pose for r in scenario.robots}
    for needed in (mission.package, mission.messenger):
        if needed not in starts:
            print(f"waggle demo: scenario {source} has no robot {needed!r}", file=sys.stderr)
            return 2
    if mission.human not in world.human_names:
        print(f"waggle demo: scenario {source} has no human {mission.human!r} (humans: "
              f"{', '.join(world.human_names) or 'none'}); its `mission:` section names who gestures "
              f"(see sim_bridge/scenarios/mission.yaml)", file=sys.stderr)
        return 2
    arm_offset = pointing_arm_offset(world, mission)
    del world

    from shared.supervisor import Supervisor, load_stack

    base = args.base_port or _free_port_block()
    order = [r.name for r in scenario.robots]
    endpoints = {name: f"tcp/127.0.0.1:{base + i}" for i, name in enumerate(order)}
    endpoints["sim"] = f"tcp/127.0.0.1:{base + 100}"
    map_arg = "testbed" if scenario.map.startswith("builtin:") else scenario.map
    env = {**os.environ, "WAGGLE_SCENARIO": str(run_file.resolve()), "WAGGLE_SIM_RATE": str(args.rate),
           "WAGGLE_SIM_BASE_PORT": str(base), "WAGGLE_MAP": map_arg, "WAGGLE_LOG_LEVEL": "INFO"}
    if args.seed is not None:
        env["WAGGLE_SEED"] = str(args.seed)
    specs = {"sim": list(load_stack(None, profile="sim", environ=env).services)}
    stacks = {mission.package: PACKAGE_SERVICES, mission.messenger: MESSENGER_SERVICES}
    config_dir = out_dir / "config"
    config_dir.mkdir(exist_ok=True)
    for robot, names in stacks.items():
        x, y, yaw = starts[robot]
        config = write_robot_config(config_dir / f"{robot}.yaml", data, stations, (x, y, yaw))
        robot_env = {**env, "WAGGLE_CONNECT": endpoints[robot], "WAGGLE_POSE": f"{x},{y},{yaw}",
                     "WAGGLE_CONFIG": str(config.resolve())}
        specs[robot] = list(load_stack(None, robot=robot, names=names, environ=robot_env).services)
    print(f"waggle demo: scenario {source.name}, map {map_arg}, rate {args.rate}x, "
          f"{sum(len(v) for v in specs.values())} processes, logs in {out_dir / 'logs'}/<robot>/", flush=True)

    # one supervisor per stack, so each robot's logs have their own folder
    supervisors = [Supervisor(v, log_dir=str(out_dir / "logs" / k)) for k, v in specs.items()]
    judge = None
    runner = None
    failure: DemoError | None = None
    try:
        for sup in supervisors:
            sup.start()

        def alive_check() -> str | None:
            for sup in supervisors:
                sup.step()
            return None

        judge = Judge(endpoints, mission)
        runner = Mission_Runner(judge, mission, static, wall_start + args.wall_timeout, alive_check)
        runner.arm_offset_rad = arm_offset
        runner.run_phase("startup", lambda: runner.startup(stacks, timeout_wall_s=90.0))
        runner.run_phase("point", runner.point)
        judge.watch_everything(True)  # both stacks at their busiest: drawing, tracking, classifying
        runner.run_phase("triangle", runner.triangle)
        runner.run_phase("decode", runner.decode_goal)
        judge.watch_everything(False)
        runner.run_phase("go_to_goal", runner.go_to_goal)
        runner.run_phase("circle", lambda: runner.order("circle", "follow_messenger", "follow_messenger", "circle",
                                                        "following_messenger"))
        runner.run_phase("follow_messenger", runner.follow_messenger)
        runner.run_phase("square", lambda: runner.order("square", "follow_me", "follow_me", "square", "following_human"))
        judge.watch_everything(True)
        runner.run_phase("follow_human", runner.follow_human)
        runner.run_phase("stop", runner.stop)
        judge.watch_everything(False)
        runner.run_phase("isolation", runner.isolation)
    except DemoError as exc:
        failure = exc
    except KeyboardInterrupt:
        failure = DemoError("interrupted", "the demo to finish", "Ctrl-C")
    finally:
        wall_s = time.monotonic() - wall_start
        report = {
            "success": failure is None,
            "phases": [vars(p) for p in (runner.phases if runner else [])],
            "goal": {
                "intended": list(runner.intended) if runner else list(mission.destination),
                "decoded": list(runner.decoded) if runner and runner.decoded else None,
                "error_m": (math.hypot(runner.decoded[0] - runner.intended[0], runner.decoded[1] - runner.intended[1])
                            if runner and runner.decoded else None),
                "reached": bool(runner and runner.reached),
            },
            "wall_s": round(wall_s, 1),
            "isolation": judge.isolation() if judge is not None else None,
        }
        if failure is not None:
            report["failure"] = {"phase": failure.phase, "expected": failure.expected, "seen": failure.seen}
        if judge is not None:
            try:
                write_gestures(out_dir / "gestures.json", judge)
            except OSError as exc:
                log.warning("could not write the gesture traces: %s", exc)
            try:
                write_topview(out_dir / "topview.png", static, judge, report["goal"]["intended"], report["goal"]["decoded"])
            except Exception as exc:  # noqa: BLE001 - the report matters more than the picture
                log.warning("could not draw the top view: %s", exc)
            judge.close()
        for sup in supervisors:
            sup.stop()
        (out_dir / "report.json").write_text(json.dumps(report, indent=2))
    if failure is not None:
        print(f"waggle demo: FAILED in phase {failure.phase!r}: expected {failure.expected}; saw {failure.seen}", file=sys.stderr)
        print(f"waggle demo: report {out_dir / 'report.json'}, logs {out_dir / 'logs'}", file=sys.stderr)
        return 1
    print(f"waggle demo: SUCCESS in {wall_s:.0f} s wall; goal error {report['goal']['error_m']:.2f} m; "
          f"report {out_dir / 'report.json'}, top view {out_dir / 'topview.png'}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
