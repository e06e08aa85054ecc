"""``waggle up``: run a robot's services as supervised local processes.

The service definitions live in one place, ``compose.yaml``: the command and
environment of each service, which robot profile runs it, its restart policy
and replica count. ``waggle up`` reads that file (with the same ``${VAR}``
interpolation and env-file rules as ``docker compose``) and runs the selected
services as local subprocesses instead of containers, so there is no second
list of services to drift out of step.

::

    waggle up --robot package                    # the package robot's whole stack
    waggle up detect track --robot package       # a subset
    waggle up --robot package --scale detect=2   # two detect workers
    waggle up --profile sim                      # the simulator bridge

What it does:

* selects the services whose ``profiles`` contain the robot's profile (the
  ``COMPOSE_PROFILES`` of its env file ``deploy/<robot>.env``, else the robot
  id), or the ones named on the command line;
* starts each as ``python -m shared.cli <command>`` (the image's entrypoint is
  ``waggle``) with the service's environment, its output prefixed by
  ``<service>-<n> |`` like compose, or written to ``--log-dir``;
* restarts a process that exits, as its compose ``restart`` policy says
  (``unless-stopped``/``always``: any exit; ``on-failure``: non-zero; ``no``:
  never), after an exponential backoff that resets once a process has run
  for a while, and logs every restart;
* forwards SIGINT/SIGTERM to all children, waits for them (the compose
  ``stop_grace_period``, default 10 s) and kills whatever is left.

The same machinery is a library (:func:`load_stack`, :class:`Supervisor`)
for ``waggle demo`` and for tests; :class:`ComposeLauncher` runs the same
stacks as ``docker compose`` projects behind the same start/step/stop interface.

Examples
--------
>>> interpolate("tcp/${HOST:-127.0.0.1}:${PORT}", {"PORT": "7451"})
'tcp/127.0.0.1:7451'
>>> BackoffPolicy(initial_s=0.5, factor=2.0, max_s=3.0).delay_s(4)
3.0
"""

from __future__ import annotations

import argparse
import logging
import os
import re
import shlex
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

log = logging.getLogger("waggle.up")

RESTART_POLICIES = ("no", "always", "unless-stopped", "on-failure")


class ComposeError(ValueError):
    """The compose file, an env file or the service selection is unusable."""


# --------------------------------------------------------------------------
# Reading compose.yaml (pure functions)
# --------------------------------------------------------------------------

_NAME_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_OPS = (":-", ":?", ":+", "-", "?", "+")


def interpolate(value: str, env: Mapping[str, str]) -> str:
    """Substitute variables in ``value`` the way docker compose does.

    Supports ``$VAR``, ``${VAR}``, ``${VAR:-default}`` / ``${VAR-default}``
    (default when unset-or-empty / unset), ``${VAR:?message}`` /
    ``${VAR?message}`` (error), ``${VAR:+alt}`` / ``${VAR+alt}`` and ``$$``
    for a literal ``$``. An unset variable without default becomes ``""``.

    Parameters
    ----------
    value : str
        Text from the compose file.
    env : Mapping[str, str]
        Variables to substitute.

    Returns
    -------
    str
        The text with every variable substituted.

    Raises
    ------
    ComposeError
        For ``${VAR:?message}`` with VAR unset (or empty) and for a ``$``
        that starts no valid substitution.

    Examples
    --------
    >>> interpolate("${A:-x}-${B-y}-$$C-${D:+set}", {"B": "", "D": "1"})
    'x--$C-set'
    >>> interpolate("${A:-${B:-nested}}/$B", {})
    'nested/'
    >>> interpolate("${ROBOT:?set WAGGLE_ROBOT}", {})
    Traceback (most recent call last):
    ...
    shared.supervisor.ComposeError: ROBOT: set WAGGLE_ROBOT
    """
    out: list[str] = []
    i = 0
    while i < len(value):
        char = value[i]
        if char != "$":
            out.append(char)
            i += 1
            continue
        nxt = value[i + 1:i + 2]
        if nxt == "$":
            out.append("$")
            i += 2
            continue
        if nxt != "{":
            match = _NAME_RE.match(value, i + 1)
            if not match:
                raise ComposeError(f"invalid interpolation in {value!r} at position {i}")
            out.append(env.get(match.group()) or "")
            i = match.end()
            continue
        depth, j = 1, i + 2
        while j < len(value) and depth:
            depth += {"{": 1, "}": -1}.get(value[j], 0)
            j += 1
        if depth:
            raise ComposeError(f"unterminated ${{ in {value!r}")
        body = value[i + 2:j - 1]
        match = _NAME_RE.match(body)
        if not match:
            raise ComposeError(f"invalid interpolation ${{{body}}} in {value!r}")
        name, rest = match.group(), body[match.end():]
        op = next((o for o in _OPS if rest.startswith(o)), None)
        if rest and op is None:
            raise ComposeError(f"invalid interpolation ${{{body}}} in {value!r}")
        current = env.get(name)
        if op is None:
            out.append(current or "")
        else:
            arg = rest[len(op):]
            missing = current is None or (op.startswith(":") and current == "")
            if op.endswith("-"):
                out.append(interpolate(arg, env) if missing else current)
            elif op.endswith("?"):
                if missing:
                    raise ComposeError(f"{name}: {arg or 'required variable is not set'}")
                out.append(current)
            else:  # "+"
                out.append("" if missing else interpolate(arg, env))
        i = j
    return "".join(out)


