"""The small base every waggle service stands on.

A :class:`Service` talks through a :class:`Transport`: :class:`ZenohTransport`
on a robot, or :class:`InProcessBus` in tests and in-process evaluation (the
fake transport lets tests run without any network). It gives a service:

* a liveliness token ``waggle/<robot>/alive/<service>/<worker>``;
* inboxes: :meth:`Service.latest` keeps only the newest sample (sensor
  streams), :meth:`Service.queue` keeps a bounded FIFO (events that must not
  be skipped); zenoh callbacks only store bytes, decoding happens in the
  service thread;
* :meth:`Service.reject`: counts and logs bad input, rate-limited;
* periodic :class:`~shared.messages.ServiceStatus` on ``.../status/...``;
* a loop that stops cleanly on SIGTERM/SIGINT within a second.

:func:`run_service` parses the common flags and runs one service.

Examples
--------
>>> from shared import keys
>>> from shared.messages import CmdVel
>>> bus = InProcessBus()
>>> svc = Service(bus.transport(), robot="r1", name="demo", worker="w0")
>>> inbox = svc.latest(keys.cmd_vel("r1"), CmdVel)
>>> svc.publish(keys.cmd_vel("r1"), CmdVel(linear=0.1))
>>> inbox.take().linear
0.1
>>> bus.transport().publish(keys.cmd_vel("r1"), b"garbage")
>>> inbox.take() is None, svc.rejects["bad CmdVel"]
(True, 1)
>>> svc.close()
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import functools
import logging
import math
import os
import re
import secrets
import signal
import socket
import threading
import time
from collections.abc import Callable, Iterable
from typing import Any, Generic, Protocol, TypeVar

from shared import keys
from shared.args import ArgumentParser
from shared.clock import StampClock
from shared.messages import Clock, Message, MessageError, ServiceStatus, decode, encode
from shared.zenoh_config import ZenohSettings, add_zenoh_arguments, settings_from_args

M = TypeVar("M", bound=Message)
Callback = Callable[[str, bytes], None]
AliveCallback = Callable[[str, bool], None]


# --------------------------------------------------------------------------
# Transports
# --------------------------------------------------------------------------


class Transport(Protocol):
    """What a service needs from the middleware."""

    def publish(self, key: str, payload: bytes) -> None: ...
    def subscribe(self, key: str, callback: Callback) -> Any: ...
    def declare_token(self, key: str) -> Any: ...
    def alive(self, pattern: str, timeout_s: float = 1.0) -> list[str]: ...
    def watch_alive(self, pattern: str, callback: AliveCallback) -> Any: ...
    def close(self) -> None: ...


class ZenohTransport:
    """A :class:`Transport` over an open ``zenoh.Session``."""

    def __init__(self, session) -> None:
        self.session = session
        self._publishers: dict[str, Any] = {}
        self._handles: list[Any] = []
        self._lock = threading.Lock()

    def publish(self, key: str, payload: bytes) -> None:
        with self._lock:
            pub = self._publishers.get(key)
            if pub is None:
                pub = self._publishers[key] = self.session.declare_publisher(key)
        pub.put(payload)

    def subscribe(self, key: str, callback: Callback) -> Any:
        def on_sample(sample) -> None:
            callback(str(sample.key_expr), sample.payload.to_bytes())

        handle = self.session.declare_subscriber(key, on_sample)
        self._handles.append(handle)
        return handle

    def declare_token(self, key: str) -> Any:
        token = self.session.liveliness().declare_token(key)
        self._handles.append(token)
        return token

    def alive(self, pattern: str, timeout_s: float = 1.0) -> list[str]:
        found = []
        for reply in self.session.liveliness().get(pattern, timeout=timeout_s):
            if reply.ok is not None:
                found.append(str(reply.ok.key_expr))
        return sorted(set(found))

    def watch_alive(self, pattern: str, callback: AliveCallback) -> Any:
        import zenoh

        def on_sample(sample) -> None:
            callback(str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT)

        handle = self.session.liveliness().declare_subscriber(pattern, on_sample, history=True)
        self._handles.append(handle)
        return handle

    def close(self) -> None:
        for handle in reversed(self._handles):
            try:
                handle.undeclare()
            except Exception:  # already gone with the session
                pass
        self._handles.clear()
        for pub in self._publishers.values():
            try:
                pub.undeclare()
            except Exception:
                pass
        self._publishers.clear()


@functools.lru_cache(maxsize=65536)
def _intersects(pattern: str, key: str) -> bool:
    # a robot has a few hundred (pattern, key) pairs; zenoh's KeyExpr parses both every time (a tenth of an
    # in-process mission's time went here)
    return keys.matches(pattern, key)


class InProcessBus:
    """A fake zenoh for tests and in-process runs: synchronous delivery, same key semantics.

    Each :meth:`transport` is one participant; tokens vanish when it closes.
    """

    def __init__(self) -> None:
        self._subs: list[tuple[str, Callback, object]] = []
        self._tokens: dict[str, object] = {}
        self._alive_watchers: list[tuple[str, AliveCallback, object]] = []
        self._lock = threading.RLock()

    def transport(self) -> _InProcessTransport:
        return _InProcessTransport(self)

    def _publish(self, key: str, payload: bytes) -> None:
        with self._lock:
            targets = [cb for pattern, cb, _ in self._subs if _intersects(pattern, key)]
        for cb in targets:
            cb(key, payload)

    def _set_token(self, key: str, owner: object, alive: bool) -> None:
        with self._lock:
            if alive:
                self._tokens[key] = owner
            else:
                self._tokens.pop(key, None)
            watchers = [cb for pattern, cb, _ in self._alive_watchers if _intersects(pattern, key)]
        for cb in watchers:
            cb(key, alive)


class _InProcessTransport:
    def __init__(self, bus: InProcessBus) -> None:
        self.bus = bus
        self._tokens: list[str] = []

    def publish(self, key: str, payload: bytes) -> None:
        self.bus._publish(key, payload)

    def subscribe(self, key: str, callback: Callback) -> Any:
        with self.bus._lock:
            self.bus._subs.append((key, callback, self))
        return (key, callback)

    def declare_token(self, key: str) -> Any:
        self._tokens.append(key)
        self.bus._set_token(key, self, True)
        return key

    def alive(self, pattern: str, timeout_s: float = 1.0) -> list[str]:
        with self.bus._lock:
            return sorted(k for k in self.bus._tokens if _intersects(pattern, k))

    def watch_alive(self, pattern: str, callback: AliveCallback) -> Any:
        with self.bus._lock:
            self.bus._alive_watchers.append((pattern, callback, self))
            existing = [k for k in self.bus._tokens if _intersects(pattern, k)]
        for k in existing:
            callback(k, True)
        return pattern

    def close(self) -> None:
        for key in self._tokens:
            self.bus._set_token(key, self, False)
        self._tokens.clear()
        with self.bus._lock:
            self.bus._subs = [s for s in self.bus._subs if s[2] is not self]
            self.bus._alive_watchers = [w for w in self.bus._alive_watchers if w[2] is not self]


# --------------------------------------------------------------------------
# Inboxes and logging
# --------------------------------------------------------------------------


class RateLimitedLog:
    """Logs a given reason at most once per ``period_s``, saying how many were suppressed."""

    def __init__(self, logger: logging.Logger, period_s: float = 5.0) -> None:
        self.logger = logger
        self.period_s = period_s
        self._last: dict[str, float] = {}
        self._suppressed: collections.Counter[str] = collections.Counter()

    def warning(self, reason: str, detail: str) -> None:
        now = time.monotonic()
        last = self._last.get(reason)
        if last is not None and now - last < self.period_s:
            self._suppressed[reason] += 1
            return
        more = self._suppressed.pop(reason, 0)
        self._last[reason] = now
        suffix = f" (+{more} more since last report)" if more else ""
        self.logger.warning("rejected: %s: %s%s", reason, detail, suffix)


class Inbox(Generic[M]):
    """Raw payloads from one key, bounded; decoded and validated on :meth:`take`.

    ``maxlen=1`` is a latest-value slot: a consumer always reads the newest
    sample and older ones are overwritten (sensor streams).
    """

    def __init__(self, service: Service, key: str, cls: type[M], maxlen: int, drives_clock: bool) -> None:
        self.service = service
        self.key = key
        self.cls = cls
        self.drives_clock = drives_clock
        self._items: collections.deque[tuple[str, bytes]] = collections.deque(maxlen=maxlen)
        self._lock = threading.Lock()
        self.dropped = 0

    def _put(self, key: str, payload: bytes) -> None:
        with self._lock:
            if self._items.maxlen != 1 and len(self._items) == self._items.maxlen:
                self.dropped += 1
            self._items.append((key, payload))
        self.service._wake.set()

    def _decode(self, key: str, payload: bytes) -> M | None:
        try:
            msg = decode(payload, self.cls)
        except MessageError as exc:
            self.service.reject(f"bad {self.cls.__name__}", f"{key}: {exc}")
            return None
        if self.drives_clock:
            self.service.clock.observe(msg.stamp)
        return msg

    def take(self) -> M | None:
        """The oldest pending message (the only one, for a latest slot), or None."""
        taken = self.take_with_key()
        return None if taken is None else taken[1]

    def take_with_key(self) -> tuple[str, M] | None:
        """Like :meth:`take`, with the key it arrived on."""
        while True:
            with self._lock:
                if not self._items:
                    return None
                key, payload = self._items.popleft()
            msg = self._decode(key, payload)
            if msg is not None:
                return key, msg

    def drain(self) -> list[M]:
        """All pending valid messages, oldest first."""
        out = []
        while (msg := self.take()) is not None:
            out.append(msg)
        return out


# --------------------------------------------------------------------------
# Service
# --------------------------------------------------------------------------


def default_worker_id() -> str:
    """host-pid-random: containers on the host network share the hostname and are all PID 1."""
    raw = f"{socket.gethostname()}-{os.getpid()}-{secrets.token_hex(3)}".lower()
    return re.sub(r"[^a-z0-9_-]", "-", raw)[:64]


class Service:
    """Base of every waggle service: see the module docstring."""

    def __init__(self, transport: Transport, robot: str, name: str, worker: str | None = None,
                 status_period_s: float = 1.0) -> None:
        self.transport = transport
        self.robot = keys.validate_robot_id(robot)
        self.name = name
        self.worker = worker or default_worker_id()
        self.log = logging.getLogger(f"waggle.{name}")
        self.rejects: collections.Counter[str] = collections.Counter()
        self.processed = 0
        self.clock = StampClock()
        self.status_period_s = status_period_s
        self._rate_log = RateLimitedLog(self.log)
        self._seq: collections.Counter[str] = collections.Counter()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._started = time.monotonic()
        self._last_status = 0.0
        self._inboxes: list[Inbox] = []
        self.transport.declare_token(keys.alive(self.robot, name, self.worker))
        self._clock_inbox = self.latest(keys.clock(self.robot), Clock, drives_clock=True)

    # inputs
    def _inbox(self, key: str, cls: type[M], maxlen: int, drives_clock: bool) -> Inbox[M]:
        inbox = Inbox(self, key, cls, maxlen, drives_clock)
        self.transport.subscribe(key, inbox._put)
        self._inboxes.append(inbox)
        return inbox

    def latest(self, key: str, cls: type[M], drives_clock: bool = False) -> Inbox[M]:
        """Subscribe ``key`` keeping only the newest sample."""
        return self._inbox(key, cls, 1, drives_clock)

    def queue(self, key: str, cls: type[M], maxlen: int = 32, drives_clock: bool = False) -> Inbox[M]:
        """Subscribe ``key`` keeping up to ``maxlen`` samples (oldest dropped, and counted)."""
        return self._inbox(key, cls, maxlen, drives_clock)

    # outputs
    def publish(self, key: str, msg: Message) -> None:
        """Stamp a sequence number and publish. A message that fails validation is not sent."""
        msg.seq = self._seq[key]
        self._seq[key] += 1
        try:
            payload = encode(msg)
        except MessageError as exc:
            self.reject("refused to publish invalid output", f"{key}: {exc}")
            return
        self.transport.publish(key, payload)

    def reject(self, reason: str, detail: str = "") -> None:
        """Count a piece of bad input and log it, rate-limited."""
        self.rejects[reason] += 1
        self._rate_log.warning(reason, detail)

    def now(self) -> float:
        """Sim/sensor time [s]: the newest clock or sensor stamp seen."""
        self._clock_inbox.take()
        return self.clock.now()

    # running
    def stop(self) -> None:
        self._stop.set()
        self._wake.set()

    @property
    def stopping(self) -> bool:
        return self._stop.is_set()

    def status(self) -> ServiceStatus:
        dropped = {f"dropped {i.cls.__name__}": i.dropped for i in self._inboxes if i.dropped}
        return ServiceStatus(robot=self.robot, service=self.name, worker=self.worker, processed=self.processed,
                             rejected=dict(self.rejects) | dropped, uptime_s=time.monotonic() - self._started,
                             stamp=self.clock.now())

    def publish_status(self, force: bool = False) -> None:
        wall = time.monotonic()
        if force or wall - self._last_status >= self.status_period_s:
            self._last_status = wall
            self.publish(keys.status(self.robot, self.name, self.worker), self.status())

    def step(self) -> None:
        """Do one round of work on whatever arrived. Subclasses override."""

    def run(self, idle_timeout_s: float = 0.05) -> None:
        """Call :meth:`step` whenever input arrives (or every ``idle_timeout_s``) until stopped.

        An exception in :meth:`step` is logged and counted, never fatal:
        a robot's service must outlive one bad message.
        """
        self.log.info("%s up for robot %s (worker %s)", self.name, self.robot, self.worker)
        self.publish_status(force=True)
        while not self._stop.is_set():
            self._wake.wait(idle_timeout_s)
            self._wake.clear()
            if self._stop.is_set():
                break
            try:
                self.step()
            except Exception as exc:  # noqa: BLE001 - keep the service alive, but say so loudly
                self.rejects["internal error"] += 1
                self.log.exception("step failed: %s", exc)
            self.publish_status()
        self.log.info("%s stopping", self.name)

    def close(self) -> None:
        self.stop()
        self.transport.close()


# --------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------


def parse_pose(text: str) -> tuple[float, float, float]:
    """``"X,Y,YAW"`` [m, m, rad] -> three finite floats (a start pose or an odometry origin on the map).

    Raises ValueError naming the problem.

    >>> parse_pose("1.5,-2,0.25")
    (1.5, -2.0, 0.25)
    """
    try:
        values = tuple(float(p) for p in str(text).split(","))
    except ValueError:
        raise ValueError(f"--pose {text!r}: expected X,Y,YAW numbers") from None
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise ValueError(f"--pose {text!r}: expected three finite numbers X,Y,YAW")
    return values  # type: ignore[return-value]


def pose_arg(text: str) -> tuple[float, float, float]:
    """:func:`parse_pose` as an argparse ``type``."""
    try:
        return parse_pose(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def unit_interval_arg(text: str) -> float:
    """An argparse ``type`` for a number in [0, 1] (scores, thresholds)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"{value} is not in [0, 1]")
    return value


