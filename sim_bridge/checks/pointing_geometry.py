"""How well does the messenger place a pointing person and her ray? Position and aim errors by distance.

    python -m sim_bridge.checks.pointing_geometry [--map builtin:testbed] [--frames 10] [--json OUT]

On the map (default: the testbed, the development map; the trials also run the depot), the messenger stands
still and the human stands 2.7, 3.5 and 4.5 m in front of it (the trials' span,
:attr:`sim_bridge.trials.placement.PlacementParams.human_distance_m`), faces it within the 15 deg the trials
allow and points, with either arm, at a floor target 1.2, 2.5 or 5 m from her. Every frame of the messenger's
rendered camera (the scenario's landmark noise) goes through the pose service's own
:func:`~services.pose.reader.locate`, with the messenger's true pose so that only the person's placement is
measured, and the frames' rays through :func:`~services.pose.reader.held_ray`, as the reader combines them.

Per distance it prints the error of her estimated place (frames' median, as a command carries it) and, per
target distance, how far off the combined ray the target lies, in angle and in metres across the ray. A
target near her is off in angle mostly by her place's error: that error is what
:attr:`services.pose.vocabulary.PointingParams.position_error_m` allows for.
"""

from __future__ import annotations

import json
import math
import sys

import numpy as np

from services.pose.reader import ReaderParams, held_ray, locate
from services.pose.vocabulary import classify_frame
from shared.args import ArgumentParser
from shared.machine import machine_info

HUMAN_DISTANCES_M = (2.7, 3.5, 4.5)
TARGET_DISTANCES_M = (1.2, 2.5, 5.0)
TURNS_DEG = (-15.0, 0.0, 15.0)  # her front from the messenger's bearing
BODIES = ("point_left", "point_right")


def _scenario(map_ref: str, messenger: tuple[float, float, float], human: tuple[float, float, float],
              seed: int) -> dict:
    def pose(p):
        return [round(p[0], 3), round(p[1], 3), round(math.degrees(p[2]), 2)]

    return {"name": "pointing-geometry", "seed": seed, "map": map_ref,
            "robots": [{"name": "messenger", "kind": "messenger", "pose": pose(messenger)}],
            "humans": [{"name": "alice", "pose": pose(human), "body": "neutral", "shirt": [200, 60, 40]}]}


def measure(map_ref: str = "builtin:testbed", frames: int = 10, messenger=(4.0, 3.0, 0.0), seed: int = 5,
            human_distances_m=HUMAN_DISTANCES_M, target_distances_m=TARGET_DISTANCES_M, turns_deg=TURNS_DEG,
            bodies=BODIES) -> dict:
    """Errors per human distance [m] (see the module's docstring): ``{"d": {"position_error_m": [...],
    "depth_error_m": [...],
    "targets": {"t": {"angle_off_deg": [...], "across_m": [...]}}}}``, one entry per case (arm x turn)."""
    from sim_bridge.mission.walks import pointing_arm
    from sim_bridge.world import World

    params = ReaderParams()
    out: dict[str, dict] = {}
    mx, my, myaw = messenger
    case = 0
    for d in human_distances_m:
        hx, hy = mx + d * math.cos(myaw), my + d * math.sin(myaw)
        to_messenger = math.atan2(my - hy, mx - hx)
        targets = {str(t): {"angle_off_deg": [], "across_m": []} for t in target_distances_m}
        row: dict = {"position_error_m": [], "depth_error_m": [], "targets": targets}
        for body in bodies:
            world = World.from_scenario(_scenario(map_ref, messenger, (hx, hy, to_messenger), seed))
            arm = pointing_arm(world, "alice", body)
            for turn in turns_deg:
                for t in target_distances_m:
                    case += 1  # each case its own noise
                    world = World.from_scenario(_scenario(map_ref, messenger, (hx, hy, to_messenger), seed + case))
                    heading = to_messenger + math.radians(turn)
                    aim = heading + arm.offset_rad  # she aims the arm's line at a floor point t from her
                    target = (hx + t * math.cos(aim), hy + t * math.sin(aim))
                    world.command_human("alice", body="neutral", heading=arm.heading_to_aim(hx, hy, target))
                    world.step(2.0)
                    world.command_human("alice", body=body)
                    world.step(1.0)
                    info, pose = world.camera_info("messenger"), world.true_pose("messenger")
                    geos, places = [], []
                    for _ in range(frames):
                        world.step(0.1)
                        seen = dict(world.landmarks("messenger", world.render_camera("messenger",
                                                                                     want_truth_depth=True)))
                        pts = seen.get("alice")
                        if pts is None:
                            continue
                        frame = classify_frame(pts, params.classifier, info.width, info.height)
                        if frame.command != "go_to":
                            continue
                        geo = locate(pts, frame, info, pose, params)
                        if math.isfinite(geo.human_x):
                            places.append((geo.human_x, geo.human_y))
                        geos.append(geo)
                    ray = held_ray(geos)
                    if ray is None or not places:
                        continue
                    true_x, true_y, _ = world.true_pose("alice")
                    est = np.median(np.array(places), axis=0)
                    row["position_error_m"].append(float(math.dist(est, (true_x, true_y))))
                    # along the line of sight, positive: placed farther than she stands
                    row["depth_error_m"].append(float(math.dist(est, (mx, my)) - math.dist((true_x, true_y), (mx, my))))
                    origin, direction, _ = ray
                    dx, dy = target[0] - origin[0], target[1] - origin[1]
                    heading_ray = math.atan2(direction[1], direction[0])
                    off = math.remainder(math.atan2(dy, dx) - heading_ray, 2 * math.pi)
                    row["targets"][str(t)]["angle_off_deg"].append(abs(math.degrees(off)))
                    row["targets"][str(t)]["across_m"].append(abs(math.hypot(dx, dy) * math.sin(off)))
        out[str(d)] = row
    return out


def _p(values, q) -> float:
    return float(np.percentile(values, q)) if values else math.nan


def main(argv: list[str] | None = None) -> int:
    p = ArgumentParser(prog="python -m sim_bridge.checks.pointing_geometry", description=__doc__.splitlines()[0])
    p.add_argument("--map", default="builtin:testbed", help="builtin:NAME or a map_server YAML")
    p.add_argument("--frames", type=int, default=10, help="frames per case (10 Hz)")
    p.add_argument("--json", metavar="OUT")
    args = p.parse_args(argv)
    if args.frames < 1:
        p.error("--frames: at least 1")
    table = measure(args.map, args.frames)
    print("human [m]  place error p50/p90/max [m], depth error mean [m]   "
          "target [m]: angle off p50/max [deg], across p50/max [m]")
    for d, row in table.items():
        pe = row["position_error_m"]
        cells = "  ".join(f"{t}: {_p(c['angle_off_deg'], 50):4.1f}/{_p(c['angle_off_deg'], 100):4.1f} deg "
                          f"{_p(c['across_m'], 50):.2f}/{_p(c['across_m'], 100):.2f} m"
                          for t, c in row["targets"].items())
        depth = float(np.mean(row["depth_error_m"]))
        print(f"{d:>9}  {_p(pe, 50):.2f}/{_p(pe, 90):.2f}/{_p(pe, 100):.2f}, {depth:+.2f}          {cells}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"map": args.map, "frames": args.frames, "by_human_distance_m": table,
                       "machine": machine_info()}, fh, indent=1)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
