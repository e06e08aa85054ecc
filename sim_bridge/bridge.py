"""The simulator bridge: the world's sensors and actuators on zenoh, one domain per robot.

Two layers, so that evaluation can run the same world without any network:

* :class:`SimCore` (pure, no transport): owns a :class:`~sim_bridge.world.World`,
  steps it in ticks and says, for each tick, which messages are due and in which
  *domain* (a robot name, or :data:`TRUTH_DOMAIN` for ground truth):
  :meth:`SimCore.advance` returns ``[(domain, key, message), ...]``, and
  :meth:`SimCore.command` applies a decoded ``CmdVel``.
* :class:`Bridge`: puts a :class:`shared.service.Service` on each domain's
  :class:`~shared.service.Transport` (zenoh session or in-process bus), feeds
  ``cmd_vel`` from each robot's domain into the core, publishes the core's output
  in the right domain, and paces sim time against the wall clock.

Domains and isolation
---------------------
Each robot's keys live in that robot's **own zenoh domain**: the bridge opens a
separate zenoh session per robot that listens on its own loopback endpoint
(robot *i* of the scenario, counted from 0: ``tcp/127.0.0.1:<base_port + i>``,
default base port 7450; overridable per robot) with multicast scouting off and
no ``connect``, so there is no route between domains. A robot's services connect
to their robot's endpoint only. Ground truth (``sim/...``) goes to a separate
truth domain (``tcp/127.0.0.1:<base_port + 100>``) that only evaluation and
training code joins. The bridge, standing for the physical world, is the only
component in more than one domain.

What is published (keys from :mod:`shared.keys`)
------------------------------------------------
Per robot, in its domain: ``camera/rgb`` + ``camera/depth`` (``Image``; depth only for
cameras with depth; at the camera's ``rate_hz`` of sim time, 30 Hz for the package
robot; RGB and depth of one frame share ``frame_seq`` and ``stamp``), ``camera/info``
(``CameraInfo``, 1 Hz), ``camera/landmarks`` (``PoseLandmarks`` per human seen, with
each frame), ``base/odom`` (``Odometry``, 50 Hz), ``base/collision`` (``Collision``, on
contact), ``base/scan`` (``LaserScan``: the messenger's lidar, the package robot's depth-camera scan; 5 Hz,
:mod:`sim_bridge.scan`), ``clock/sim`` (``Clock``, 50 Hz). Subscribed: ``base/cmd_vel`` (``CmdVel``).
In the truth domain: ``sim/truth/poses`` (``SimPoses``, 20 Hz: robots, humans, and each
robot's odometry origin as ``<robot>/odom_origin``) and ``sim/truth/boxes/<robot>``
(``Detections`` with the ground-truth boxes of each camera frame). Subscribed there:
``sim/control/human/<name>`` (``HumanControl``: ``waggle demo`` plays a person -- walk, turn,
take a pose; undecodable or impossible orders are counted in ``Bridge.human_order_rejects``).

Commands: a ``CmdVel`` that fails decoding (wrong type, NaN, implausible values) is
rejected and counted by the robot's Service (``bad CmdVel``) and **stops** the robot;
values beyond the robot's limits are clamped by the world. A command's ``stamp`` is sim
time; 0 means unknown (the receipt time is used); a stamp more than 0.5 s old is stale.

Time: ``rate`` is the real-time factor (sim seconds per wall second); ``0`` means as
fast as possible. Given the same commands at the same sim times, a run is
deterministic for a seed.
"""

from __future__ import annotations

import collections
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from shared import keys
from shared.messages import (
    Box,
    Clock,
    CmdVel,
    Detections,
    HumanControl,
    Image,
    Message,
    Pose2D,
    PoseLandmarks,
    SimPoses,
    decode,
)
from shared.service import RateLimitedLog
from sim_bridge.scan import SCANNERS, raycast_scan
from sim_bridge.world import World

TRUTH_DOMAIN = "sim"
DEFAULT_BASE_PORT = 7450
TRUTH_PORT_OFFSET = 100

log = logging.getLogger("waggle.sim")