def service_parser(name: str, description: str) -> argparse.ArgumentParser:
    """The flags every service takes; env vars give the defaults (for compose)."""
    parser = ArgumentParser(prog=f"waggle {name}", description=description)
    parser.add_argument("--robot", default=os.environ.get("WAGGLE_ROBOT"), help="robot id (env WAGGLE_ROBOT)")
    parser.add_argument("--worker", default=os.environ.get("WAGGLE_WORKER"),
                        help="worker id (env WAGGLE_WORKER; default host-pid)")
    parser.add_argument("--config", default=os.environ.get("WAGGLE_CONFIG"),
                        help="robot config YAML (env WAGGLE_CONFIG)")
    parser.add_argument("--log-level", default=os.environ.get("WAGGLE_LOG_LEVEL", "INFO"),
                        help="logging level (env WAGGLE_LOG_LEVEL)")
    add_zenoh_arguments(parser)
    return parser


def configure_logging(level: str) -> None:
    logging.basicConfig(level=getattr(logging, str(level).upper(), logging.INFO),
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")


def open_session(settings: ZenohSettings):
    """Open a zenoh session; a peer listens on loopback only unless told otherwise."""
    import zenoh

    if settings.mode == "peer" and not settings.listen and settings.config_file is None:
        settings = ZenohSettings(settings.mode, settings.connect, ["tcp/127.0.0.1:0"], settings.multicast, None)
    return zenoh.open(settings.to_config())


def install_stop_handlers(stop: Callable[[], None]) -> None:
    """SIGTERM and SIGINT ask the service to stop (the loop exits within its idle timeout)."""

    def handler(signum, _frame) -> None:
        logging.getLogger("waggle").info("signal %s: stopping", signal.Signals(signum).name)
        stop()

    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, handler)