def read_env_file(path: str | os.PathLike[str]) -> dict[str, str]:
    """Read a compose env file: ``KEY=VALUE`` lines, ``#`` comments, optional quotes.

    Examples
    --------
    >>> import tempfile, os
    >>> with tempfile.NamedTemporaryFile("w", suffix=".env", delete=False) as f:
    ...     _ = f.write("# robot\\nWAGGLE_ROBOT=package\\nexport A='x y'\\nB=\\"q\\"  \\n")
    >>> read_env_file(f.name)
    {'WAGGLE_ROBOT': 'package', 'A': 'x y', 'B': 'q'}
    >>> os.unlink(f.name)
    """
    values: dict[str, str] = {}
    try:
        lines = Path(path).read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise ComposeError(f"cannot read env file {path}: {exc.strerror or exc}") from exc
    for number, raw in enumerate(lines, start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if line.startswith("export "):
            line = line[len("export "):].lstrip()
        key, sep, val = line.partition("=")
        key, val = key.strip(), val.strip()
        if not sep or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", key):
            raise ComposeError(f"{path}:{number}: expected KEY=VALUE, got {raw!r}")
        if len(val) >= 2 and val[0] == val[-1] and val[0] in "'\"":
            val = val[1:-1]
        values[key] = val
    return values


def load_compose(path: str | os.PathLike[str]) -> dict:
    """Parse a compose file (YAML anchors and ``<<`` merge keys included)."""
    import yaml

    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise ComposeError(f"cannot read compose file {path}: {exc.strerror or exc}") from exc
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ComposeError(f"{path}: not valid YAML: {exc}") from exc
    if not isinstance(doc, dict) or not isinstance(doc.get("services"), dict) or not doc["services"]:
        raise ComposeError(f"{path}: no 'services' mapping")
    return doc


def parse_duration_s(text: str | int | float | None, default_s: float) -> float:
    """Compose durations: ``10s``, ``1m30s``, ``500ms``, ``1h`` or a bare number [s].

    >>> parse_duration_s("1m30s", 10.0), parse_duration_s("500ms", 10.0), parse_duration_s(None, 10.0)
    (90.0, 0.5, 10.0)
    """
    if text is None:
        return default_s
    if isinstance(text, (int, float)):
        return float(text)
    parts = re.findall(r"(\d+(?:\.\d+)?)(ms|us|h|m|s)", str(text).strip())
    if not parts or "".join(n + u for n, u in parts) != str(text).strip():
        raise ComposeError(f"bad duration {text!r} (e.g. 10s, 1m30s, 500ms)")
    scale = {"h": 3600.0, "m": 60.0, "s": 1.0, "ms": 1e-3, "us": 1e-6}
    return sum(float(n) * scale[u] for n, u in parts)


@dataclass(frozen=True)
class StackSource:
    """Where a :class:`ServiceSpec` came from: enough to run it with ``docker compose`` instead."""

    compose_file: str
    env_file: str | None
    profile: str
    robot: str | None
    variables: dict[str, str] = field(default_factory=dict)  # the interpolation variables used


@dataclass(frozen=True)
class ServiceSpec:
    """One compose service, interpolated, as ``waggle up`` runs it.

    ``command`` are the arguments to the image's entrypoint (``waggle``);
    ``entrypoint``, when the compose service overrides it, replaces that.
    """

    name: str
    command: tuple[str, ...]
    environment: dict[str, str] = field(default_factory=dict)
    entrypoint: tuple[str, ...] | None = None
    profiles: tuple[str, ...] = ()
    restart: str = "no"
    replicas: int = 1
    stop_grace_s: float = 10.0  # [s]
    source: StackSource | None = None

    def argv(self, python: str | None = None) -> list[str]:
        """The local command line: the image runs ``waggle <command>``, here ``python -m shared.cli``."""
        python = python or sys.executable
        if self.entrypoint:
            head = list(self.entrypoint)
            if head[0] in ("python", "python3"):
                head[0] = python
            return head + list(self.command)
        return [python, "-m", "shared.cli", *self.command]


def _as_args(value, env: Mapping[str, str], what: str) -> tuple[str, ...] | None:
    if value is None:
        return None
    if isinstance(value, str):
        return tuple(shlex.split(interpolate(value, env)))
    if isinstance(value, list) and all(isinstance(v, (str, int, float)) for v in value):
        return tuple(interpolate(str(v), env) for v in value)
    raise ComposeError(f"{what} must be a string or a list of strings")


def _as_environment(value, env: Mapping[str, str], what: str) -> dict[str, str]:
    if value is None:
        return {}
    out: dict[str, str] = {}
    if isinstance(value, dict):
        items = value.items()
    elif isinstance(value, list):
        items = []
        for entry in value:
            key, sep, val = str(entry).partition("=")
            items.append((key, val if sep else env.get(key)))
    else:
        raise ComposeError(f"{what} must be a mapping or a list of KEY=VALUE")
    for key, val in items:
        if val is None:  # `KEY:` with no value passes the caller's value through
            if key in env:
                out[str(key)] = env[str(key)]
            continue
        out[str(key)] = interpolate(str(val) if not isinstance(val, bool) else str(val).lower(), env)
    return out


def service_spec(name: str, definition: Mapping, env: Mapping[str, str]) -> ServiceSpec:
    """Build the :class:`ServiceSpec` of one compose service, interpolating with ``env``."""
    if not isinstance(definition, Mapping):
        raise ComposeError(f"service {name!r}: definition must be a mapping")
    where = f"service {name!r}"
    command = _as_args(definition.get("command"), env, f"{where}: command") or ()
    entrypoint = _as_args(definition.get("entrypoint"), env, f"{where}: entrypoint")
    if not command and not entrypoint:
        raise ComposeError(f"{where}: has no command")
    restart = str(definition.get("restart", "no"))
    if restart.split(":")[0] not in RESTART_POLICIES:
        raise ComposeError(f"{where}: restart must be one of {RESTART_POLICIES}, not {restart!r}")
    profiles = definition.get("profiles") or []
    if not isinstance(profiles, list):
        raise ComposeError(f"{where}: profiles must be a list")
    replicas = (definition.get("deploy") or {}).get("replicas", 1)
    if not isinstance(replicas, int) or replicas < 0:
        raise ComposeError(f"{where}: deploy.replicas must be a non-negative integer")
    return ServiceSpec(
        name=name,
        command=command,
        environment=_as_environment(definition.get("environment"), env, f"{where}: environment"),
        entrypoint=entrypoint,
        profiles=tuple(str(p) for p in profiles),
        restart=restart.split(":")[0],
        replicas=replicas,
        stop_grace_s=parse_duration_s(definition.get("stop_grace_period"), 10.0),
    )


def select_services(compose: Mapping, profile: str, names: Sequence[str] = ()) -> list[str]:
    """The service names a stack runs: all of ``profile``'s, or the given subset of them.

    Services without profiles are always enabled, as in compose. Raises
    :class:`ComposeError` naming the unknown services and the ones available.
    """
    services = compose["services"]
    enabled = [n for n, d in services.items() if not (d or {}).get("profiles") or profile in d["profiles"]]
    if not names:
        if not enabled:
            raise ComposeError(f"no services have profile {profile!r}")
        return enabled
    unknown = [n for n in names if n not in enabled]
    if unknown:
        known = ", ".join(enabled) or "none"
        raise ComposeError(f"unknown service(s) for profile {profile!r}: {', '.join(unknown)} (available: {known})")
    return list(dict.fromkeys(names))


@dataclass(frozen=True)
class Stack:
    """What ``waggle up`` resolved: the services to run and the variables used."""

    profile: str
    robot: str | None
    services: list[ServiceSpec]
    variables: dict[str, str]


def default_compose_path() -> Path:
    """Find compose.yaml: ``$WAGGLE_COMPOSE``, ``./compose.yaml``, the source tree, or the install's share dir."""
    candidates = [os.environ.get("WAGGLE_COMPOSE"), "compose.yaml",
                  Path(__file__).resolve().parent.parent / "compose.yaml",
                  Path(sys.prefix) / "share" / "waggle" / "compose.yaml"]
    for candidate in candidates:
        if candidate and Path(candidate).is_file():
            return Path(candidate)
    raise ComposeError("no compose.yaml found (give --compose FILE or set WAGGLE_COMPOSE)")


def load_stack(compose_path: str | os.PathLike[str] | None = None, robot: str | None = None,
               names: Sequence[str] = (), profile: str | None = None, env_file: str | os.PathLike[str] | None = None,
               environ: Mapping[str, str] | None = None, scale: Mapping[str, int] | None = None) -> Stack:
    """Resolve a robot's stack from compose.yaml, as ``docker compose`` would.

    Parameters
    ----------
    compose_path : path, optional
        The compose file (default: :func:`default_compose_path`).
    robot : str, optional
        Robot id: sets ``WAGGLE_ROBOT``; its env file is ``deploy/<robot>.env``
        next to the compose file, when there is one.
    names : sequence of str
        Services to run (default: all of the profile's).
    profile : str, optional
        Compose profile (default: the env's ``COMPOSE_PROFILES``, else ``robot``).
    env_file : path, optional
        Env file to read instead of ``deploy/<robot>.env``.
    environ : mapping, optional
        The caller's environment (default ``os.environ``); it overrides the env file.
    scale : mapping of str to int, optional
        Replica counts per service, like ``--scale detect=2``.

    Returns
    -------
    Stack
    """
    compose_path = Path(compose_path) if compose_path else default_compose_path()
    compose = load_compose(compose_path)
    environ = dict(os.environ if environ is None else environ)
    if env_file is None and robot:
        candidate = compose_path.parent / "deploy" / f"{robot}.env"
        env_file = candidate if candidate.is_file() else None
    variables = read_env_file(env_file) if env_file else {}
    variables.update(environ)
    if robot:
        from shared.keys import validate_robot_id

        try:
            validate_robot_id(robot)
        except ValueError as exc:
            raise ComposeError(str(exc)) from exc
        variables["WAGGLE_ROBOT"] = robot
    profile = profile or (variables.get("COMPOSE_PROFILES") or "").split(",")[0].strip() or robot
    if not profile:
        raise ComposeError("give --robot ID or --profile NAME")
    selected = select_services(compose, profile, names)
    source = StackSource(str(compose_path.resolve()), str(Path(env_file).resolve()) if env_file else None,
                         profile, robot, dict(variables))
    specs = []
    for name in selected:
        spec = service_spec(name, compose["services"][name], variables)
        replicas = int(scale[name]) if scale and name in scale else spec.replicas
        specs.append(ServiceSpec(**{**spec.__dict__, "replicas": replicas, "source": source}))
    for name in (scale or {}):
        if name not in selected:
            raise ComposeError(f"--scale {name}: not one of the services to run ({', '.join(selected)})")
    return Stack(profile=profile, robot=robot, services=specs, variables=variables)


# --------------------------------------------------------------------------
# Supervision
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class BackoffPolicy:
    """Exponential restart backoff.

    The n-th consecutive restart (n = 1, 2, ...) waits
    ``min(initial_s * factor**(n-1), max_s)``; a process that ran for at
    least ``reset_after_s`` counts as healthy and resets n to 1.
    """

    initial_s: float = 0.5  # [s]
    factor: float = 2.0
    max_s: float = 30.0  # [s]
    reset_after_s: float = 10.0  # [s]

    def __post_init__(self) -> None:
        if not (self.initial_s > 0 and self.factor >= 1 and self.max_s >= self.initial_s and self.reset_after_s >= 0):
            raise ValueError(f"bad backoff policy {self}")

    def delay_s(self, attempt: int) -> float:
        """Wait before the ``attempt``-th consecutive restart (1-based) [s].

        >>> [BackoffPolicy(0.5, 2.0, 3.0).delay_s(n) for n in (1, 2, 3, 4, 5)]
        [0.5, 1.0, 2.0, 3.0, 3.0]
        """
        if attempt < 1:
            raise ValueError("attempt is 1-based")
        return min(self.initial_s * self.factor ** (attempt - 1), self.max_s)


def should_restart(policy: str, returncode: int) -> bool:
    """Whether compose's restart ``policy`` restarts a process that exited with ``returncode``.

    >>> should_restart("on-failure", 0), should_restart("on-failure", 1), should_restart("unless-stopped", 0)
    (False, True, True)
    """
    if policy in ("always", "unless-stopped"):
        return True
    if policy == "on-failure":
        return returncode != 0
    return False


@dataclass
class RestartEvent:
    """One restart decision, kept for inspection (``Supervisor.events``)."""

    worker: str
    returncode: int
    ran_s: float  # [s] how long the process had run
    attempt: int  # consecutive restarts so far, 1-based
    delay_s: float  # [s] wait before starting again


class _Worker:
    """One replica of one service: its process, backoff state and output pump."""

    def __init__(self, spec: ServiceSpec, index: int) -> None:
        self.spec = spec
        self.index = index
        self.name = f"{spec.name}-{index}"
        self.proc: subprocess.Popen | None = None
        self.started_at = 0.0
        self.restart_at: float | None = None
        self.attempt = 0
        self.restarts = 0
        self.done = False
        self.returncode: int | None = None
        self.pump: threading.Thread | None = None
        self.log_file: IO[bytes] | None = None


class Supervisor:
    """Run services as child processes and keep them running.

    Parameters
    ----------
    services : iterable of ServiceSpec
        What to run; each replica becomes one process.
    backoff : BackoffPolicy
        Restart delays.
    log_dir : path, optional
        Write each process's output to ``<log_dir>/<service>-<n>.log``
        (appended across restarts) instead of prefixing it onto ``stream``.
    stream : binary file, optional
        Where prefixed child output goes (default ``sys.stdout.buffer``).
    python : str, optional
        Interpreter for ``waggle`` commands (default ``sys.executable``).
    env : mapping, optional
        Base environment of the children (default ``os.environ``); each
        service's compose ``environment`` is laid over it.
    """

    def __init__(self, services: Iterable[ServiceSpec], backoff: BackoffPolicy | None = None,
                 log_dir: str | os.PathLike[str] | None = None, stream: IO[bytes] | None = None,
                 python: str | None = None, env: Mapping[str, str] | None = None) -> None:
        self.backoff = backoff or BackoffPolicy()
        self.log_dir = Path(log_dir) if log_dir else None
        self.stream = stream
        self.python = python
        self.base_env = dict(os.environ if env is None else env)
        self.workers = [_Worker(spec, i + 1) for spec in services for i in range(spec.replicas)]
        self.events: list[RestartEvent] = []
        self._stopping = threading.Event()
        self._wake = threading.Event()
        self._out_lock = threading.Lock()
        self._started = False

    # -- processes ---------------------------------------------------------
    def _spawn(self, worker: _Worker) -> None:
        env = {**self.base_env, **worker.spec.environment}
        if worker.spec.replicas > 1 and env.get("WAGGLE_WORKER"):
            # One worker id for several replicas would make them one service to zenoh.
            env["WAGGLE_WORKER"] = f"{env['WAGGLE_WORKER']}-{worker.index}"
        argv = worker.spec.argv(self.python)
        if self.log_dir is not None:
            self.log_dir.mkdir(parents=True, exist_ok=True)
            if worker.log_file is None:
                worker.log_file = open(self.log_dir / f"{worker.name}.log", "ab")  # noqa: SIM115 - closed in stop()
            out = worker.log_file
        else:
            out = subprocess.PIPE
        worker.started_at = time.monotonic()
        worker.restart_at = None
        try:
            # A session of its own: a terminal's Ctrl-C reaches only the supervisor,
            # which forwards it, so shutdown happens in one place and in order.
            worker.proc = subprocess.Popen(argv, env=env, stdin=subprocess.DEVNULL, stdout=out,
                                           stderr=subprocess.STDOUT, start_new_session=True)
        except OSError as exc:  # e.g. the program does not exist: a failed start, retried with backoff
            log.error("cannot start %s: %s: %s", worker.name, shlex.join(argv), exc)
            self._exited(worker, 127, worker.started_at)
            return
        log.info("started %s (pid %d): %s", worker.name, worker.proc.pid, shlex.join(argv))
        if out is subprocess.PIPE:
            worker.pump = threading.Thread(target=self._pump, args=(worker.name, worker.proc.stdout),
                                           name=f"pump-{worker.name}", daemon=True)
            worker.pump.start()

    def _pump(self, name: str, pipe: IO[bytes]) -> None:
        stream = self.stream or sys.stdout.buffer
        prefix = f"{name} | ".encode()
        for line in iter(pipe.readline, b""):
            with self._out_lock:
                stream.write(prefix + line)
                stream.flush()
        pipe.close()

    def start(self) -> None:
        """Start every worker."""
        self._started = True
        for worker in self.workers:
            self._spawn(worker)

    def step(self, now: float | None = None) -> None:
        """Reap exited workers, schedule restarts and start those that are due."""
        now = time.monotonic() if now is None else now
        for worker in self.workers:
            if worker.done:
                continue
            if worker.proc is not None:
                code = worker.proc.poll()
                if code is None:
                    continue
                self._exited(worker, code, now)
            elif worker.restart_at is not None and now >= worker.restart_at and not self._stopping.is_set():
                worker.restarts += 1
                log.warning("restarting %s (restart #%d)", worker.name, worker.restarts)
                self._spawn(worker)

    def _exited(self, worker: _Worker, code: int, now: float) -> None:
        """Record that ``worker`` ended with ``code``; schedule its restart if its policy says so."""
        worker.returncode = code
        ran_s = now - worker.started_at
        worker.proc = None
        if self._stopping.is_set():
            worker.done = True
            return
        if not should_restart(worker.spec.restart, code):
            log.info("%s exited with code %d after %.1f s; restart policy %r: not restarting",
                     worker.name, code, ran_s, worker.spec.restart)
            worker.done = True
            return
        worker.attempt = 1 if ran_s >= self.backoff.reset_after_s else worker.attempt + 1
        delay = self.backoff.delay_s(worker.attempt)
        worker.restart_at = now + delay
        self.events.append(RestartEvent(worker.name, code, ran_s, worker.attempt, delay))
        log.warning("%s exited with code %d after %.1f s; restarting in %.1f s (restart %d in a row)",
                    worker.name, code, ran_s, delay, worker.attempt)

    @property
    def finished(self) -> bool:
        """True when no worker runs or waits to be restarted."""
        return all(w.done for w in self.workers)

    def _signal_all(self, signum: int) -> None:
        for worker in self.workers:
            proc = worker.proc
            if proc is not None and proc.poll() is None:
                try:
                    proc.send_signal(signum)
                except ProcessLookupError:
                    pass

    def request_stop(self, signum: int = signal.SIGTERM) -> None:
        """Ask for shutdown (safe from a signal handler): forward ``signum`` to every child.

        A second request (a second Ctrl-C) kills the children at once.
        """
        first = not self._stopping.is_set()
        self._stopping.set()
        self._signal_all(signum if first else signal.SIGKILL)
        self._wake.set()

    def stop(self, signum: int = signal.SIGTERM, grace_s: float | None = None) -> None:
        """Signal all children (unless a stop was already requested), wait up to their grace period, then kill the rest."""
        if not self._stopping.is_set():
            self.request_stop(signum)
        grace = max((w.spec.stop_grace_s for w in self.workers), default=10.0) if grace_s is None else grace_s
        deadline = time.monotonic() + grace
        for worker in self.workers:
            proc = worker.proc
            if proc is None:
                continue
            try:
                proc.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                log.warning("%s did not stop within %.0f s; killing it", worker.name, grace)
                proc.kill()
                proc.wait()
            worker.returncode = proc.returncode
        for worker in self.workers:
            worker.proc = None
            worker.done = True
            if worker.pump is not None:
                worker.pump.join(timeout=2.0)
            if worker.log_file is not None:
                worker.log_file.close()
                worker.log_file = None

    def run(self, poll_s: float = 0.1) -> int:
        """Supervise until :meth:`request_stop` (e.g. from a signal) or until nothing is left to run.

        Returns 0 after a requested stop or when every process ended with 0,
        else 1.
        """
        try:
            if not self._started:
                self.start()
            while not self._stopping.is_set():
                self.step()
                if self.finished:
                    break
                self._wake.wait(poll_s)
                self._wake.clear()
        finally:
            requested = self._stopping.is_set()
            self.stop()
        if requested:
            return 0
        return 0 if all((w.returncode or 0) == 0 for w in self.workers) else 1

    def __enter__(self) -> Supervisor:
        self.start()
        return self

    def __exit__(self, *_exc) -> None:
        self.stop()


# --------------------------------------------------------------------------
# The same stacks as docker compose projects
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class ComposeProject:
    """One compose project (one robot's stack, or the world): ``docker compose -p NAME --env-file FILE``.

    ``environ`` overrides the env file (it is the shell environment of the
    ``docker compose`` call); ``scale`` is ``--scale SERVICE=N``;
    ``services`` restricts ``up`` to those services (default: the profile's).
    """

    name: str
    env_file: str | None
    environ: dict[str, str] = field(default_factory=dict)
    scale: dict[str, int] = field(default_factory=dict)
    services: tuple[str, ...] = ()


class ComposeLauncher:
    """Run projects with ``docker compose`` instead of local processes (the interface of :class:`Supervisor`).

    Docker does the restarting (``restart: unless-stopped``), so :meth:`step`
    has nothing to do; :meth:`stop` takes every project down, always.

    Parameters
    ----------
    projects : sequence of ComposeProject
        Started in order, taken down in reverse order.
    compose_path : path, optional
        The compose file (default: :func:`default_compose_path`); env files
        are relative to its folder.
    overrides : sequence of paths
        Further compose files laid over it (``-f``), e.g. for tests.
    docker : str
        The docker CLI.
    timeout_s : float
        Limit for each ``docker compose`` call [s].
    log_dir : path, optional
        On :meth:`stop`, write each project's container logs to ``<log_dir>/<project>.log``.
    """

    def __init__(self, projects: Sequence[ComposeProject], compose_path: str | os.PathLike[str] | None = None,
                 overrides: Sequence[str | os.PathLike[str]] = (), docker: str = "docker",
                 timeout_s: float = 180.0, log_dir: str | os.PathLike[str] | None = None) -> None:
        self.projects = list(projects)
        self.compose_path = Path(compose_path) if compose_path else default_compose_path()
        self.overrides = [Path(p) for p in overrides]
        self.log_dir = Path(log_dir) if log_dir else None
        self.docker = docker
        self.timeout_s = timeout_s
        self._started: list[ComposeProject] = []

    @classmethod
    def from_specs(cls, specs: Iterable[ServiceSpec], prefix: str = "waggle",
                   data_dir: str | os.PathLike[str] | None = None, **kwargs) -> ComposeLauncher:
        """The compose projects that run the same services as ``Supervisor(specs)`` would.

        Specs from one :func:`load_stack` call (same env file, profile and
        robot) become one project ``<prefix>-<robot or profile>``, started with
        the same interpolation variables, restricted to those services, with
        their replica counts. ``data_dir`` becomes ``WAGGLE_DATA_DIR``: compose
        mounts it at the same path in every container, so host paths in the
        variables (a scenario file, say) resolve inside the containers too.
        """
        groups: dict[tuple, tuple[StackSource, list[ServiceSpec]]] = {}
        for spec in specs:
            if spec.source is None:
                raise ComposeError(f"service {spec.name!r} was not loaded from a compose file (no source)")
            src = spec.source
            key = (src.compose_file, src.env_file, src.profile, src.robot)
            groups.setdefault(key, (src, []))[1].append(spec)
        compose_files = {src.compose_file for src, _ in groups.values()}
        if len(compose_files) > 1:
            raise ComposeError(f"specs come from several compose files: {sorted(compose_files)}")
        projects = []
        for src, members in groups.values():
            environ = {**src.variables, "COMPOSE_PROFILES": src.profile}
            if data_dir is not None:
                environ["WAGGLE_DATA_DIR"] = str(Path(data_dir).resolve())
            projects.append(ComposeProject(
                name=f"{prefix}-{src.robot or src.profile}", env_file=src.env_file, environ=environ,
                scale={m.name: m.replicas for m in members if m.replicas != 1},
                services=tuple(m.name for m in members)))
        kwargs.setdefault("compose_path", next(iter(compose_files)) if compose_files else None)
        return cls(projects, **kwargs)

    def command(self, project: ComposeProject, *args: str) -> list[str]:
        """The ``docker compose`` command line for ``project``."""
        head = [self.docker, "compose", "-p", project.name]
        if project.env_file:
            env_file = Path(project.env_file)
            if not env_file.is_absolute():
                env_file = self.compose_path.parent / env_file
            head += ["--env-file", str(env_file)]
        files = [arg for path in [self.compose_path, *self.overrides] for arg in ("-f", str(path))]
        return [*head, *files, *args]

    def run(self, project: ComposeProject, *args: str, check: bool = True) -> subprocess.CompletedProcess:
        """Run ``docker compose ... ARGS`` for ``project``; raise RuntimeError with its output if it fails."""
        cmd = self.command(project, *args)
        proc = subprocess.run(cmd, env={**os.environ, **project.environ}, capture_output=True, text=True,
                              timeout=self.timeout_s, cwd=self.compose_path.parent)
        if check and proc.returncode != 0:
            raise RuntimeError(f"{shlex.join(cmd)} exited {proc.returncode}: {(proc.stderr or proc.stdout).strip()[-2000:]}")
        return proc

    def start(self) -> None:
        """``docker compose up -d`` every project, in order."""
        for project in self.projects:
            scale = [arg for name, n in project.scale.items() for arg in ("--scale", f"{name}={n}")]
            log.info("docker compose up: project %s (%s)", project.name, project.env_file)
            self._started.append(project)
            self.run(project, "up", "-d", *scale, *project.services)

    def step(self, now: float | None = None) -> None:
        """Nothing to do: the engine restarts containers (restart: unless-stopped)."""

    def logs(self, project: ComposeProject, tail: int = 50) -> str:
        """The last ``tail`` log lines of each of the project's containers."""
        return self.run(project, "logs", "--no-color", "--tail", str(tail), check=False).stdout

    def stop(self, grace_s: float = 5.0) -> None:
        """``docker compose down`` every started project, last first (errors are logged, not raised)."""
        while self._started:
            project = self._started.pop()
            if self.log_dir is not None:
                try:
                    self.log_dir.mkdir(parents=True, exist_ok=True)
                    (self.log_dir / f"{project.name}.log").write_text(self.logs(project, tail=10000))
                except (OSError, subprocess.TimeoutExpired) as exc:
                    log.warning("could not save the logs of project %s: %s", project.name, exc)
            try:
                self.run(project, "down", "-t", str(int(grace_s)), "--remove-orphans")
            except (RuntimeError, subprocess.TimeoutExpired) as exc:
                log.error("could not take down project %s: %s", project.name, exc)

    def __enter__(self) -> ComposeLauncher:
        self.start()
        return self

    def __exit__(self, *_exc) -> None:
        self.stop()


# --------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------


def _parse_scale(items: Sequence[str]) -> dict[str, int]:
    scale: dict[str, int] = {}
    for item in items:
        name, sep, count = item.partition("=")
        if not sep or not name or not count.isdigit():
            raise ComposeError(f"--scale expects SERVICE=N, got {item!r}")
        scale[name] = int(count)
    return scale


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="waggle up",
        description="Run a robot's services (as defined in compose.yaml) as supervised local processes.")
    parser.add_argument("services", nargs="*", metavar="SERVICE", help="services to run (default: all of the robot's)")
    parser.add_argument("--robot", help="robot id; reads deploy/<robot>.env next to the compose file if present")
    parser.add_argument("--profile", help="compose profile (default: COMPOSE_PROFILES of the env file, else the robot id)")
    parser.add_argument("--compose", metavar="FILE", help="compose file (default: $WAGGLE_COMPOSE or ./compose.yaml)")
    parser.add_argument("--env-file", metavar="FILE", help="env file (default: deploy/<robot>.env)")
    parser.add_argument("--scale", action="append", default=[], metavar="SERVICE=N", help="replicas of a service")
    parser.add_argument("--log-dir", metavar="DIR", help="write each process's output to DIR/<service>-<n>.log")
    parser.add_argument("--backoff-initial", type=float, default=0.5, metavar="S", help="first restart delay [s]")
    parser.add_argument("--backoff-max", type=float, default=30.0, metavar="S", help="longest restart delay [s]")
    parser.add_argument("--dry-run", action="store_true", help="print the commands and environment, run nothing")
    parser.add_argument("--log-level", default=os.environ.get("WAGGLE_LOG_LEVEL", "INFO"), help="logging level")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=getattr(logging, str(args.log_level).upper(), logging.INFO),
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    if not args.robot and not args.profile:
        print("waggle up: give --robot ID (or --profile NAME)", file=sys.stderr)
        return 2
    try:
        stack = load_stack(args.compose, robot=args.robot, names=args.services, profile=args.profile,
                           env_file=args.env_file, scale=_parse_scale(args.scale))
        backoff = BackoffPolicy(initial_s=args.backoff_initial, max_s=max(args.backoff_max, args.backoff_initial))
    except (ComposeError, ValueError) as exc:
        print(f"waggle up: {exc}", file=sys.stderr)
        return 2
    if args.dry_run:
        for spec in stack.services:
            env = " ".join(f"{k}={shlex.quote(v)}" for k, v in sorted(spec.environment.items()))
            print(f"{spec.name} x{spec.replicas} (restart {spec.restart}): {env} {shlex.join(spec.argv())}")
        return 0
    supervisor = Supervisor(stack.services, backoff=backoff, log_dir=args.log_dir)
    print(f"waggle up: profile {stack.profile}, robot {stack.robot or '-'}: "
          + ", ".join(f"{s.name}x{s.replicas}" for s in stack.services) + " (Ctrl-C stops)", file=sys.stderr)

    def on_signal(signum, _frame) -> None:
        log.info("signal %s: stopping all services", signal.Signals(signum).name)
        supervisor.request_stop(signum)

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        return supervisor.run()
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
