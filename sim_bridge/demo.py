"""``waggle demo``: the paper's whole task flow, end to end, as separate processes over zenoh.

It starts the simulator bridge and one full stack per robot (every service
its own process, each robot in its own zenoh domain, exactly as
``compose.yaml`` defines them, through :mod:`shared.supervisor`), then plays
the human and judges what the robots do:

1. ``startup``: every service of both robots is alive (liveliness, per domain).
2. ``point``: the human points at a destination; the messenger reads ``go_to``.
3. ``triangle``: the messenger approaches the package robot, faces it and draws the triangle.
4. ``decode``: the package robot classifies the triangle and decodes a map goal.
5. ``go_to_goal``: the package robot plans and drives to the decoded goal.
6. ``circle``: the human orders "follow the messenger"; the messenger draws a circle;
   the package robot reads it and follows the messenger.
7. ``follow_messenger``: it holds its set distance behind the messenger.
8. ``square``: the human orders "follow me"; the messenger draws a square; the package
   robot reads it and follows the human.
9. ``follow_human``: the human walks away and the package robot follows.
10. ``stop``: the human crosses her arms (stop); everything halts.
11. ``isolation``: subscribers on ``**`` in each robot's domain (liveliness all along,
    data during phases 3-4 and 9-10) saw no key of the other robot's stack.

The judge reads ground truth on the simulator's truth domain and each
robot's published state on that robot's domain, through one session per
domain, so it never bridges two robots. The human is played through the
simulator's ``sim/control/human/<name>`` key (event-driven, like a person who
waits to see what the robots do). Robots learn nothing from the judge.

Output: one progress line per phase (sim time and what each robot
believes), ``report.json``, ``topview.png`` and ``gestures.json`` (every classified trace) in ``--out``. Exit 0 on
success; otherwise 1 with the failed phase, what was expected and what was
seen. The mission geometry (who gestures, where she points, where she walks)
comes from the scenario's ``mission:`` section (see ``sim_bridge/scenarios/mission.yaml``).

This module parses the options, starts the processes and runs the phases in order; the mission itself lives in
:mod:`sim_bridge.mission`: ``scenario`` (the ``mission:`` section, the robots' config files), ``judge`` (the
zenoh sessions), ``walks`` (where the human walks, what the robots can see of her), ``phases`` (the phase runner)
and ``report`` (report.json, topview.png, gestures.json).
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import time
from collections.abc import Iterable
from pathlib import Path

from shared.args import ArgumentParser
from sim_bridge.mission.judge import Judge
from sim_bridge.mission.phases import DemoError, MissionRunner
from sim_bridge.mission.report import build_report, write_judged_views
from sim_bridge.mission.scenario import DEFAULT_SCENARIO, load_mission, prepare_scenario
from sim_bridge.mission.stacks import robot_specs, stack_names
from sim_bridge.mission.walks import pointing_arm


def build_parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog="waggle demo", description="Run the simulated mission end to end (the main job).")
    p.add_argument("--scenario", help=f"scenario file or shipped name (default {DEFAULT_SCENARIO.stem})")
    p.add_argument("--map", help="run on this ROS map_server YAML instead of the scenario's map")
    p.add_argument("--rate", type=float, default=1.5, help="sim real-time factor (default 1.5: faster than real time)")
    p.add_argument("--out", default="demo_out", help="folder for report.json, topview.png and logs (default demo_out)")
    p.add_argument("--base-port", type=int, default=0, help="first zenoh port (default: a free block)")
    p.add_argument("--wall-timeout", type=float, default=600.0,
                   help="give up after this many wall seconds (default 600; a simulator whose clock stands "
                        "still for 30 s ends the demo sooner)")
    p.add_argument("--seed", type=int, help="override the scenario's seed")
    p.add_argument("--record", action="store_true",
                   help="also record each robot's domain and the ground truth into <out>/record/*.mcap "
                        "(rosbag2 MCAP: Foxglove, rosbags; see waggle record)")
    p.add_argument("--log-level", default=os.environ.get("WAGGLE_LOG_LEVEL", "WARNING"))
    return p


def _free_port_block(count: int = 101) -> int:
    import socket

    for base in range(17450, 30000, 200):
        ok = True
        for port in (base, base + 1, base + 2, base + 100):
            with socket.socket() as s:
                try:
                    s.bind(("127.0.0.1", port))
                except OSError:
                    ok = False
                    break
        if ok:
            return base
    raise RuntimeError("no free block of loopback ports")


def step_supervisors(supervisors: Iterable) -> str | None:
    """Step every supervisor (reap exited services, restart those due) and return the first ``failure`` line
    (a service that exited with a start-up configuration error), else None."""
    supervisors = list(supervisors)
    for sup in supervisors:
        sup.step()
    return next((sup.failure for sup in supervisors if sup.failure is not None), None)


def _compile_planner() -> None:
    """Compile the planner's kernels here, once, before the services start: in a fresh checkout each of the three
    services that plan would otherwise compile them at once (seconds of CPU each), then they all load the
    cache."""
    from services.plan.astar_jit import warm_up

    t0 = time.monotonic()
    warm_up()
    if time.monotonic() - t0 > 1.5:
        print(f"waggle demo: compiled the planner in {time.monotonic() - t0:.0f} s (once per checkout)", flush=True)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=getattr(logging, args.log_level.upper(), logging.WARNING),
                        format="%(levelname)s %(name)s: %(message)s")
    wall_start = time.monotonic()
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    from sim_bridge.scenario import ScenarioError
    from sim_bridge.world import World

    try:
        source, data, scenario, run_file = prepare_scenario(args.scenario, args.map, out_dir)
        world = World.from_scenario(scenario)
        mission = load_mission(data, world.stations)
    except (ScenarioError, ValueError, OSError) as exc:
        print(f"waggle demo: {exc}", file=sys.stderr)
        return 2
    static = world.static
    stations = dict(world.stations)
    starts = {r.name: r.pose for r in scenario.robots}
    for needed in (mission.package, mission.messenger):
        if needed not in starts:
            print(f"waggle demo: scenario {source} has no robot {needed!r}", file=sys.stderr)
            return 2
    if mission.human not in world.human_names:
        print(f"waggle demo: scenario {source} has no human {mission.human!r} (humans: "
              f"{', '.join(world.human_names) or 'none'}); its `mission:` section names who gestures "
              f"(see sim_bridge/scenarios/mission.yaml)", file=sys.stderr)
        return 2
    arm = pointing_arm(world, mission.human, mission.point_body)
    del world

    from shared.supervisor import Supervisor, load_stack

    base = args.base_port or _free_port_block()
    order = [r.name for r in scenario.robots]
    endpoints = {name: f"tcp/127.0.0.1:{base + i}" for i, name in enumerate(order)}
    endpoints["sim"] = f"tcp/127.0.0.1:{base + 100}"
    map_arg = "testbed" if scenario.map.startswith("builtin:") else scenario.map
    env = {**os.environ, "WAGGLE_SCENARIO": str(run_file.resolve()), "WAGGLE_SIM_RATE": str(args.rate),
           "WAGGLE_SIM_BASE_PORT": str(base), "WAGGLE_MAP": map_arg, "WAGGLE_LOG_LEVEL": "INFO"}
    if args.seed is not None:
        env["WAGGLE_SEED"] = str(args.seed)
    specs = {"sim": list(load_stack(None, profile="sim", environ=env).services)}
    stacks = stack_names(mission)
    specs.update(robot_specs(mission, data, starts, stations, out_dir / "config", env, endpoints,
                             record_dir=out_dir / "record" if args.record else None))
    print(f"waggle demo: scenario {source.name}, map {map_arg}, rate {args.rate}x, "
          f"{sum(len(v) for v in specs.values())} processes, logs in {out_dir / 'logs'}/<robot>/", flush=True)

    _compile_planner()
    # one supervisor per stack, so each robot's logs have their own folder
    supervisors = [Supervisor(v, log_dir=str(out_dir / "logs" / k)) for k, v in specs.items()]
    judge = None
    runner = None
    failure: DemoError | None = None
    try:
        for sup in supervisors:
            sup.start()

        judge = Judge.over_zenoh(endpoints, mission)
        # the runner calls this at every poll of startup and of every wait: a service that cannot start ends the demo
        runner = MissionRunner(judge, mission, static, wall_start + args.wall_timeout,
                               check_processes=lambda: step_supervisors(supervisors))
        runner.arm = arm
        runner.run_all(stacks, startup_timeout_wall_s=90.0)
    except DemoError as exc:
        failure = exc
    except KeyboardInterrupt:
        failure = DemoError("interrupted", "the demo to finish", "Ctrl-C")
    except Exception as exc:  # a bug, not a verdict: report.json says so, then the traceback follows
        failure = DemoError("error", "the demo to run", f"{type(exc).__name__}: {exc}")
        raise
    finally:
        try:
            wall_s = time.monotonic() - wall_start
            report = build_report(runner, judge, mission, failure, wall_s)
            report["cpu_s"] = cpu_report(specs, supervisors)
            if judge is not None:
                write_judged_views(out_dir, static, judge, report)
                judge.close()
        finally:  # whatever went wrong above, the 13 processes stop (left running, they keep the demo alive)
            for sup in supervisors:
                sup.stop()
        (out_dir / "report.json").write_text(json.dumps(report, indent=2))
    if failure is not None:
        print(f"waggle demo: FAILED in phase {failure.phase!r}: expected {failure.expected}; saw {failure.seen}",
              file=sys.stderr)
        print(f"waggle demo: report {out_dir / 'report.json'}, logs {out_dir / 'logs'}", file=sys.stderr)
        print(f"waggle demo: {cpu_line(report['cpu_s'])}", file=sys.stderr)
        return 1
    print(f"waggle demo: SUCCESS in {wall_s:.0f} s wall; goal error {report['goal']['error_m']:.2f} m; "
          f"report {out_dir / 'report.json'}, top view {out_dir / 'topview.png'}")
    print(f"waggle demo: {cpu_line(report['cpu_s'])}")
    return 0


def cpu_report(specs: dict, supervisors: list) -> dict:
    """CPU seconds each process used (``<stack>/<service>-<n>``, the demo itself as ``demo``), their total, and the
    machine's cores: where a slow run spent itself, measured by the run."""
    import resource

    per = {}
    for stack, sup in zip(specs, supervisors, strict=True):
        read = getattr(sup, "cpu_seconds", None)  # a launcher of containers (tests/test_compose.py) has none
        per.update({f"{stack}/{name}": used for name, used in (read() if read else {}).items()})
    own = resource.getrusage(resource.RUSAGE_SELF)
    per["demo"] = round(own.ru_utime + own.ru_stime, 2)
    return {"processes": dict(sorted(per.items(), key=lambda kv: -kv[1])), "total": round(sum(per.values()), 1),
            "cores": os.cpu_count()}


def cpu_line(cpu: dict) -> str:
    """``CPU 444 s on 2 cores: sim/sim-1 176, package/detect-1 73, ...`` (the five largest)."""
    top = ", ".join(f"{name} {used:.0f}" for name, used in list(cpu["processes"].items())[:5])
    return f"CPU {cpu['total']:.0f} s on {cpu['cores']} cores: {top}"


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
