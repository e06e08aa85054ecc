"""The same stacks as ``docker compose`` projects, behind the start/step/stop interface of :class:`Supervisor`."""

from __future__ import annotations

import logging
import os
import shlex
import subprocess
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from shared.supervisor.compose_file import ComposeError, ServiceSpec, StackSource, default_compose_path

log = logging.getLogger("waggle.up")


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
            output = (proc.stderr or proc.stdout).strip()[-2000:]
            raise RuntimeError(f"{shlex.join(cmd)} exited {proc.returncode}: {output}")
        return proc

    def start(self) -> None:
        """``docker compose up -d`` every project, in order."""
        for project in self.projects:
            scale = [arg for name, n in project.scale.items() for arg in ("--scale", f"{name}={n}")]
            log.info("docker compose up: project %s (%s)", project.name, project.env_file)
            self._started.append(project)
            self.run(project, "up", "-d", *scale, *project.services)

    #: Always None: the engine restarts containers itself (restart: unless-stopped) and reports no exit codes
    #: here; the same attribute as :attr:`shared.supervisor.Supervisor.failure`, so a caller can poll either.
    failure: str | None = None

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