def domain_endpoints(robots: list[str], base_port: int = DEFAULT_BASE_PORT,
                     overrides: dict[str, str] | None = None) -> dict[str, str]:
    """The listen endpoint of each domain (robots in scenario order, then the truth domain).

    >>> domain_endpoints(["package", "messenger"])
    {'package': 'tcp/127.0.0.1:7450', 'messenger': 'tcp/127.0.0.1:7451', 'sim': 'tcp/127.0.0.1:7550'}
    """
    out = {r: f"tcp/127.0.0.1:{base_port + i}" for i, r in enumerate(robots)}
    out[TRUTH_DOMAIN] = f"tcp/127.0.0.1:{base_port + TRUTH_PORT_OFFSET}"
    out.update(overrides or {})
    return out


@dataclass
class CoreParams:
    """Output rates [Hz of sim time] and switches of :class:`SimCore`."""

    tick_s: float = 0.01  # [s] sim time per core tick (whole physics steps)
    odom_hz: float = 50.0
    clock_hz: float = 50.0
    info_hz: float = 1.0
    truth_hz: float = 20.0
    cameras: bool = True  # render cameras at all
    camera_robots: tuple[str, ...] | None = None  # None: every robot's camera
    landmarks: bool = True
    truth: bool = True
    scans: bool = True  # each robot's planar scan (sim_bridge.scan.SCANNERS), for its localize service


class _Every:
    """Fires at a fixed rate of sim time (deterministic: multiples of the period)."""

    def __init__(self, hz: float) -> None:
        self.period = 1.0 / hz if hz > 0 else math.inf
        self.next = 0.0

    def due(self, t: float) -> bool:
        if t + 1e-9 >= self.next:
            self.next = (math.floor((t + 1e-9) / self.period) + 1) * self.period
            return True
        return False


