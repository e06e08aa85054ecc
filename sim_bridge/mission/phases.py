"""The mission's phases: the runner plays the human through the judge, waits for what each phase expects and
judges it (:class:`MissionRunner`), one :class:`PhaseResult` per phase; a phase that does not do what was
expected raises :class:`DemoError`.

The phases, in the order ``waggle demo`` runs them (see :mod:`sim_bridge.demo`): ``startup``, ``point``,
``triangle``, ``decode``, ``go_to_goal``, ``circle``, ``follow_messenger``, ``square``, ``follow_human``,
``stop``, ``isolation``. Where the human walks comes from :mod:`sim_bridge.mission.walks`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

from shared.messages import Classification, GestureProgress, HumanCommand
from sim_bridge.mission import walks
from sim_bridge.mission.decode_measure import DecodeMeasure
from sim_bridge.mission.errors import DemoError
from sim_bridge.mission.human_walks import FOLLOW_ON_M, FOLLOW_SETTLE_S, FOLLOW_VIEW_DEG, HumanWalker, stop_distances
from sim_bridge.mission.judge import Judge
from sim_bridge.mission.scenario import Mission
from sim_bridge.mission.stop_timing import COMMAND_TARGET_S, ZERO_TARGET_S, StopTiming, stop_timing
from sim_bridge.world import BODY_BLEND_S


@dataclass
class PhaseResult:
    """One phase as judged: its name, whether it passed, when it ran [s of sim time] and what was seen."""

    name: str
    ok: bool
    sim_t_start: float
    sim_t_end: float
    detail: str


class MissionRunner(HumanWalker, DecodeMeasure):
    """Plays the human, waits for each phase and judges it.

    Parameters
    ----------
    judge : Judge
        The zenoh side: what the judge saw, and the human's control.
    mission : Mission
        Who is who, where she points and walks, the tolerances.
    static : sim_bridge.static.StaticWorld
        The static world (where the human can walk).
    wall_deadline : float
        ``time.monotonic()`` [s] past which every wait fails (the demo's wall-time budget).
    stall_wall_s : float
        Wall time [s] the simulator's clock may stand still before a wait fails: a stopped simulator is told
        at once from a slow machine, on which the clock only runs slower.
    check_processes : callable
        Called at every poll of every wait: keeps the processes running (steps their supervisors) and
        returns a line naming a problem that must end the demo (a service that cannot start), else None.
    pump : callable, optional
        Called between two polls: lets time pass. Default: sleep 50 ms of wall time while the processes and
        the simulator run on their own (``waggle demo``); the lock-step missions of ``waggle trials`` pass
        one that advances the simulator and steps every service instead.
    """

    def __init__(self, judge: Judge, mission: Mission, static, wall_deadline: float,
                 check_processes: Callable[[], str | None], pump: Callable[[], None] | None = None,
                 stall_wall_s: float = 30.0) -> None:
        self.pump = pump or (lambda: time.sleep(0.05))
        self.say: Callable[[str], None] = lambda line: print(line, flush=True)  # one line per phase
        self.judge = judge
        self.m = mission
        self.static = static
        self.wall_deadline = wall_deadline
        self._wall_start = time.monotonic()  # [s] when the runner was made (the budget's message says the pace)
        self.check_processes = check_processes
        self.stall_wall_s = stall_wall_s
        self._clock_seen: tuple[float, float] | None = None  # (sim time [s], wall time [s] it was first seen)
        self.phases: list[PhaseResult] = []
        self.intended = mission.destination
        self.arm = walks.PointingArm()  # her pointing arm: its direction relative to her heading and its shoulder
        self.decoded: tuple[float, float] | None = None
        self.reached = False
        self.decode_measure: dict | None = None  # the first decoded triangle against ground truth
        self.stop_timings: dict[str, StopTiming] = {}  # robot -> how fast it obeyed the stop (the stop phase)
        self._clearance: walks.Clearance | None = None  # the static world's wall distances, built on first use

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
                # with the pace: a slow machine, not a stuck mission, is told apart at a glance
                raise DemoError(phase, what, f"the demo's wall-time budget ran out ({now:.0f} s of sim time in "
                                f"{time.monotonic() - self._wall_start:.0f} s of wall time; --wall-timeout gives "
                                "a slower machine longer)")
            self._check_clock(phase, what, now)
            problem = self.check_processes()
            if problem:
                raise DemoError(phase, what, problem)
            self.pump()

    def _check_clock(self, phase: str, what: str, now: float) -> None:
        """Fail the wait when the simulator's clock has stood still for ``stall_wall_s`` of wall time."""
        wall = time.monotonic()
        if self._clock_seen is None or now != self._clock_seen[0]:
            self._clock_seen = (now, wall)
        elif wall - self._clock_seen[1] > self.stall_wall_s:
            raise DemoError(phase, what, f"the simulator's clock stood still at {now:.1f} s of sim time for "
                            f"{wall - self._clock_seen[1]:.0f} s of wall time (has the sim process stopped? "
                            "see logs/sim/)")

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
        beliefs = (f"[{self.m.package}: {self.judge.state(self.m.package)} | "
                   f"{self.m.messenger}: {self.judge.state(self.m.messenger)}]")
        self.say(f"[sim {t:7.1f} s] {'ok  ' if ok else 'FAIL'} {name:<17} {detail}  {beliefs}")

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

    def _drawing(self, shape: str, since: float) -> bool:
        """Whether the messenger has begun to draw ``shape`` (its approach is over) since ``since``."""
        with self.judge.seen.lock:
            return any(p.shape == shape and p.stamp >= since and not p.phase.startswith("approach")
                       for p in self.judge.seen.progress)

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

    def run_all(self, stacks: dict[str, tuple[str, ...]], startup_timeout_wall_s: float = 90.0) -> None:
        """Every phase in order (the module docstring); raises DemoError at the first that fails."""
        self.run_phase("startup", lambda: self.startup(stacks, timeout_wall_s=startup_timeout_wall_s))
        for i, command in enumerate(self.m.order):  # the human's commands, in the mission's order
            if command == "go_to":
                # at the start she stands before the messenger; later she first walks back into its view
                self.run_phase("point", lambda first=(i == 0): self.point(walk=not first))
                self.judge.watch_everything(True)  # both stacks at their busiest: drawing, tracking, classifying
                self.run_phase("triangle", self.triangle)
                self.run_phase("decode", self.decode_goal)
                self.judge.watch_everything(False)
                if self.m.stop_after == "decode":
                    return
                self.run_phase("go_to_goal", self.go_to_goal)
            elif command == "follow_messenger":
                self.run_phase("circle", lambda: self.order("circle", "follow_messenger", "follow_messenger",
                                                            "circle", "following_messenger"))
                self.run_phase("follow_messenger", self.follow_messenger)
            else:
                self.run_phase("square", lambda: self.order("square", "follow_me", "follow_me", "square",
                                                            "following_human"))
                self.judge.watch_everything(True)
                self.run_phase("follow_human", self.follow_human)
                self.judge.watch_everything(False)
        self.judge.watch_everything(True)
        # a package robot that follows her sees her; after another order she first steps into its view
        self.run_phase("stop", lambda: self.stop(walk=self.m.order[-1] != "follow_me"))
        self.judge.watch_everything(False)
        if self.judge.sessions:  # in-process buses are one per domain: there is nothing to breach
            self.run_phase("isolation", self.isolation)

    # the phases --------------------------------------------------------------------
    def startup(self, services: dict[str, tuple[str, ...]], timeout_wall_s: float) -> str:
        deadline = time.monotonic() + timeout_wall_s
        missing: dict[str, set[str]] = {}
        while time.monotonic() < deadline:
            problem = self.check_processes()
            if problem:
                raise DemoError("startup", "every service to start", problem)
            missing = {r: set(s) - self.judge.alive(r) for r, s in services.items()}
            if not any(missing.values()) and self.judge.pose(self.m.package) and self.judge.pose(self.m.human):
                return "alive: " + "; ".join(f"{r}: {', '.join(sorted(s))}" for r, s in services.items())
            self.pump()
        raise DemoError("startup", "every service alive and the world running",
                        "missing " + "; ".join(f"{r}: {', '.join(sorted(s))}" for r, s in missing.items() if s)
                        or "no truth poses")

    def point(self, walk: bool = False) -> str:
        if not self.m.point:  # the evaluation of the approach: the command without her pointing
            since = self.judge.now()
            self.judge.command(self.m.messenger, "go_to", self.intended)
            self.wait("point", "the messenger to take go_to", lambda: self._commands(self.m.messenger, "go_to", since),
                      5.0)
            return f"go_to ({self.intended[0]:.2f}, {self.intended[1]:.2f}) given to the messenger directly"
        if walk:
            self.human_walks_in_front_of_messenger("point")
        # she turns so that her pointing arm aims at the destination, as a person would
        hx, hy, _ = self.judge.pose(self.m.human)
        self.judge.human(heading_rad=self.arm.heading_to_aim(hx, hy, self.intended))
        self.hold(2.0)
        since = self.judge.now()
        self.judge.human(body=self.m.point_body)
        cmd = self.wait("point", f"the messenger to read go_to from {self.m.human}'s {self.m.point_body}",
                        lambda: (self._commands(self.m.messenger, "go_to", since) or [None])[-1], 20.0)
        self.hold(1.0)
        self.judge.human(body="neutral")
        err = math.hypot(cmd.target_x - self.intended[0], cmd.target_y - self.intended[1])
        if err >= 1.0:  # a wrong place read: what follows would carry the package there
            raise DemoError("point", f"the messenger to read where {self.m.human} pointed "
                                     f"({self.intended[0]:.2f}, {self.intended[1]:.2f})",
                            f"go_to -> ({cmd.target_x:.2f}, {cmd.target_y:.2f}), {err:.2f} m away")
        self.intended = (cmd.target_x, cmd.target_y)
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
                          and p.shape and not p.phase.startswith("approach:")), None)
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
        shape = self.wait("decode", "the package robot to classify a triangle",
                          lambda: self._shape("triangle", since), 30.0)

        def goal():
            with self.judge.seen.lock:
                return next((g for g in reversed(self.judge.seen.goals) if g.stamp >= since), None)

        g = self.wait("decode", "a decoded goal", goal, 20.0)
        self.decoded = (g.x, g.y)
        err = math.hypot(g.x - self.intended[0], g.y - self.intended[1])
        self.decode_measure = self._decode_measure(shape, g)
        if err > self.m.goal_tolerance_m:
            raise DemoError("decode", f"a goal within {self.m.goal_tolerance_m} m of "
                            f"({self.intended[0]:.2f}, {self.intended[1]:.2f})",
                            f"({g.x:.2f}, {g.y:.2f}), {err:.2f} m off (r={g.r_m:.2f} m, "
                            f"theta={math.degrees(g.theta_rad):.1f} deg, T={g.duration_s:.2f} s; "
                            f"{self._direction_budget(shape, g)})")
        return (f"triangle (confidence {shape.confidence:.2f}) -> goal ({g.x:.2f}, {g.y:.2f}): r={g.r_m:.2f} m, "
                f"theta={math.degrees(g.theta_rad):.1f} deg, T={g.duration_s:.2f} s; {err:.2f} m from intended; "
                f"{self._direction_budget(shape, g)}")

    def go_to_goal(self) -> str:
        self.wait("go_to_goal", "the package robot to set off for the goal",
                  lambda: self._state_is(self.m.package, "going_to_goal"), 20.0)
        gx, gy = self.decoded

        def arrived():
            p = self.judge.pose(self.m.package)
            return ((not self._state_is(self.m.package, "going_to_goal")) and p is not None
                    and math.hypot(p[0] - gx, p[1] - gy) < 0.5)

        self.wait("go_to_goal", "the package robot to reach the decoded goal", arrived, 150.0)
        self.reached = True
        p = self.judge.pose(self.m.package)
        return f"reached ({p[0]:.2f}, {p[1]:.2f}), {math.hypot(p[0] - gx, p[1] - gy):.2f} m from the decoded goal"

    def order(self, phase: str, body: str, command: str, shape: str, state: str) -> str:
        self.human_walks_in_front_of_messenger(phase)
        since = self.judge.now()
        self.judge.human(body=body)
        try:
            self.wait(phase, f"the messenger to read {command}",
                      lambda: self._commands(self.m.messenger, command, since), 20.0)
            tries = ""
        except DemoError:
            # not read: like a person, she steps in front of it again and repeats the gesture, once
            self.judge.human(body="neutral")
            self.human_walks_in_front_of_messenger(phase)
            since = self.judge.now()
            self.judge.human(body=body)
            self.wait(phase, f"the messenger to read {command} (her second try)",
                      lambda: self._commands(self.m.messenger, command, since), 20.0)
            tries = "; read on her second try"
        self.hold(1.0)
        self.judge.human(body="neutral")
        if command == "follow_me":
            # to be followed she steps into the package robot's view while the messenger draws; when it faces a
            # wall or shelf (no spot in front of it: it stopped at a goal) she waits until the messenger has come
            # and the package robot has squared up to it, then steps in while the square is drawn
            in_front = dict(distances=(3.2, 3.6), offsets=(22, -22, 28, -28), face_away=True,
                            half_width_m=walks.BODY_HALF_WIDTH_M)
            if not self.human_walks_in_front_of(phase, self.m.package, room_wait_s=None, **in_front):
                self.wait(phase, f"the messenger to start drawing the {shape} (no room in front of the package "
                                 "robot for her yet)", lambda: self._drawing(shape, since), 200.0)
                self.human_walks_in_front_of(phase, self.m.package, **in_front)
        self.draw(phase, shape, since)
        c = self.wait(phase, f"the package robot to classify a {shape}", lambda: self._shape(shape, since), 30.0)
        self.wait(phase, f"the package robot to start {state}", lambda: self._state_is(self.m.package, state), 15.0)
        return f"messenger drew a {shape}; package robot read {shape} ({c.confidence:.2f}) -> {state}" + (
            f" (all shapes read: {', '.join(self._shapes_since(since))}{tries})")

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
            raise DemoError("follow_messenger",
                            f"following at {self.m.follow_messenger_m} +- {self.m.follow_tolerance_m} m "
                            "(or holding still nearer, never under 1 m)",
                            f"{d:.2f} m at {speed:.2f} m/s, state {self.judge.state(self.m.package)}")
        return f"following the messenger at {d:.2f} m (set {self.m.follow_messenger_m} m)"

    def follow_human(self) -> str:
        if not self._in_view_of(self.m.package, FOLLOW_VIEW_DEG):
            # it turned after the messenger while it drew: she steps back in front of it, as a person who wants
            # to be followed would
            self.human_walks_in_front_of("follow_human", self.m.package, distances=(4.5, 4.9, 3.6),
                                         offsets=(0, 12, -12, 22, -22), face_away=True,
                                         half_width_m=walks.BODY_HALF_WIDTH_M)
        # a package robot that took the square nearer her than its set distance first backs off to it (slowly);
        # she waits for that before she walks on, as a person waits for a robot she has called to follow
        for _ in range(FOLLOW_SETTLE_S):
            if abs(self._distance(self.m.package, self.m.human) - self.m.follow_human_m) <= self.m.follow_tolerance_m:
                break
            self.hold(1.0)
        start = self.judge.pose(self.m.package)
        # she walks on, away from the package robot, as far as the room lets her (at most 3 m)
        x, y = walks.follow_human_target(self.judge.pose(self.m.human), self.static, self.clearance(),
                                         self._robot_poses(), self.m.walk_to, follower=start,
                                         far_m=self.m.follow_human_m + FOLLOW_ON_M)
        self._walk("follow_human", x, y, speed_m_s=0.5)
        self.hold(8.0)
        p = self.judge.pose(self.m.package)
        moved = math.hypot(p[0] - start[0], p[1] - start[1])
        d = self._distance(self.m.package, self.m.human)
        with self.judge.seen.lock:
            speed = self.judge.seen.speeds.get(self.m.package, 0.0)
        if abs(d - self.m.follow_human_m) > self.m.follow_tolerance_m or moved < 0.5:
            raise DemoError("follow_human",
                            f"following the human at {self.m.follow_human_m} +- {self.m.follow_tolerance_m} m",
                            f"{d:.2f} m at {speed:.2f} m/s after moving {moved:.2f} m, "
                            f"state {self.judge.state(self.m.package)}")
        return f"followed the human {moved:.2f} m; now {d:.2f} m behind her (set {self.m.follow_human_m} m)"

    def stop(self, walk: bool = False) -> str:
        if walk:
            # where its camera has her face in frame (MediaPipe's envelope: a 1.75 m person from 3.6 m on), and
            # as far to the side as its view lets her whole body be seen
            self.human_walks_in_front_of("stop", self.m.package, distances=stop_distances(self.m.human_height_m),
                                         offsets=(0, 8, -8, 15, -15, 22, -22),
                                         half_width_m=walks.BODY_HALF_WIDTH_M if self.m.stop_body == "stop_crossed"
                                         else walks.VIEW_HALF_WIDTH_M)  # her arms crossed, or raised
        # she turns round to face the package robot, then gives the stop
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
        self.hold(0.5)  # the velocity commands that follow the halt belong to the record too
        robots = (self.m.package, self.m.messenger)
        with self.judge.seen.lock:
            cmd_vels = {r: list(self.judge.seen.cmd_vels.get(r, ())) for r in robots}
        self.stop_timings = {r: stop_timing(since, BODY_BLEND_S, [c.stamp for c in self._commands(r, "stop", since)],
                                            cmd_vels[r]) for r in robots}
        heard = [r for r in robots if self.stop_timings[r].heard]
        timing = "; ".join(f"{r}: command {t.command_s:.2f} s after her arms reached the pose, zero speed "
                           f"{t.zero_s:.2f} s after the command ({'met' if t.met else 'MISSED'} "
                           f"<= {COMMAND_TARGET_S} s / <= {ZERO_TARGET_S} s)"
                           for r, t in self.stop_timings.items() if t.heard)
        return (f"stop seen by {', '.join(heard) or 'nobody?'}; "
                f"halted {self.judge.now() - since:.2f} s of sim time after the gesture; {timing}")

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

