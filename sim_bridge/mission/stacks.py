"""Which services each robot of a mission runs, as compose defines them (the same specs in every mode).

``waggle demo`` hands these :class:`shared.supervisor.ServiceSpec` lists to supervisors (one process each);
the lock-step runner (:mod:`sim_bridge.lockstep`) builds the very same services in-process from them.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from sim_bridge.mission.scenario import Mission, write_robot_config

#: Each robot's services, in pipeline order (the lock-step runner steps them in this order).
PACKAGE_SERVICES = ("localize", "pose", "detect", "track", "classify", "decode", "plan")
# the messenger has no depth camera, so no tracker: it ranges the package robot and people from their boxes and
# its lidar (services/dance)
MESSENGER_SERVICES = ("localize", "pose", "detect", "dance", "plan")


def stack_names(mission: Mission) -> dict[str, tuple[str, ...]]:
    """robot -> the names of its services."""
    return {mission.package: PACKAGE_SERVICES, mission.messenger: MESSENGER_SERVICES}


def robot_specs(mission: Mission, data: dict, starts: dict, stations: dict, config_dir: Path, env: dict,
                endpoints: dict[str, str] | None = None, record_dir: Path | None = None) -> dict[str, list]:
    """robot -> its ServiceSpecs from compose.yaml, with its config file written to ``config_dir``.

    Parameters
    ----------
    mission : Mission
    data : dict
        The scenario file's fields (its ``mission:`` section gives the robots' shared gesture code).
    starts : dict
        robot -> start pose (x [m], y [m], yaw [rad]) on the map.
    stations : dict
        Station name -> pose, written into every robot's config.
    config_dir : Path
    env : dict
        The environment compose interpolates (``WAGGLE_MAP``, ``WAGGLE_LOG_LEVEL``, ...).
    endpoints : dict, optional
        robot -> its zenoh domain's endpoint (process mode); omitted in-process.
    record_dir : Path, optional
        Also record each robot's domain into ``<record_dir>/<robot>.mcap`` (compose's ``record`` service, last
        in each stack) and the simulator's ground truth into ``truth.mcap`` (under the key ``truth``: the
        ``sim`` endpoint in process mode, the truth bus in-process).
    """
    from shared.supervisor import load_stack

    config_dir.mkdir(parents=True, exist_ok=True)
    specs = {}
    for robot, names in stack_names(mission).items():
        x, y, yaw = starts[robot]
        config = write_robot_config(config_dir / f"{robot}.yaml", data, stations, (x, y, yaw))
        robot_env = {**env, "WAGGLE_POSE": f"{x},{y},{yaw}", "WAGGLE_CONFIG": str(config.resolve())}
        if endpoints is not None:
            robot_env["WAGGLE_CONNECT"] = endpoints[robot]
        specs[robot] = list(load_stack(None, robot=robot, names=names, environ=robot_env).services)
        if record_dir is not None:
            specs[robot] += _record_specs(robot, robot_env, Path(record_dir) / f"{robot}.mcap")
    if record_dir is not None:
        truth_env = {**env, "WAGGLE_RECORD_OUT": str(Path(record_dir) / "truth.mcap")}
        if endpoints is not None:
            truth_env["WAGGLE_CONNECT"] = endpoints["sim"]
        truth = _record_specs(mission.package, truth_env, Path(record_dir) / "truth.mcap")
        specs["truth"] = [dataclasses.replace(s, name="record-truth", command=(*s.command, "--truth")) for s in truth]
    return specs


def _record_specs(robot: str, env: dict, out: Path) -> list:
    from shared.supervisor import load_stack

    out.parent.mkdir(parents=True, exist_ok=True)
    renv = {**env, "WAGGLE_RECORD_OUT": str(out.resolve())}
    return list(load_stack(None, robot=robot, names=("record",), profile="record", environ=renv).services)
