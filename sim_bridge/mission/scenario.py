"""The mission's part of a scenario: what the human does (the ``mission:`` section), the run's scenario file
and each robot's config file.

:mod:`sim_bridge.scenario` parses the rest of a scenario (map, robots, humans); the simulator ignores the
``mission:`` section, which only ``waggle demo`` reads.

Examples
--------
>>> m = load_mission({"mission": {"walk_to": "dock", "goal_tolerance_m": 0.4}}, {"dock": (1.0, -2.0, 0.0)})
>>> m.walk_to, m.goal_tolerance_m, m.human
((1.0, -2.0), 0.4, 'alice')
>>> load_mission({"mission": {"speed": 1}}, {})
Traceback (most recent call last):
...
ValueError: scenario field 'mission.speed': unknown (allowed: package, messenger, ...)
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import yaml

DEFAULT_SCENARIO = Path(__file__).parent.parent / "scenarios" / "mission.yaml"


@dataclass
class Mission:
    """What the human does, from the scenario's ``mission:`` section."""

    package: str = "package"
    messenger: str = "messenger"
    human: str = "alice"
    human_height_m: float = 1.75  # [m] hers, from the scenario's humans (not a mission field)
    point_body: str = "point_right"  # the pose that points at the destination
    destination: tuple[float, float] = (7.5, 4.4)  # [m] where she points (the intended goal)
    walk_to: tuple[float, float] = (5.0, 1.8)  # [m] where she walks while the package robot follows her
    goal_tolerance_m: float = 0.5  # [m] decoded goal error accepted
    follow_messenger_m: float = 2.5  # [m] the package robot's set distance (its default)
    follow_human_m: float = 4.5  # [m] (the package robot's default)
    follow_tolerance_m: float = 0.4  # [m]
    gesture_code: dict = field(default_factory=dict)  # the robots' shared gesture_code config section
    stop_body: str = "stop_crossed"  # arms crossed: in view of the package robot's down-tilted camera, face and all
    # besides stop, what the package robot takes from a human
    package_human_commands: list = field(default_factory=list)
    # the human's commands to the messenger, in the order she gives them (each once); the stop comes last
    order: list = field(default_factory=lambda: list(MISSION_COMMANDS))
    # "decode": end the mission once the first triangle is decoded (``waggle eval --approach`` measures that)
    stop_after: str = ""
    # False: she does not point; the go_to comes to the messenger's command key from the judge (the evaluation of
    # the approach and the gesture, apart from reading her)
    point: bool = True


#: The commands a mission's human gives the messenger (the shapes' commands), in the demo's order.
MISSION_COMMANDS = ("go_to", "follow_messenger", "follow_me")


def load_mission(data: dict, stations: dict[str, tuple[float, float, float]]) -> Mission:
    """The :class:`Mission` of a scenario's ``mission:`` section (defaults for what it leaves out).

    Parameters
    ----------
    data : dict
        The whole scenario file, as read from YAML.
    stations : dict
        Station name -> pose (x [m], y [m], yaw [rad]); ``destination`` and ``walk_to`` may name one.

    Raises
    ------
    ValueError
        One line naming the ``mission.<field>`` that is unknown or malformed.
    """
    section = data.get("mission") or {}
    if not isinstance(section, dict):
        raise ValueError("scenario field 'mission' must be a mapping")
    mission = Mission()
    for name, value in section.items():
        if not hasattr(mission, name) or name == "human_height_m":
            raise ValueError(f"scenario field 'mission.{name}': unknown (allowed: {', '.join(vars(mission))})")
        if name == "order":
            if not (isinstance(value, list) and sorted(value) == sorted(MISSION_COMMANDS)):
                raise ValueError(f"scenario field 'mission.order': must list {', '.join(MISSION_COMMANDS)} "
                                 "once each")
            value = [str(v) for v in value]
        elif name == "point":
            if not isinstance(value, bool):
                raise ValueError("scenario field 'mission.point': must be true or false")
        elif name == "stop_after":
            if value not in ("", "decode"):
                raise ValueError("scenario field 'mission.stop_after': must be '' or 'decode'")
        elif name in ("destination", "walk_to"):
            if isinstance(value, str):
                if value not in stations:
                    raise ValueError(f"scenario field 'mission.{name}': unknown station {value!r}")
                value = stations[value][:2]
            if not (isinstance(value, (list, tuple)) and len(value) == 2):
                raise ValueError(f"scenario field 'mission.{name}': must be [x, y] or a station name")
            value = (float(value[0]), float(value[1]))
        setattr(mission, name, value)
    for h in data.get("humans") or []:  # her height: where the robots' cameras have her face in frame
        if isinstance(h, dict) and h.get("name") == mission.human and isinstance(h.get("height_m"), (int, float)):
            mission.human_height_m = float(h["height_m"])
    return mission


