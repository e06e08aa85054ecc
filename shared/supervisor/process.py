"""Supervision: run services as child processes and restart them with backoff, as compose's policies say.

Configuration errors are not restarted. In this project exit code 2
(:data:`CONFIG_ERROR_EXIT`) means a usage or configuration error: argparse's
usage errors exit 2, and so does every ``waggle`` command that rejects an
option, a config file, a map or a model ("one line naming the option, exit
2"). Running the same command line against the same files again cannot fix
that, so a service that exits 2 is fatal: :class:`Supervisor` does not restart
it, whatever its restart policy, and records :attr:`Supervisor.failure`;
:meth:`Supervisor.run` (``waggle up``) then stops every service and returns 2.

"At start" is therefore "exit code 2, at any time", not "within the first N
seconds": every place a waggle service returns 2 comes before its loop runs
(parsing its arguments, loading its config, map or model), so the two agree
on the real services, while a time window would make the verdict depend on
how loaded the machine is (a service that imports onnxruntime on two busy
cores can need seconds to reach its argument parser) and would add a knob.
Any other ending -- a crash (1, an uncaught exception), a signal, a program
that cannot be started (127) -- is restarted with backoff, as before.
"""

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

from shared.procs import cpu_seconds, stop_process
from shared.supervisor.compose_file import ServiceSpec

log = logging.getLogger("waggle.up")

#: The exit code of a usage or configuration error (argparse's too): fatal, never restarted.
CONFIG_ERROR_EXIT = 2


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
    """One replica of one service: its process, backoff state and output pumps."""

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
        self.pumps: list[threading.Thread] = []  # the current run's: stderr's, and stdout's unless it goes to a file
        self.log_file: IO[bytes] | None = None
        # The current run's last non-blank stderr line, in a list of one that each run gets afresh, so that
        # a pump left over from an earlier run (a grandchild holding its pipe) cannot overwrite it.
        self.last_error: list[bytes] = [b""]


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

    Attributes
    ----------
    failure : str or None
        Set when a service exited with :data:`CONFIG_ERROR_EXIT` (a usage or
        configuration error, see the module docstring): one line, the
        service's name and the last line it wrote to stderr, e.g.
        ``plan: waggle plan: error: argument --pose: expected one argument``. That service is not
        restarted; :meth:`run` stops the others and returns 2, and a caller
        that drives the supervisor itself (:meth:`check`) should do the same.
    events : list of RestartEvent
        Every restart decision so far.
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
        self.failure: str | None = None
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
        worker.last_error = [b""]
        worker.pumps = []
        try:
            # A session of its own: a terminal's Ctrl-C reaches only the supervisor,
            # which forwards it, so shutdown happens in one place and in order. stderr
            # always comes through a pump, which keeps its last line for `failure`.
            worker.proc = subprocess.Popen(argv, env=env, stdin=subprocess.DEVNULL, stdout=out,
                                           stderr=subprocess.PIPE, start_new_session=True)
        except OSError as exc:  # e.g. the program does not exist: a failed start, retried with backoff
            log.error("cannot start %s: %s: %s", worker.name, shlex.join(argv), exc)
            self._exited(worker, 127, worker.started_at)
            return
        log.info("started %s (pid %d): %s", worker.name, worker.proc.pid, shlex.join(argv))
        pipes = [("err", worker.proc.stderr, worker.last_error)]
        if out is subprocess.PIPE:
            pipes.append(("out", worker.proc.stdout, None))
        worker.pumps = [threading.Thread(target=self._pump, args=(worker, pipe, last_line), daemon=True,
                                         name=f"pump-{worker.name}-{what}")
                        for what, pipe, last_line in pipes]
        for pump in worker.pumps:
            pump.start()

    def _pump(self, worker: _Worker, pipe: IO[bytes], last_line: list[bytes] | None) -> None:
        """Copy one output pipe of ``worker``'s current run, line by line, to its log file or the prefixed stream.

        ``last_line`` (stderr's pump only) receives each non-blank line, so it ends up holding the last one.
        """
        log_file = worker.log_file
        stream = self.stream or sys.stdout.buffer
        prefix = f"{worker.name} | ".encode()
        try:
            for line in iter(pipe.readline, b""):
                if last_line is not None and line.strip():
                    last_line[0] = line
                with self._out_lock:
                    if log_file is not None:
                        log_file.write(line)
                        log_file.flush()
                    else:
                        stream.write(prefix + line)
                        stream.flush()
        except ValueError:  # stop() closed the log file while something still held this pipe open
            pass
        finally:
            pipe.close()

    def _last_error_line(self, worker: _Worker) -> str:
        """The last non-blank stderr line of ``worker``'s run that just ended, or ""."""
        for pump in worker.pumps:
            pump.join(timeout=1.0)  # the pipes end with the process: let the pumps read what is left
        return worker.last_error[0].decode("utf-8", errors="replace").strip()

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
        if code == CONFIG_ERROR_EXIT:
            worker.done = True
            line = self._last_error_line(worker) or "exited with code 2 and printed nothing on stderr"
            log.error("%s exited with code %d after %.1f s, a usage or configuration error (not restarted): %s",
                      worker.name, code, ran_s, line)
            if self.failure is None:  # the first one: the others may only be its consequences
                self.failure = f"{worker.spec.name}: {line}"
            self._wake.set()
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

    def check(self) -> str | None:
        """One :meth:`step`, then :attr:`failure`: None while nothing has hit a configuration error.

        For a runner that drives the supervisor itself instead of :meth:`run`
        (e.g. a demo that interleaves it with its own loop): call it
        periodically and, once it returns a line, stop (:meth:`stop`) and
        report that line -- the failed service will not come back.
        """
        self.step()
        return self.failure

    def cpu_seconds(self) -> dict[str, float]:
        """CPU time [s] each running process has used so far (``<service>-<n>``; Linux only, else empty): which
        service a slow machine spends itself on. A process restarted counts from its restart."""
        out = {}
        for worker in self.workers:
            proc = worker.proc
            used = cpu_seconds(proc.pid) if proc is not None and proc.poll() is None else None
            if used is not None:
                out[worker.name] = round(used, 2)
        return out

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
        """Signal all children (unless a stop was already requested), wait up to their grace period, kill the rest."""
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
            for pump in worker.pumps:
                pump.join(timeout=2.0)
            if worker.log_file is not None:
                worker.log_file.close()
                worker.log_file = None

    def run(self, poll_s: float = 0.1) -> int:
        """Supervise until :meth:`request_stop` (e.g. from a signal), a :attr:`failure` or nothing left to run.

        Returns 2 (:data:`CONFIG_ERROR_EXIT`) after a failure, else 0 after
        a requested stop or when every process ended with 0, else 1.
        """
        try:
            if not self._started:
                self.start()
            while not self._stopping.is_set():
                if self.check() is not None or self.finished:
                    break
                self._wake.wait(poll_s)
                self._wake.clear()
        finally:
            requested = self._stopping.is_set()
            self.stop()
        if self.failure is not None:
            return CONFIG_ERROR_EXIT
        if requested:
            return 0
        return 0 if all((w.returncode or 0) == 0 for w in self.workers) else 1

    def __enter__(self) -> Supervisor:
        self.start()
        return self

    def __exit__(self, *_exc) -> None:
        self.stop()
