"""Reading ``compose.yaml`` the way ``docker compose`` does (pure functions).

The file, its env files and ``${VAR}`` interpolation become
:class:`ServiceSpec` values; :func:`load_stack` resolves one robot's (or one
profile's) stack from them.
"""

from __future__ import annotations

import os
import re
import shlex
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

RESTART_POLICIES = ("no", "always", "unless-stopped", "on-failure")


class ComposeError(ValueError):
    """The compose file, an env file or the service selection is unusable."""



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
    shared.supervisor.compose_file.ComposeError: ROBOT: set WAGGLE_ROBOT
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
                  Path(__file__).resolve().parents[2] / "compose.yaml",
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