@contextlib.contextmanager
def _environment(overrides: dict[str, str]):
    """Set environment variables for the duration of a ``with`` block (a service's compose environment)."""
    saved = {k: os.environ.get(k) for k in overrides}
    os.environ.update({k: str(v) for k, v in overrides.items()})
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def build_in_process(build_parser: Callable[[], argparse.ArgumentParser],
                     build: Callable[[Transport, argparse.Namespace], Service], argv: Iterable[str],
                     transport: Transport, environ: dict[str, str] | None = None) -> Service:
    """Build a service as its process would (its own parser and factory), on a transport of this process.

    ``environ`` is laid over the environment while the command line is parsed and the service built (the
    parsers take their defaults from ``WAGGLE_*`` variables, as under compose). A command line or config the
    service rejects raises ValueError with the parser's reason, where the process would exit 2.

    >>> bus = InProcessBus()
    >>> parser = lambda: service_parser("x", "test")
    >>> svc = build_in_process(parser, lambda t, a: Service(t, a.robot, "x"), ["--robot", "r1"], bus.transport())
    >>> svc.robot, svc.name
    ('r1', 'x')
    >>> build_in_process(parser, lambda t, a: None, ["--robot", "R!"], bus.transport())
    Traceback (most recent call last):
    ...
    ValueError: robot id 'R!' must match ^[a-z][a-z0-9_-]{0,31}$
    """
    argv = list(argv)
    with _environment(environ or {}):
        parser = build_parser()

        def error(message: str):
            raise ValueError(f"{parser.prog}: {message}")

        parser.error = error  # one line instead of usage text and SystemExit
        args = parser.parse_args(argv)
        if not args.robot:
            raise ValueError(f"{parser.prog}: --robot (or env WAGGLE_ROBOT) is required")
        keys.validate_robot_id(args.robot)
        try:
            return build(transport, args)
        except OSError as exc:  # a config or model file it cannot read: the process would exit 2 too
            raise ValueError(f"{parser.prog}: {exc}") from None


def run_service(argv: Iterable[str] | None, parser: argparse.ArgumentParser,
                factory: Callable[[Transport, argparse.Namespace], Service]) -> int:
    """Parse flags, open zenoh, build the service with ``factory`` and run it until signalled."""
    args = parser.parse_args(None if argv is None else list(argv))
    configure_logging(args.log_level)
    if not args.robot:
        parser.error("--robot (or env WAGGLE_ROBOT) is required")
    try:
        keys.validate_robot_id(args.robot)
        settings = settings_from_args(args)
    except ValueError as exc:
        parser.error(str(exc))
    with open_session(settings) as session:
        transport = ZenohTransport(session)
        try:
            service = factory(transport, args)
        except (ValueError, OSError) as exc:
            logging.getLogger("waggle").error("%s: cannot start: %s", parser.prog, exc)
            return 2
        install_stop_handlers(service.stop)
        try:
            service.run()
        finally:
            service.publish_status(force=True)
            transport.close()
    return 0
