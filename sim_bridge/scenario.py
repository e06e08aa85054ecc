"""Scenario files: what world to build, who is in it, and what the humans do.

A scenario is a YAML (or JSON) mapping. Every field except ``robots`` has a
default. Angles in scenario files are in **degrees**; positions in metres,
map frame. Relative paths are relative to the scenario file.

.. code-block:: yaml

    name: testbed                 # free text
    seed: 7                       # int: noise, odometry errors, textures (overridable with --seed)
    map: builtin:testbed          # builtin:testbed | path to a ROS map_server YAML | team:maps/depot.yaml
                                  #   ("team:" = the team folder: $WAGGLE_TEAM_SHARED, else <repo>/../shared)
    wall_height_m: 2.0            # map walls' height (maps only)
    unknown_is_occupied: true     # maps only: unknown cells are walls too (default true)
    physics_hz: 200               # fixed physics rate
    stations:                     # extra named poses [x, y, yaw_deg] (the testbed has its own)
      dock: [2.0, 3.0, 0]
    odometry:                     # defaults for every robot's odometry error model (see OdometryParams)
      scale_error: 0.015          #   fractional distance scale error (null: drawn per robot, 1-2 %)
      heading_drift_deg_per_m: 1.0
    render:                       # RenderParams fields, e.g. jitter: 0.3, depth_noise: false
      jitter: 0.0
    landmark_noise:               # LandmarkNoise fields
      pixel_std: 2.0
    robots:                       # one or more
      - name: package             #   robot id (shared.keys rules: ^[a-z][a-z0-9_-]{0,31}$), unique
        kind: package             #   package | messenger
        pose: [2.0, 3.0, 0]       #   x, y, yaw_deg  (or a station name)
        camera: {rate_hz: 30}     #   CameraSpec fields (optional)
        odometry: {}              #   per-robot OdometryParams fields (optional)
    humans:
      - name: alice               #   unique among humans and robots
        pose: [9.0, 2.0, 90]      #   x, y, heading_deg at t = 0 (or a station name)
        body: neutral             #   body pose at t = 0 (a name of sim_bridge.humans.POSES or joint angles)
        height_m: 1.75
        shirt: [200, 40, 40]      #   RGB
        trousers: [40, 40, 60]
        script:                   #   timed keyframes, sorted by t [s]; each sets any of body / x, y / heading.
                                  #   x, y and heading move linearly from the previous keyframe's t (or 0)
                                  #   to this t; body switches at t (blended over 0.5 s)
          - {t: 3.0, body: point_left}
          - {t: 6.0, x: 9.5, y: 2.5}        # walks there, arriving at t = 6
          - {t: 8.0, heading: 180, body: {right_upper: [165, 90], right_fore: [170, 90]}}
    packages:
      - {name: p1, x: 14.45, y: 2.2, z: 0.6, size: 0.3}
    mission: {}                   # free-form, not read by the simulator (``waggle demo`` reads it)

A bad file raises :class:`ScenarioError` whose message names the file and the
field (e.g. ``robots[1].kind``), so ``waggle sim`` can fail at start-up with one
clear line.

Examples
--------
>>> sc = parse_scenario({"robots": [{"name": "package", "kind": "package", "pose": [1, 2, 90]}]})
>>> sc.robots[0].pose
(1.0, 2.0, 1.5707963267948966)
>>> parse_scenario({"robots": [{"name": "p", "kind": "forklift", "pose": [0, 0, 0]}]})
Traceback (most recent call last):
...
sim_bridge.scenario.ScenarioError: <scenario>: field 'robots[0].kind': must be one of messenger, package, not 'forklift'
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from shared import keys
from sim_bridge.humans import PoseAngles, pose_angles

ROBOT_KIND_NAMES = ("messenger", "package")
BUILTIN_TESTBED = "builtin:testbed"


class ScenarioError(ValueError):
    """A scenario that cannot be used; the message names the file and the field."""


@dataclass
class RobotEntry:
    name: str
    kind: str
    pose: tuple[float, float, float]  # x [m], y [m], yaw [rad]
    camera: dict[str, Any] = field(default_factory=dict)
    odometry: dict[str, Any] = field(default_factory=dict)


@dataclass
class Keyframe:
    t: float  # [s]
    body: PoseAngles | None = None
    body_name: str = ""
    x: float | None = None  # [m]
    y: float | None = None
    heading: float | None = None  # [rad]


@dataclass
class HumanEntry:
    name: str
    pose: tuple[float, float, float]  # x [m], y [m], heading [rad]
    body: PoseAngles
    body_name: str = "neutral"
    height_m: float = 1.75
    shirt: tuple[int, int, int] = (60, 90, 160)
    trousers: tuple[int, int, int] = (50, 50, 70)
    script: list[Keyframe] = field(default_factory=list)


@dataclass
class PackageEntry:
    name: str
    x: float
    y: float
    z: float = 0.0
    size: float = 0.3


@dataclass
class Scenario:
    robots: list[RobotEntry]
    humans: list[HumanEntry] = field(default_factory=list)
    packages: list[PackageEntry] = field(default_factory=list)
    name: str = "scenario"
    seed: int = 0
    map: str = BUILTIN_TESTBED  # builtin:testbed or an absolute path to a map YAML
    wall_height_m: float = 2.0
    unknown_is_occupied: bool = True
    physics_hz: float = 200.0
    stations: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    odometry: dict[str, Any] = field(default_factory=dict)
    render: dict[str, Any] = field(default_factory=dict)
    landmark_noise: dict[str, Any] = field(default_factory=dict)
    mission: dict[str, Any] = field(default_factory=dict)  # for waggle demo; the simulator ignores it
    source: str = "<scenario>"


class _Ctx:
    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, where: str, text: str) -> ScenarioError:
        return ScenarioError(f"{self.source}: field '{where}': {text}")

    def number(self, value: Any, where: str, lo: float | None = None, hi: float | None = None) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(where, f"must be a number, not {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise self.fail(where, "must be finite")
        if lo is not None and value < lo or hi is not None and value > hi:
            raise self.fail(where, f"must lie in [{lo}, {hi}], not {value}")
        return value

    def mapping(self, value: Any, where: str) -> dict:
        if not isinstance(value, dict):
            raise self.fail(where, f"must be a mapping, not {type(value).__name__}")
        return value

    def listing(self, value: Any, where: str) -> list:
        if not isinstance(value, list):
            raise self.fail(where, f"must be a list, not {type(value).__name__}")
        return value

    def only(self, data: dict, allowed: set[str], where: str) -> None:
        unknown = sorted(set(data) - allowed)
        if unknown:
            prefix = f"{where}." if where else ""
            raise self.fail(f"{prefix}{unknown[0]}", f"unknown field (allowed: {', '.join(sorted(allowed))})")

    def colour(self, value: Any, where: str) -> tuple[int, int, int]:
        items = self.listing(value, where)
        if len(items) != 3:
            raise self.fail(where, "must be [r, g, b]")
        return tuple(int(self.number(v, f"{where}[{i}]", 0, 255)) for i, v in enumerate(items))  # type: ignore[return-value]

    def pose(self, value: Any, where: str,
             stations: dict[str, tuple[float, float, float]]) -> tuple[float, float, float]:
        if isinstance(value, str):
            if value not in stations:
                raise self.fail(where, f"unknown station {value!r} (known: {', '.join(sorted(stations)) or 'none'})")
            return stations[value]
        items = self.listing(value, where)
        if len(items) != 3:
            raise self.fail(where, "must be [x, y, yaw_deg] or a station name")
        x = self.number(items[0], f"{where}[0]", -1e4, 1e4)
        y = self.number(items[1], f"{where}[1]", -1e4, 1e4)
        yaw = self.number(items[2], f"{where}[2]", -3600, 3600)
        return (x, y, math.radians(yaw))

    def body(self, value: Any, where: str) -> tuple[PoseAngles, str]:
        try:
            angles = pose_angles(value)
        except (ValueError, TypeError) as exc:
            raise self.fail(where, str(exc)) from None
        return angles, value if isinstance(value, str) else "custom"

    def params(self, value: Any, where: str, cls) -> dict[str, Any]:
        """A mapping of a dataclass's fields (checked by name; values by the dataclass)."""
        data = self.mapping(value, where)
        names = {f.name for f in dataclasses.fields(cls)}
        self.only(data, names, where)
        try:
            cls(**data)
        except (TypeError, ValueError) as exc:
            raise self.fail(where, str(exc)) from None
        return dict(data)


