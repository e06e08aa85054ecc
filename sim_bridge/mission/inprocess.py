"""One mission in this process, in lock-step with the simulator: the demo's phases on the real services.

:func:`run_mission` reads a scenario as ``waggle demo`` does, builds both robots' services from the same
compose definitions (:mod:`sim_bridge.mission.stacks`) on in-process buses (:mod:`sim_bridge.lockstep`),
plays the human and judges with the same :class:`~sim_bridge.mission.phases.MissionRunner`, and returns the
same report. Between two polls of the judge the simulator advances 50 ms of sim time and every service steps
after each tick, so a mission is deterministic for its seed and takes as long as one core needs for it.
The isolation phase is left out: each domain is its own bus here, there is nothing to breach.
"""

from __future__ import annotations

import logging
import math
import time
from pathlib import Path

from sim_bridge.mission.judge import Judge
from sim_bridge.mission.phases import DemoError, MissionRunner
from sim_bridge.mission.report import build_report, write_judged_views
from sim_bridge.mission.scenario import load_mission, prepare_scenario
from sim_bridge.mission.stacks import robot_specs, stack_names
from sim_bridge.mission.walks import pointing_arm

POLL_S = 0.05  # [s of sim time] the simulator advances between two polls of the judge


def run_mission(scenario: str | Path | None, out_dir: Path, seed: int | None = None, map_file: str | None = None,
                wall_timeout_s: float = math.inf, echo: bool = False, log_level: int = logging.WARNING,
                record: bool = False) -> dict:
    """Run one mission in-process and return its report (also written to ``out_dir/report.json``).

    Parameters
    ----------
    scenario : str, Path or None
        A scenario file with a ``mission:`` section, a shipped name, or None for the demo's.
    out_dir : Path
        Where the run's scenario, the robots' configs, ``report.json``, ``topview.png`` and ``log.txt`` go.
    seed : int, optional
        Overrides the scenario's seed.
    map_file : str, optional
        A ROS map_server YAML replacing the scenario's map.
    wall_timeout_s : float
        Give up (a failed phase) after this many wall seconds.
    echo : bool
        Print the demo's line per phase.
    log_level : int
        Level of the services' logs, written to ``out_dir/log.txt``.
    record : bool
        Also record each robot's domain and the ground truth into ``out_dir/record/*.mcap`` (``waggle demo
        --record``'s files, from the same ``record`` service; every camera frame, lossless PNG: a replay of
        them reproduces the run).

    Raises
    ------
    ValueError
        The scenario is malformed or names robots or a human it does not have (one line).
    """
    import json

    from sim_bridge.bridge import TRUTH_DOMAIN, SimCore
    from sim_bridge.lockstep import LockStep
    from sim_bridge.scenario import ScenarioError
    from sim_bridge.world import World

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    wall0 = time.monotonic()
    try:
        source, data, sc, _run_file = prepare_scenario(None if scenario is None else str(scenario), map_file,
                                                      out_dir)
        world = World.from_scenario(sc, seed=seed)
        mission = load_mission(data, world.stations)
    except (ScenarioError, OSError) as exc:
        raise ValueError(str(exc)) from None
    starts = {r.name: r.pose for r in sc.robots}
    for robot in (mission.package, mission.messenger):
        if robot not in starts:
            raise ValueError(f"{source}: no robot {robot!r}")
    if mission.human not in world.human_names:
        raise ValueError(f"{source}: no human {mission.human!r}")
    map_arg = "testbed" if sc.map.startswith("builtin:") else sc.map
    record_env = ({"WAGGLE_RECORD_COMPRESS": "png", "WAGGLE_RECORD_IMAGE_HZ": "0", "WAGGLE_RECORD_DEPTH_HZ": "0"}
                  if record else {})
    specs = robot_specs(mission, data, starts, dict(world.stations), out_dir / "config",
                        {"WAGGLE_MAP": map_arg, "WAGGLE_LOG_LEVEL": logging.getLevelName(log_level), **record_env},
                        record_dir=out_dir / "record" if record else None)
    if "truth" in specs:  # the recorder of the ground truth listens on the truth domain's bus
        specs[TRUTH_DOMAIN] = specs.pop("truth")
    handler = logging.FileHandler(out_dir / "log.txt", mode="w")
    handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
    waggle_log = logging.getLogger("waggle")
    waggle_log.addHandler(handler)
    old_level, old_propagate = waggle_log.level, waggle_log.propagate
    waggle_log.setLevel(log_level)
    waggle_log.propagate = False  # the services' lines go to the mission's log, not the caller's console
    lock = judge = runner = None
    failure: DemoError | None = None
    try:
        lock = LockStep(SimCore(world), specs)
        judge = Judge(lock.transports(), mission)
        runner = MissionRunner(judge, mission, world.static, wall0 + wall_timeout_s, check_processes=lambda: None,
                               pump=lambda: lock.advance(POLL_S))
        if not echo:
            runner.say = lambda line: None
        # measured on a world of its own: measuring poses the human there
        runner.arm = pointing_arm(World.from_scenario(sc, seed=seed), mission.human, mission.point_body)
        runner.run_all(stack_names(mission), startup_timeout_wall_s=60.0)
    except DemoError as exc:
        failure = exc
    except Exception as exc:  # a bug, not a verdict: the report says so, then the caller sees it
        failure = DemoError("error", "the mission to run", f"{type(exc).__name__}: {exc}")
        raise
    finally:
        report = build_report(runner, judge, mission, failure, time.monotonic() - wall0)
        report["sim_s"] = round(world.time, 2)
        report["step_errors"] = dict(lock.errors) if lock is not None else {}
        if judge is not None:
            write_judged_views(out_dir, world.static, judge, report)
            judge.close()
        if lock is not None:
            lock.close()
        waggle_log.removeHandler(handler)
        handler.close()
        waggle_log.setLevel(old_level)
        waggle_log.propagate = old_propagate
        (out_dir / "report.json").write_text(json.dumps(report, indent=2))
    return report
