"""How well one scan finds a robot's map pose near a drifted prior, at random free places on a map.

    python -m sim_bridge.checks.scan_match [--map testbed|FILE] [--robot package|messenger] [--places 40]
                                           [--seed 7] [--json OUT]

At each of ``--places`` random free places (a random heading each, the other bodies moved off the map), the
simulator raycasts the robot's own scanner (:data:`sim_bridge.scan.SCANNERS`: the package robot's 69 deg
depth-camera scan, the messenger's 360 deg lidar) four times; each scan is matched
(:func:`services.localize.matcher.match_scan`) from the true pose plus a random prior error (5 cm in x and y, 1
deg in heading, standard deviations: odometry's drift between matches). Prints the share of scans matched and
the position [m] and heading [deg] errors of the matches (RMS and 90th percentile), and the mean time one
match takes on this machine [ms]. Ground truth is this script's only.
"""

from __future__ import annotations

import json
import math
import sys
import time

import numpy as np

from shared.args import ArgumentParser

PRIOR_STD = (0.05, 0.05, math.radians(1.0))  # [m, m, rad] the prior's error


def measure(map_arg: str, robot: str, places: int, seed: int) -> dict:
    """Match statistics for ``robot``'s scanner at ``places`` random free poses on ``map_arg`` (see the module)."""
    from services.localize.matcher import distance_field, match_scan, scan_points
    from shared.maps import load_any_map
    from sim_bridge.scan import SCANNERS, raycast_scan
    from sim_bridge.trials.placement import free_spot
    from sim_bridge.trials.runner import MapContext, map_reference
    from sim_bridge.world import World

    ctx = MapContext(map_reference(map_arg))
    field = distance_field(load_any_map(map_arg))
    rng = np.random.default_rng(seed)
    errors, matched, scans, match_s = [], 0, 0, 0.0  # match_s: [s] spent in match_scan
    far = 1000.0  # [m] where the other bodies stand: off the map, out of every scan
    for _ in range(places):
        xy = None
        while xy is None:
            xy = free_spot(rng, ctx.static, ctx.clearance, 0.5)
        pose = (xy[0], xy[1], float(rng.uniform(-math.pi, math.pi)))
        bodies = {"package": (far, far, 0.0), "messenger": (-far, far, 0.0), "human": (far, -far, 0.0), robot: pose}
        world = World.from_scenario(MapContext.scenario(ctx.map_ref, bodies, with_mission=False), seed=seed)
        for k in range(4):
            scan = raycast_scan(world, robot, SCANNERS[robot], k)
            points = scan_points(scan.angle_min_rad, scan.angle_increment_rad, scan.ranges, 80)
            off = rng.normal(0.0, PRIOR_STD)
            t0 = time.perf_counter()
            m = match_scan(field, points, (pose[0] + off[0], pose[1] + off[1], pose[2] + off[2]))
            match_s += time.perf_counter() - t0
            scans += 1
            if m.ok:
                matched += 1
                errors.append((math.dist(m.pose[:2], pose[:2]),
                               abs(math.degrees(math.remainder(m.pose[2] - pose[2], 2 * math.pi)))))
    e = np.array(errors) if errors else np.full((1, 2), math.nan)
    return {"map": map_arg, "robot": robot, "places": places, "seed": seed, "scans": scans, "matched": matched,
            "pos_rms_m": round(float(np.sqrt(np.mean(e[:, 0] ** 2))), 4),
            "pos_p90_m": round(float(np.percentile(e[:, 0], 90)), 4),
            "yaw_rms_deg": round(float(np.sqrt(np.mean(e[:, 1] ** 2))), 3),
            "yaw_p90_deg": round(float(np.percentile(e[:, 1], 90)), 3),
            "ms_per_match": round(1000.0 * match_s / max(1, scans), 2)}


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="python -m sim_bridge.checks.scan_match", description=__doc__.split("\n")[0])
    parser.add_argument("--map", default="testbed", help="testbed or a ROS map_server YAML")
    parser.add_argument("--robot", choices=("package", "messenger"), default="package", help="whose scanner")
    parser.add_argument("--places", type=int, default=40, help="random free places (default 40)")
    parser.add_argument("--seed", type=int, default=7, help="random places' seed (default 7)")
    parser.add_argument("--json", default=None, help="write the figures here")
    args = parser.parse_args(argv)
    if args.places < 1:
        parser.error(f"--places {args.places}: expected at least 1")
    from shared.machine import machine_info

    out = measure(args.map, args.robot, args.places, args.seed)
    print(f"{args.robot} on {args.map}: {out['matched']} of {out['scans']} scans matched; position RMS "
          f"{out['pos_rms_m']:.3f} m (p90 {out['pos_p90_m']:.3f}), heading RMS {out['yaw_rms_deg']:.2f} deg "
          f"(p90 {out['yaw_p90_deg']:.2f}); {out['ms_per_match']:.1f} ms per match")
    if args.json:
        out["command"] = "python -m sim_bridge.checks.scan_match " + " ".join(sys.argv[1:] if argv is None else argv)
        out["machine"] = machine_info()
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=2)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