_TOP = {"name", "seed", "map", "wall_height_m", "unknown_is_occupied", "physics_hz", "stations", "odometry", "render",
        "landmark_noise", "robots", "humans", "packages", "mission"}


def parse_scenario(data: Any, source: str = "<scenario>", base_dir: str | os.PathLike | None = None,
                   builtin_stations: dict[str, tuple[float, float, float]] | None = None) -> Scenario:
    """Validate a scenario mapping; raise :class:`ScenarioError` naming the bad field."""
    from sim_bridge.render import LandmarkNoise, RenderParams
    from sim_bridge.static import TESTBED_STATIONS
    from sim_bridge.world import CameraSpec, OdometryParams

    ctx = _Ctx(source)
    if not isinstance(data, dict):
        raise ScenarioError(f"{source}: a scenario must be a mapping of fields")
    ctx.only(data, _TOP, "")
    sc_name = str(data.get("name", Path(source).stem if source != "<scenario>" else "scenario"))
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ctx.fail("seed", f"must be a non-negative integer, not {seed!r}")
    map_ref = data.get("map", BUILTIN_TESTBED)
    if not isinstance(map_ref, str) or not map_ref:
        raise ctx.fail("map", f"must be '{BUILTIN_TESTBED}' or a path to a map YAML")
    if map_ref != BUILTIN_TESTBED:
        if map_ref.startswith("builtin:"):
            raise ctx.fail("map", f"unknown builtin {map_ref!r} (known: {BUILTIN_TESTBED})")
        if map_ref.startswith("team:"):
            team = team_shared_dir()
            if team is None:
                raise ctx.fail("map", f"{map_ref!r} needs the team folder: set WAGGLE_TEAM_SHARED "
                                      "or put it at <repo>/../shared")
            path = team / map_ref[len("team:"):]
        else:
            path = Path(os.path.expandvars(map_ref))
        if not path.is_absolute():
            path = Path(base_dir or ".") / path
        if not path.is_file():
            raise ctx.fail("map", f"map file {str(path)!r} not found")
        map_ref = str(path.resolve())
    wall_h = ctx.number(data.get("wall_height_m", 2.0), "wall_height_m", 0.1, 20.0)
    physics_hz = ctx.number(data.get("physics_hz", 200.0), "physics_hz", 20.0, 2000.0)
    unknown_occ = data.get("unknown_is_occupied", True)
    if not isinstance(unknown_occ, bool):
        raise ctx.fail("unknown_is_occupied", f"must be true or false, not {unknown_occ!r}")

    stations = dict(builtin_stations if builtin_stations is not None
                    else (TESTBED_STATIONS if map_ref == BUILTIN_TESTBED else {}))
    for key, val in ctx.mapping(data.get("stations", {}), "stations").items():
        stations[str(key)] = ctx.pose(val, f"stations.{key}", {})

    odom = ctx.params(data.get("odometry", {}), "odometry", OdometryParams)
    render = ctx.params(data.get("render", {}), "render", RenderParams)
    lmk = ctx.params(data.get("landmark_noise", {}), "landmark_noise", LandmarkNoise)

    names: set[str] = set()

    def unique(name: Any, where: str) -> str:
        if not isinstance(name, str):
            raise ctx.fail(where, f"must be a string, not {name!r}")
        try:
            keys.validate_robot_id(name)
        except ValueError as exc:
            raise ctx.fail(where, str(exc)) from None
        if name in names:
            raise ctx.fail(where, f"duplicate name {name!r}")
        names.add(name)
        return name

    robots = []
    raw_robots = ctx.listing(data.get("robots"), "robots") if "robots" in data else None
    if not raw_robots:
        raise ctx.fail("robots", "at least one robot is required")
    for i, r in enumerate(raw_robots):
        w = f"robots[{i}]"
        r = ctx.mapping(r, w)
        ctx.only(r, {"name", "kind", "pose", "camera", "odometry"}, w)
        for req in ("name", "kind", "pose"):
            if req not in r:
                raise ctx.fail(f"{w}.{req}", "missing")
        name = unique(r["name"], f"{w}.name")
        kind = r["kind"]
        if kind not in ROBOT_KIND_NAMES:
            raise ctx.fail(f"{w}.kind", f"must be one of {', '.join(ROBOT_KIND_NAMES)}, not {kind!r}")
        robots.append(RobotEntry(name=name, kind=kind, pose=ctx.pose(r["pose"], f"{w}.pose", stations),
                                 camera=ctx.params(r.get("camera", {}), f"{w}.camera", CameraSpec),
                                 odometry=ctx.params(r.get("odometry", {}), f"{w}.odometry", OdometryParams)))

    humans = []
    for i, h in enumerate(ctx.listing(data.get("humans", []), "humans")):
        w = f"humans[{i}]"
        h = ctx.mapping(h, w)
        ctx.only(h, {"name", "pose", "body", "height_m", "shirt", "trousers", "script"}, w)
        for req in ("name", "pose"):
            if req not in h:
                raise ctx.fail(f"{w}.{req}", "missing")
        name = unique(h["name"], f"{w}.name")
        body, body_name = ctx.body(h.get("body", "neutral"), f"{w}.body")
        script = []
        last_t = -math.inf
        for j, k in enumerate(ctx.listing(h.get("script", []), f"{w}.script")):
            wk = f"{w}.script[{j}]"
            k = ctx.mapping(k, wk)
            ctx.only(k, {"t", "body", "x", "y", "heading"}, wk)
            if "t" not in k:
                raise ctx.fail(f"{wk}.t", "missing")
            t = ctx.number(k["t"], f"{wk}.t", 0.0, 1e7)
            if t < last_t:
                raise ctx.fail(f"{wk}.t", f"keyframes must be sorted by time ({t} < {last_t})")
            last_t = t
            if ("x" in k) != ("y" in k):
                raise ctx.fail(f"{wk}.{'y' if 'x' in k else 'x'}", "x and y go together")
            kb, kname = ctx.body(k["body"], f"{wk}.body") if "body" in k else (None, "")
            script.append(Keyframe(
                t=t, body=kb, body_name=kname,
                x=ctx.number(k["x"], f"{wk}.x", -1e4, 1e4) if "x" in k else None,
                y=ctx.number(k["y"], f"{wk}.y", -1e4, 1e4) if "y" in k else None,
                heading=(math.radians(ctx.number(k["heading"], f"{wk}.heading", -3600, 3600)) if "heading" in k
                         else None),
            ))
        humans.append(HumanEntry(
            name=name, pose=ctx.pose(h["pose"], f"{w}.pose", stations), body=body, body_name=body_name,
            height_m=ctx.number(h.get("height_m", 1.75), f"{w}.height_m", 1.0, 2.2),
            shirt=ctx.colour(h["shirt"], f"{w}.shirt") if "shirt" in h else (60, 90, 160),
            trousers=ctx.colour(h["trousers"], f"{w}.trousers") if "trousers" in h else (50, 50, 70),
            script=script,
        ))

    packages = []
    for i, pk in enumerate(ctx.listing(data.get("packages", []), "packages")):
        w = f"packages[{i}]"
        pk = ctx.mapping(pk, w)
        ctx.only(pk, {"name", "x", "y", "z", "size"}, w)
        for req in ("name", "x", "y"):
            if req not in pk:
                raise ctx.fail(f"{w}.{req}", "missing")
        packages.append(PackageEntry(name=str(pk["name"]), x=ctx.number(pk["x"], f"{w}.x", -1e4, 1e4),
                                     y=ctx.number(pk["y"], f"{w}.y", -1e4, 1e4),
                                     z=ctx.number(pk.get("z", 0.0), f"{w}.z", 0.0, 5.0),
                                     size=ctx.number(pk.get("size", 0.3), f"{w}.size", 0.05, 2.0)))

    mission = ctx.mapping(data.get("mission", {}), "mission")
    return Scenario(robots=robots, humans=humans, packages=packages, name=sc_name, seed=seed, map=map_ref,
                    mission=mission, wall_height_m=wall_h, unknown_is_occupied=unknown_occ, physics_hz=physics_hz,
                    stations=stations, odometry=odom, render=render, landmark_noise=lmk, source=source)


def team_shared_dir() -> Path | None:
    """The team folder (maps, paper): ``$WAGGLE_TEAM_SHARED``, else ``<repo>/../shared``; None if absent."""
    env = os.environ.get("WAGGLE_TEAM_SHARED")
    candidates = [Path(env)] if env else []
    candidates.append(Path(__file__).resolve().parents[2] / "shared")
    for c in candidates:
        if (c / "maps").is_dir():
            return c
    return None


def load_scenario(path: str | os.PathLike) -> Scenario:
    """Read and validate a scenario file (YAML or JSON)."""
    p = Path(path)
    if not p.is_file():
        raise ScenarioError(f"{p}: scenario file not found")
    try:
        text = p.read_text()
        data = json.loads(text) if p.suffix == ".json" else yaml.safe_load(text)
    except (yaml.YAMLError, json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{p}: not valid YAML/JSON ({exc.__class__.__name__})") from None
    return parse_scenario(data, source=str(p), base_dir=p.parent)


def example_path(name: str) -> Path:
    """Path of a scenario shipped in ``sim_bridge/scenarios`` (e.g. ``testbed``)."""
    return Path(__file__).with_name("scenarios") / f"{name}.yaml"
