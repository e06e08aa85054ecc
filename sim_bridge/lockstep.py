"""A whole mission in one process, in lock-step: the simulator ticks, then every service of every robot steps.

``waggle demo`` runs each service as its own process over zenoh, paced by the wall clock. Here the very same
services run in this process instead: built from the same compose definitions (their command lines and
environments, :class:`shared.supervisor.ServiceSpec`), each robot on its own in-process bus (its domain, as
the processes have theirs) and the simulator bridge publishing into them. After every simulator tick each
service's ``step()`` runs once, in the robot's pipeline order, so a camera frame is detected, tracked,
classified and acted on before the next tick.

What that buys: a mission is deterministic for its seed, runs as fast as one core allows, and many run side
by side (``waggle trials``). What it leaves out: transport latency, process scheduling and the wall clock, which
the process mode (``waggle trials --processes``, ``waggle demo``) keeps.

Examples
--------
>>> from shared.supervisor import ServiceSpec
>>> build_from_spec(ServiceSpec("nope", ("frobnicate",)), None)
Traceback (most recent call last):
...
ValueError: service nope: 'frobnicate' is not a waggle service command
"""

from __future__ import annotations

import collections
import importlib
import logging
from collections.abc import Iterable

from shared.service import InProcessBus, Service, build_in_process
from shared.supervisor import ServiceSpec
from sim_bridge.bridge import TRUTH_DOMAIN, Bridge, SimCore

log = logging.getLogger("waggle.lockstep")

#: command -> module with build_parser() and build(transport, args) for the service
SERVICE_MODULES: dict[str, str] = {
    "pose": "services.pose.service", "detect": "services.detect.service", "track": "services.track.service",
    "classify": "services.classify.service", "decode": "services.decode.service",
    "plan": "services.plan.service", "dance": "services.dance.service",
    "localize": "services.localize.service", "record": "services.record.service",
}


def build_from_spec(spec: ServiceSpec, transport) -> Service:
    """The service a compose definition describes, built in this process on ``transport``.

    Raises ValueError (naming the service) for a command that is not a service or a command line or config
    it rejects, as the process would exit 2.
    """
    if not spec.command or spec.command[0] not in SERVICE_MODULES:
        head = spec.command[0] if spec.command else ""
        raise ValueError(f"service {spec.name}: {head!r} is not a waggle service command")
    module = importlib.import_module(SERVICE_MODULES[spec.command[0]])
    try:
        return build_in_process(module.build_parser, module.build, list(spec.command[1:]), transport,
                                spec.environment)
    except ValueError as exc:
        raise ValueError(f"service {spec.name}: {exc}") from None


class LockStep:
    """The simulator and every robot's services, stepped together (see the module docstring).

    Parameters
    ----------
    core : SimCore
        The world and its sensor schedule.
    stacks : dict
        ``{robot: [ServiceSpec, ...]}`` in pipeline order (pose, detect, track, ... plan).
    """

    def __init__(self, core: SimCore, stacks: dict[str, Iterable[ServiceSpec]]) -> None:
        self.core = core
        self.buses = {d: InProcessBus() for d in (*core.world.robot_names, TRUTH_DOMAIN)}
        self.bridge = Bridge(core, {d: b.transport() for d, b in self.buses.items()}, rate=0.0)
        self.services: list[tuple[str, str, Service]] = []
        try:
            for robot, specs in stacks.items():
                if robot not in self.buses:
                    raise ValueError(f"no robot {robot!r} in the world (robots: {', '.join(core.world.robot_names)})")
                for spec in specs:
                    self.services.append((robot, spec.name, build_from_spec(spec, self.buses[robot].transport())))
        except Exception:
            self.close()  # what was built so far lets go of its buses
            raise
        self.errors: collections.Counter[str] = collections.Counter()  # "robot/service" -> exceptions in step()

    @property
    def time(self) -> float:
        """Sim time [s]."""
        return self.core.world.time

    def transports(self) -> dict:
        """A fresh transport on every domain's bus (for a judge that watches, as the demo's does over zenoh)."""
        return {d: b.transport() for d, b in self.buses.items()}

    def tick(self) -> None:
        """One simulator tick, then one step of every service in order."""
        self.bridge.tick()
        for robot, name, svc in self.services:
            try:
                svc.step()
            except Exception as exc:  # noqa: BLE001 - as Service.run: a robot's service outlives one bad step
                self.errors[f"{robot}/{name}"] += 1
                svc.rejects["internal error"] += 1
                log.exception("%s/%s: step failed: %s", robot, name, exc)

    def advance(self, seconds: float) -> None:
        """Tick until ``seconds`` of sim time have passed."""
        end = self.time + seconds
        while self.time < end - 1e-9:
            self.tick()

    def close(self) -> None:
        for _robot, _name, svc in self.services:
            svc.close()  # its tokens and subscriptions go with its transport
        self.services = []
        self.bridge.close()
