"""The judge's zenoh I/O: one session per domain (the simulator's truth domain and each robot's), never a bridge.

The judge reads ground truth on the truth domain and each robot's published state (behaviour state, human
commands, gesture progress, shapes, goals) on that robot's own domain; its callbacks only store what they see in
:class:`Seen`. It also plays the human, through the simulator's ``sim/control/human/<name>`` key, and watches
each robot's domain on ``**`` for keys of the other robot's stack (:func:`isolation_breaches`). Robots learn
nothing from the judge.
"""

from __future__ import annotations

import math
import threading
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

from shared import keys
from shared.localization import OdomOnMap
from shared.messages import (
    BehaviourState,
    Classification,
    CmdVel,
    Collision,
    GestureProgress,
    Goal,
    HumanCommand,
    HumanControl,
    MessageError,
    Odometry,
    Pose2D,
    SimPoses,
    decode,
    encode,
)
from sim_bridge.mission.scenario import Mission

BELIEF_PERIOD_S = 0.1  # [s] a robot's belief of its pose is kept this often...
BELIEF_HISTORY = 6000  # ...for the last 10 minutes
MAX_CONTACTS = 1000  # contacts kept (a robot pushed along a wall reports one per first touch)
CMD_VEL_HISTORY = 600  # velocity commands kept per robot: the last 10-20 s at the controllers' 30-60 Hz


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
    # robot -> its latest velocity commands (stamp [s], linear [m/s], angular [rad/s]), for the stop timing
    cmd_vels: dict[str, deque] = field(default_factory=dict)
    # robot -> its own belief of its map pose (stamp [s], x [m], y [m], yaw [rad]) at ~10 Hz: its localize
    # service's map -> odom with its odometry; diagnostics only (how far a robot's belief was off truth)
    beliefs: dict[str, deque] = field(default_factory=dict)
    frames: dict[str, OdomOnMap] = field(default_factory=dict)  # robot -> its odometry frame on the map, as believed
    # every contact the simulator reported to a robot (its bumper): (stamp [s], robot, what it touched, impulse)
    contacts: list[tuple[float, str, str, float]] = field(default_factory=list)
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
    """One transport per domain; callbacks only store what they see.

    Parameters
    ----------
    transports : dict
        ``{domain: Transport}``: the truth domain and each robot's (zenoh sessions for ``waggle demo``,
        in-process buses for the lock-step missions of ``waggle trials``).
    mission : Mission
    truth_domain : str
    sessions : dict, optional
        The zenoh sessions behind ``transports``; only with them does the judge watch ``**`` for isolation
        (in-process buses are one per domain, so there is nothing to breach).
    """

    def __init__(self, transports: dict, mission: Mission, truth_domain: str = "sim",
                 sessions: dict | None = None) -> None:
        self.mission = mission
        self.seen = Seen()
        self.sessions = dict(sessions or {})
        self.transports = dict(transports)
        self.truth = self.transports[truth_domain]
        self.truth.subscribe(keys.sim_truth_poses(), self._on_poses)
        for robot in (mission.package, mission.messenger):
            t = self.transports[robot]
            t.subscribe(keys.behaviour_state(robot), self._store(robot, BehaviourState, self._on_state))
            t.subscribe(keys.human_command(robot), self._store(robot, HumanCommand, self._on_command))
            self.seen.cmd_vels[robot] = deque(maxlen=CMD_VEL_HISTORY)
            t.subscribe(keys.cmd_vel(robot), self._store(robot, CmdVel, self._on_cmd_vel))
            self.seen.beliefs[robot] = deque(maxlen=BELIEF_HISTORY)
            t.subscribe(keys.map_to_odom(robot), self._store(robot, Pose2D, self._on_map_to_odom))
            t.subscribe(keys.odom(robot), self._store(robot, Odometry, self._on_odom))
            t.subscribe(keys.collisions(robot), self._store(robot, Collision, self._on_collision))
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
            if robot not in self.sessions:
                continue
            self._handles.append(self.sessions[robot].liveliness().declare_subscriber("**", self._owner_seen(robot),
                                                                                       history=True))

    @classmethod
    def over_zenoh(cls, endpoints: dict[str, str], mission: Mission, truth_domain: str = "sim") -> Judge:
        """A judge with one zenoh session per domain (``{domain: endpoint}``), never bridging two."""
        from shared.service import ZenohTransport, open_session
        from shared.zenoh_config import ZenohSettings

        sessions = {d: open_session(ZenohSettings(connect=[ep], multicast=False)) for d, ep in endpoints.items()}
        return cls({d: ZenohTransport(s) for d, s in sessions.items()}, mission, truth_domain, sessions)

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
            if on and robot in self.sessions:
                self._everything[robot] = self.sessions[robot].declare_subscriber("**", self._owner_seen(robot))

    def isolation(self) -> dict:
        """Per robot domain: the owners of every key seen there, and the breaches (keys of another robot)."""
        with self.seen.lock:
            owners = self.seen.owners
            return {robot: {"owners": {o: v[0] for o, v in sorted(owners[robot].items())},
                            "breaches": {o: v[1] for o, v in isolation_breaches(robot, owners[robot]).items()}}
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

    def _on_cmd_vel(self, robot: str, msg: CmdVel) -> None:
        self.seen.cmd_vels[robot].append((msg.stamp, msg.linear, msg.angular))

    def _on_collision(self, robot: str, msg: Collision) -> None:
        if len(self.seen.contacts) < MAX_CONTACTS:
            self.seen.contacts.append((msg.stamp, robot, msg.b, msg.impulse))

    def contacts(self) -> dict:
        """The contacts each robot had, counted by what it touched, and the first few of them."""
        with self.seen.lock:
            contacts = list(self.seen.contacts)
        counts: dict[str, dict[str, int]] = {}
        for _t, robot, other, _impulse in contacts:
            counts.setdefault(robot, {}).setdefault(other, 0)
            counts[robot][other] += 1
        return {"counts": counts, "first": [{"t": round(t, 2), "robot": r, "touched": o, "impulse": round(i, 3)}
                                            for t, r, o, i in contacts[:10]]}

    def _on_map_to_odom(self, robot: str, msg: Pose2D) -> None:
        frame = self.seen.frames.get(robot) or OdomOnMap((0.0, 0.0, 0.0))
        if frame.update(msg):  # (a frame that is not finite is never taken)
            self.seen.frames[robot] = frame

    def _on_odom(self, robot: str, msg: Odometry) -> None:
        frame, beliefs = self.seen.frames.get(robot), self.seen.beliefs[robot]
        if frame is None or beliefs and msg.stamp - beliefs[-1][0] < BELIEF_PERIOD_S:
            return
        beliefs.append((msg.stamp, *frame.to_map(msg.x, msg.y, msg.yaw)))

    def belief_at(self, robot: str, stamp: float) -> tuple[float, float, float] | None:
        """Where ``robot`` believed it stood at ``stamp`` [s] (its latest belief before then), or None."""
        with self.seen.lock:
            before = [b for b in self.seen.beliefs.get(robot, ()) if b[0] <= stamp]
        return before[-1][1:] if before else None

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

    def command(self, robot: str, command: str, target: tuple[float, float]) -> None:
        """Give ``robot`` a human command straight on its command key, as its pose service would publish it
        (``waggle eval --approach``: it measures the approach and the gesture, not her pointing)."""
        msg = HumanCommand(command=command, confidence=1.0, human=self.mission.human, target_x=float(target[0]),
                           target_y=float(target[1]), stamp=self.now())
        self.transports[robot].publish(keys.human_command(robot), encode(msg))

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

