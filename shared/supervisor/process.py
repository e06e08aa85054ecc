"""Supervision: run services as child processes and restart them with backoff, as compose's policies say."""

from __future__ import annotations

import logging
import os
import shlex
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import IO

from shared.procs import stop_process
from shared.supervisor.compose_file import ServiceSpec

log = logging.getLogger("waggle.up")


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
            worker.returncode = stop_process(proc, grace_s=deadline - time.monotonic(), signum=None,
                                             kill_wait_s=None, name=worker.name)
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