class SimCore:
    """World + sensor schedule, no transport. See the module docstring."""

    def __init__(self, world: World, params: CoreParams | None = None) -> None:
        self.world = world
        self.p = params or CoreParams()
        self._odom = {r: _Every(self.p.odom_hz) for r in world.robot_names}
        self._clock = _Every(self.p.clock_hz)
        self._info = {r: _Every(self.p.info_hz) for r in world.robot_names}
        self._truth = _Every(self.p.truth_hz)
        cams = world.robot_names if self.p.camera_robots is None else list(self.p.camera_robots)
        self._camera = ({r: _Every(world.camera_spec(r).rate_hz) for r in cams if r in world.robots}
                        if self.p.cameras else {})
        self.frames: dict[str, int] = dict.fromkeys(world.robot_names, 0)
        self._scanners = {r: SCANNERS[world.robot_spec(r).kind] for r in world.robot_names
                          if self.p.scans and world.robot_spec(r).kind in SCANNERS}
        self._scan_every = {r: _Every(spec.rate_hz) for r, spec in self._scanners.items()}
        self.scans: dict[str, int] = dict.fromkeys(self._scanners, 0)
        self.last_frames: dict[str, object] = {}  # robot -> newest CameraFrame (for dumps)
        self.real_time_factor = 1.0
        self._primed = False

    def command(self, robot: str, msg: CmdVel) -> bool:
        """Apply a decoded command (stamp 0 = unknown: receipt time)."""
        stamp = msg.stamp if msg.stamp > 0 else None
        return self.world.set_cmd_vel(robot, msg.linear, msg.angular, stamp, emergency=bool(msg.emergency))

    def reject(self, robot: str, reason: str = "bad CmdVel") -> None:
        """A command that could not be decoded: count it and stop the robot."""
        self.world.counters(robot)[f"rejected: {reason}"] += 1
        self.world.stop(robot)

    def outputs(self) -> list[tuple[str, str, Message]]:
        """Messages due at the current sim time (call after stepping)."""
        w = self.world
        t = w.time
        out: list[tuple[str, str, Message]] = []
        if self._clock.due(t):
            for r in w.robot_names:
                out.append((r, keys.clock(r), Clock(real_time_factor=self.real_time_factor, stamp=t)))
        for r in w.robot_names:
            if self._odom[r].due(t):
                out.append((r, keys.odom(r), w.odometry(r)))
            if self._info[r].due(t):
                out.append((r, keys.camera_info(r), w.camera_info(r)))
            for c in w.pop_collisions(r):
                out.append((r, keys.collisions(r), c))
            if r in self._scan_every and self._scan_every[r].due(t):
                n = self.scans[r] = self.scans[r] + 1
                out.append((r, keys.scan(r), raycast_scan(w, r, self._scanners[r], n)))
        for r, every in self._camera.items():
            if every.due(t):
                out.extend(self._camera_frame(r, t))
        if self.p.truth and self._truth.due(t):
            poses = [Pose2D(x=p[0], y=p[1], yaw=p[2], name=n, stamp=t)
                     for n in w.robot_names + w.human_names for p in [w.true_pose(n)]]
            poses += [Pose2D(x=s[0], y=s[1], yaw=s[2], name=f"{r}/odom_origin", stamp=t)
                      for r in w.robot_names for s in [w.spawn_pose(r)]]
            out.append((TRUTH_DOMAIN, keys.sim_truth_poses(), SimPoses(poses=poses, stamp=t)))
        return out

    def _camera_frame(self, robot: str, t: float) -> list[tuple[str, str, Message]]:
        w = self.world
        spec = w.camera_spec(robot)
        want_landmarks = self.p.landmarks and bool(w.human_names)
        frame = w.render_camera(robot, want_truth_depth=want_landmarks)
        self.last_frames[robot] = frame
        n = self.frames[robot] = self.frames[robot] + 1
        out: list[tuple[str, str, Message]] = [(robot, keys.rgb(robot),
                                                Image.from_array(frame.rgb, "rgb8", frame_seq=n, stamp=t))]
        if spec.has_depth:
            out.append((robot, keys.depth(robot), Image.from_array(frame.depth_mm, "depth_mm", frame_seq=n, stamp=t)))
        if want_landmarks:
            for human, pts in w.landmarks(robot, frame):
                out.append((robot, keys.sim_landmarks(robot), PoseLandmarks(
                    human=human, points=[[float(v) for v in row] for row in pts], width=spec.width,
                    height=spec.height, source="sim", stamp=t)))
        if self.p.truth:
            boxes = [Box(label=b.label, score=1.0, x1=b.x1, y1=b.y1, x2=b.x2, y2=b.y2, stamp=t) for b in frame.boxes]
            out.append((TRUTH_DOMAIN, keys.sim_truth_boxes(robot), Detections(
                frame_seq=n, frame_stamp=t, width=spec.width, height=spec.height, boxes=boxes, worker="sim", stamp=t)))
        return out

    def advance(self, dt: float | None = None) -> list[tuple[str, str, Message]]:
        """Step the world by ``dt`` (default one tick) and return the messages due.

        The first call also returns what is due at the start time (clock, odometry, camera info...).
        """
        out = []
        if not self._primed:
            self._primed = True
            out = self.outputs()
        self.world.step(self.p.tick_s if dt is None else dt)
        return out + self.outputs()


@dataclass
class BridgeStats:
    ticks: int = 0
    published: int = 0
    commands: int = 0
    wall_started: float = field(default_factory=time.monotonic)