def write_robot_config(path: Path, scenario_data: dict, stations: dict, start_pose) -> Path:
    """One robot's config file. Both robots get the same ``gesture_code`` section (from the
    scenario's ``gesture_code:``, else the default): that is how they agree on the code
    without any network, as two real robots flashed with the same config would."""
    config = {
        "gesture_code": dict(scenario_data.get("mission", {}).get("gesture_code", {}) or {}),
        "stations": {name: [float(x), float(y)] for name, (x, y, _yaw) in stations.items()},
        "dance": {"odom_origin": [float(v) for v in start_pose]},
        # the package robot takes its orders from the messenger; from a human only the stop (always obeyed)
        "plan": {"human_commands": list(scenario_data.get("mission", {}).get("package_human_commands", []) or [])},
    }
    path.write_text(yaml.safe_dump(config, sort_keys=False))
    return path


def prepare_scenario(scenario: str | None, map_file: str | None, out_dir: Path):
    """Read the scenario (a file, a shipped name, or the default), parse it and write the run's copy.

    Parameters
    ----------
    scenario : str or None
        ``--scenario``: a file, or the name of a shipped scenario; None for :data:`DEFAULT_SCENARIO`.
    map_file : str or None
        ``--map``: a ROS map_server YAML that replaces the scenario's map.
    out_dir : Path
        Where the run's ``scenario.yaml`` (without the ``mission:`` section) is written for the simulator.

    Returns
    -------
    tuple
        ``(path, data, scenario, run_file)``: the scenario file read, its raw fields, the parsed
        :class:`sim_bridge.scenario.Scenario` and the file written for the simulator.

    Raises
    ------
    sim_bridge.scenario.ScenarioError
        One line naming the missing file or the malformed field.
    """
    from sim_bridge.scenario import ScenarioError, example_path, parse_scenario

    path = Path(scenario) if scenario else DEFAULT_SCENARIO
    if not path.is_file() and not path.suffix:
        path = example_path(str(scenario))
    if not path.is_file():
        raise ScenarioError(f"{path}: scenario file not found")
    data = yaml.safe_load(path.read_text())
    if not isinstance(data, dict):
        raise ScenarioError(f"{path}: a scenario must be a mapping of fields")
    if map_file:
        map_path = Path(map_file).resolve()
        if not map_path.is_file():
            raise ScenarioError(f"{map_path}: map file not found")
        data["map"] = str(map_path)
    # the sim reads the same file; relative map paths must keep working from out_dir
    if (isinstance(data.get("map"), str) and not data["map"].startswith(("builtin:", "team:"))
            and not os.path.isabs(data["map"])):
        data["map"] = str((path.parent / data["map"]).resolve())
    scenario = parse_scenario({k: v for k, v in data.items() if k != "mission"}, source=str(path), base_dir=path.parent)
    run_file = out_dir / "scenario.yaml"
    run_file.write_text(yaml.safe_dump({k: v for k, v in data.items() if k != "mission"}, sort_keys=False))
    return path, data, scenario, run_file

