"""How far each robot's map pose drifts on a drive, by odometry alone and with ``waggle localize``.

    python -m sim_bridge.checks.localize_drive [--scenario FILE] [--seeds 3] [--seconds 60] [--json OUT]

Each robot of the scenario, alone in the scenario's world (its people and the other robot left out, so that
nothing pushes it: a pushed robot is lost, which this local matcher does not recover from), drives a random
route on the map (A* to random free goals, DWA along it, as the package robot drives), in the simulator with
its default odometry errors, for ``--seconds`` of sim time.
At every scan the localize service's core (:class:`services.localize.service.LocalizeService`, on an
in-process bus) corrects the odometry frame; the script compares, against ground truth, the robot's map
pose from odometry composed with its start pose (dead reckoning) and with the corrected frame. Prints
position [m] and heading [deg] errors (RMS and worst over the drive) per robot and method.
"""

from __future__ import annotations

import json
import math
import sys

import numpy as np

from shared.args import ArgumentParser


def drive(scenario: str, seed: int, seconds: float, learn_drift: bool = True) -> dict:
    """Every robot of ``scenario``, each alone in its world: the errors of both methods (see the module)."""
    import yaml

    with open(scenario, encoding="utf-8") as fh:
        data = yaml.safe_load(fh)
    out = {}
    for entry in data.get("robots", []):
        alone = {k: v for k, v in data.items() if k not in ("robots", "humans", "mission")}
        out.update(drive_world(dict(alone, robots=[entry]), seed, seconds, learn_drift))
    return out


def drive_world(scenario, seed: int, seconds: float, learn_drift: bool = True) -> dict:
    from services.localize.service import LocalizeService
    from services.plan.dwa import DWAState, RobotLimits
    from services.plan.navigate import Navigator, NavParams
    from shared import keys
    from shared.localization import OdomOnMap
    from shared.maps import load_any_map
    from shared.messages import Pose2D, encode
    from shared.service import InProcessBus, Service
    from sim_bridge.bridge import CoreParams, SimCore
    from sim_bridge.world import World

    world = World.from_scenario(scenario, seed=seed)
    map_ref = world.scenario.map
    occupancy = load_any_map("testbed" if map_ref.startswith("builtin:") else map_ref)
    core = SimCore(world, CoreParams(cameras=False, truth=False))
    bus = InProcessBus()
    rng = np.random.default_rng(seed)
    robots = {}
    for name in world.robot_names:
        spec = world.robot_spec(name)
        start = world.true_pose(name)
        svc = LocalizeService(bus.transport(), name, occupancy, start, worker=f"{name}-loc",
                              learn_drift=learn_drift)
        probe = Service(bus.transport(), name, "probe", worker=f"{name}-probe")
        frame = OdomOnMap(start, probe.latest(keys.map_to_odom(name), Pose2D))
        limits = RobotLimits(max_linear_m_s=min(0.5, spec.max_linear_mps), radius_m=max(spec.radius_m, 0.12))
        robots[name] = {"svc": svc, "frame": frame, "start": start, "err": {"odometry": [], "localize": []},
                        "nav": Navigator(occupancy, NavParams(limits=limits))}
    feed = bus.transport()
    steps = int(seconds / 0.05)
    for _ in range(steps):
        for key_robot, key, msg in core.advance(0.05):
            if key_robot in robots and key in (keys.odom(key_robot), keys.scan(key_robot)):
                feed.publish(key, encode(msg))
        for name, r in robots.items():
            r["svc"].step()
            r["frame"].poll()
            odom = world.odometry(name)
            truth = world.true_pose(name)
            believed = r["frame"].to_map(odom.x, odom.y, odom.yaw)
            dead = OdomOnMap(r["start"]).to_map(odom.x, odom.y, odom.yaw)
            for method, pose in (("odometry", dead), ("localize", believed)):
                r["err"][method].append((math.dist(pose[:2], truth[:2]),
                                         abs(math.degrees(math.remainder(pose[2] - truth[2], 2 * math.pi)))))
            nav = r["nav"]
            state = DWAState(*believed, odom.linear, odom.angular)
            if nav.goal is None:
                for _ in range(50):
                    gx, gy = rng.uniform(occupancy.origin_x, occupancy.origin_x + occupancy.width_m), \
                        rng.uniform(occupancy.origin_y, occupancy.origin_y + occupancy.height_m)
                    if math.dist((gx, gy), believed[:2]) > 2.0 and nav.set_goal((gx, gy), state, world.time).ok:
                        break
            out = nav.step(state, world.time)
            world.set_cmd_vel(name, out.v, out.w)
    result = {}
    for name, r in robots.items():
        result[name] = {}
        for method, e in r["err"].items():
            e = np.array(e)
            result[name][method] = {"pos_rms_m": float(np.sqrt((e[:, 0] ** 2).mean())),
                                    "pos_max_m": float(e[:, 0].max()),
                                    "yaw_rms_deg": float(np.sqrt((e[:, 1] ** 2).mean())),
                                    "yaw_max_deg": float(e[:, 1].max())}
        result[name]["matched"] = r["svc"].counts
    return result


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description="map pose drift by odometry alone and with waggle localize")
    parser.add_argument("--scenario", default="sim_bridge/scenarios/mission.yaml")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--seed", type=int, default=100, help="first seed (default 100)")
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--json", metavar="OUT")
    parser.add_argument("--no-drift", action="store_true", help="localize without learning odometry's heading drift")
    args = parser.parse_args(argv)
    from shared.machine import load_avg, machine_info

    machine = machine_info()
    runs = []
    for seed in range(args.seed, args.seed + args.seeds):
        res = drive(args.scenario, seed, args.seconds, learn_drift=not args.no_drift)
        runs.append({"seed": seed, **res})
        for robot, r in res.items():
            line = "; ".join(f"{m}: position RMS {v['pos_rms_m']:.3f} m (max {v['pos_max_m']:.3f}), heading RMS "
                             f"{v['yaw_rms_deg']:.2f} deg (max {v['yaw_max_deg']:.2f})"
                             for m, v in r.items() if m != "matched")
            print(f"seed {seed} {robot}: {line}; scans {r['matched']}", flush=True)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump({"scenario": args.scenario, "seconds": args.seconds, "learn_drift": not args.no_drift,
                       "runs": runs, "machine": dict(machine, load_avg_end=load_avg())}, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