class Bridge:
    """Connects a :class:`SimCore` to one transport per domain (see the module docstring).

    Parameters
    ----------
    core : SimCore
    transports : dict
        ``{robot: Transport, ..., "sim": Transport}``; the truth domain is optional.
    rate : float
        Real-time factor: sim seconds per wall second; 0 = as fast as possible.
    """

    def __init__(self, core: SimCore, transports: dict, rate: float = 1.0, worker: str = "bridge") -> None:
        from shared.service import Service

        self.core = core
        self.rate = float(rate)
        core.real_time_factor = self.rate
        self.transports = transports
        self.services: dict[str, Service] = {}
        self._inbox = {}
        for r in core.world.robot_names:
            if r not in transports:
                raise ValueError(f"no transport for robot {r!r}'s domain")
            svc = Service(transports[r], robot=r, name="sim", worker=worker)
            self.services[r] = svc
            self._inbox[r] = svc.queue(keys.cmd_vel(r), CmdVel, maxlen=64)
        self._truth = transports.get(TRUTH_DOMAIN)
        self._truth_seq: dict[str, int] = {}
        # The truth domain also carries orders for simulated humans (the demo plays the human).
        # Only sim/ keys live there, so this is a bare bounded queue rather than a Service.
        self._human_orders: collections.deque[bytes] = collections.deque(maxlen=32)
        self.human_order_rejects: collections.Counter[str] = collections.Counter()
        self._order_log = RateLimitedLog(log)
        if self._truth is not None:
            self._truth.subscribe(keys.sim_human_control(), lambda _k, payload: self._human_orders.append(payload))
        self.stats = BridgeStats()
        self._stop = False
        self._seen_rejects = {r: 0 for r in self._inbox}

    def stop(self) -> None:
        self._stop = True

    def _publish(self, domain: str, key: str, msg: Message) -> None:
        from shared.messages import encode

        if domain == TRUTH_DOMAIN:
            if self._truth is None:
                return
            msg.seq = self._truth_seq.get(key, 0)
            self._truth_seq[key] = msg.seq + 1
            self._truth.publish(key, encode(msg))
        else:
            self.services[domain].publish(key, msg)
        self.stats.published += 1

    def _commands(self) -> None:
        while self._human_orders:
            payload = self._human_orders.popleft()
            try:
                order = decode(payload, HumanControl)
                self.core.world.command_human(
                    order.human, body=order.body or None,
                    x=None if math.isnan(order.x) else order.x, y=None if math.isnan(order.y) else order.y,
                    heading=None if math.isnan(order.heading_rad) else order.heading_rad,
                    walk_speed_m_s=order.walk_speed_m_s)
            except ValueError as exc:  # MessageError is a ValueError too
                self.human_order_rejects["bad HumanControl"] += 1
                self._order_log.warning("bad HumanControl", str(exc))
        for r, inbox in self._inbox.items():
            svc = self.services[r]
            for msg in inbox.drain():
                self.stats.commands += 1
                if not self.core.command(r, msg):
                    svc.reject("cmd_vel not accepted", f"{r}: {dict(self.core.world.counters(r))}")
            bad = svc.rejects["bad CmdVel"]
            if bad > self._seen_rejects[r]:
                self._seen_rejects[r] = bad
                self.core.reject(r)

    def tick(self) -> None:
        """One tick: apply commands, step, publish what is due."""
        self._commands()
        for domain, key, msg in self.core.advance():
            self._publish(domain, key, msg)
        self.stats.ticks += 1
        for svc in self.services.values():
            svc.clock.observe(self.core.world.time)
            svc.publish_status()

    def run(self, duration_s: float | None = None, on_tick: Callable[[SimCore], None] | None = None,
            progress_every_s: float = 10.0) -> None:
        """Run until stopped (or ``duration_s`` of sim time), paced by the real-time factor."""
        world = self.core.world
        t_sim0, t_wall0 = world.time, time.monotonic()
        next_report = t_wall0 + progress_every_s
        while not self._stop:
            if duration_s is not None and world.time - t_sim0 >= duration_s - 1e-9:
                break
            self.tick()
            if on_tick is not None:
                on_tick(self.core)
            now = time.monotonic()
            if self.rate > 0:
                ahead = (world.time - t_sim0) / self.rate - (now - t_wall0)
                if ahead > 0:
                    time.sleep(min(ahead, 0.1))
            if now >= next_report:
                next_report = now + progress_every_s
                rtf = (world.time - t_sim0) / max(now - t_wall0, 1e-9)
                log.info("sim t=%.1f s, real-time factor %.2f (target %s), %d messages, counters %s",
                         world.time, rtf, self.rate or "max", self.stats.published,
                         {r: dict(world.counters(r)) for r in world.robot_names})

    def close(self) -> None:
        for svc in self.services.values():
            try:
                svc.publish_status(force=True)
            finally:
                svc.close()
        if self._truth is not None:
            self._truth.close()


def open_domain_sessions(endpoints: dict[str, str]) -> dict:
    """Open one zenoh peer session per domain, each listening on its own endpoint, multicast off."""
    import zenoh

    from shared.zenoh_config import ZenohSettings

    sessions = {}
    try:
        for domain, ep in endpoints.items():
            conf = ZenohSettings(mode="peer", listen=[ep], multicast=False).to_config()
            sessions[domain] = zenoh.open(conf)
    except Exception:
        for s in sessions.values():
            s.close()
        raise
    return sessions


__all__ = ["SimCore", "CoreParams", "Bridge", "domain_endpoints", "open_domain_sessions", "TRUTH_DOMAIN",
           "DEFAULT_BASE_PORT"]
