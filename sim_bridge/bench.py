"""Speed benchmark of the simulator: RGB-D render ms/frame, physics and odometry cost.

Run ``python -m sim_bridge.bench`` (or ``waggle bench render``; on a shared machine
``chrt -f 10 python -m sim_bridge.bench`` keeps other processes from preempting it). It renders the
package robot's 640x480 RGB-D camera in the testbed scenario (messenger, a
second package robot and two people in view) and in the depot map (when the
team folder is present), and prints the median and 90th percentile wall time per frame, then
the cost of one physics step (1/200 s, with odometry integration) and of one
``world.odometry()`` call.

It prints both wall-clock time and the rendering thread's CPU time (OpenCV
single-threaded by default): wall time suffers from whatever else the machine
runs, so the load average is printed too; run it on an idle machine for the
figure in the README.
"""

from __future__ import annotations

import math
import os
import statistics
import sys
import time

from shared.args import ArgumentParser


def _scene(map_ref: str):
    from sim_bridge.world import World

    if map_ref == "testbed":
        sc = {
            "seed": 3, "map": "builtin:testbed",
            "robots": [{"name": "package", "kind": "package", "pose": [2.0, 3.0, 0]},
                       {"name": "messenger", "kind": "messenger", "pose": [4.5, 3.2, 180]},
                       {"name": "package2", "kind": "package", "pose": [6.5, 2.0, 90]}],
            "humans": [{"name": "alice", "pose": [5.5, 4.2, 200], "body": "point_left"},
                       {"name": "bob", "pose": [9.0, 1.8, 160], "body": "neutral"}],
            "packages": [{"name": "p1", "x": 14.47, "y": 2.2, "z": 0.6, "size": 0.25}],
        }
    else:
        sc = {
            "seed": 3, "map": "team:maps/depot.yaml",
            "robots": [{"name": "package", "kind": "package", "pose": [4.0, 7.5, 0]},
                       {"name": "messenger", "kind": "messenger", "pose": [6.5, 7.5, 180]}],
            "humans": [{"name": "carol", "pose": [8.5, 6.0, 150], "body": "follow_me"}],
        }
    return World.from_scenario(sc)


def time_render(world, robot: str, frames: int, warmup: int = 5) -> tuple[list[float], list[float], dict]:
    """Wall and thread-CPU time [ms] of each of ``frames`` renders of ``robot``'s camera (after
    ``warmup`` frames), and the renderer's per-section CPU times."""
    wall, cpu = [], []
    world.render_camera(robot)
    rend = world._renderer(robot)
    for i in range(frames + warmup):
        if i == warmup:
            rend.profile = {}
        world.step(1.0 / 30.0)
        t0, c0 = time.perf_counter(), time.thread_time()
        world.render_camera(robot)
        if i >= warmup:
            wall.append((time.perf_counter() - t0) * 1000.0)
            cpu.append((time.thread_time() - c0) * 1000.0)
    sections = {k: statistics.median(v) for k, v in (rend.profile or {}).items()}
    rend.profile = None
    return wall, cpu, sections


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="python -m sim_bridge.bench", description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=200, help="frames to time (default 200)")
    parser.add_argument("--no-depot", action="store_true",
                        help="skip the depot map (timed by default when the team folder is present)")
    parser.add_argument("--cv-threads", type=int, default=1,
                        help="OpenCV threads (default 1, as `waggle sim` uses on a shared machine)")
    args = parser.parse_args(argv)
    import cv2

    cv2.setNumThreads(max(1, args.cv_threads))
    if args.frames < 1:
        print("bench: --frames must be >= 1", file=sys.stderr)
        return 2
    from sim_bridge.scenario import team_shared_dir

    maps = ["testbed"]
    if not args.no_depot:
        if team_shared_dir() is not None:
            maps.append("depot")
        else:
            print("render depot: skipped (team folder with maps/ not found; set WAGGLE_TEAM_SHARED)")
    for m in maps:
        try:
            world = _scene(m)
        except ValueError as exc:
            print(f"bench: cannot build {m}: {exc}", file=sys.stderr)
            return 2
        world.set_cmd_vel("package", 0.2, 0.3)
        wall, cpu, sections = time_render(world, "package", args.frames)
        q = statistics.quantiles(wall, n=10) if len(wall) > 1 else wall
        print(f"render {m} 640x480 RGB-D: median {statistics.median(wall):.2f} ms/frame wall "
              f"(p90 {q[-1]:.2f} ms), median {statistics.median(cpu):.2f} ms CPU; {args.frames} frames, "
              f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}", flush=True)
        print("  CPU ms by section (median): " + ", ".join(f"{k} {v:.2f}" for k, v in sections.items()), flush=True)
    world = _scene("testbed")
    n = 2000
    t0 = time.perf_counter()
    for i in range(n):
        if i % 20 == 0:
            for r in world.robot_names:
                world.set_cmd_vel(r, 0.2, 0.5 * math.sin(i / 200.0))
        world.step()
    step_us = (time.perf_counter() - t0) / n * 1e6
    t0 = time.perf_counter()
    for _ in range(n):
        world.odometry("package")
    odo_us = (time.perf_counter() - t0) / n * 1e6
    print(f"physics step (1/200 s, {len(world.robot_names)} robots, {len(world.human_names)} humans, odometry "
          f"integration): {step_us:.1f} us; odometry() query: {odo_us:.1f} us")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
