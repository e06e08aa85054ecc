"""From how far turned away is a pointing person read? The messenger's rendered view, her own body occluding.

    python -m sim_bridge.checks.pointing_view [--scenario FILE] [--frames 20] [--json OUT]

In the scenario (default: the demo's), the human turns from facing the messenger by -90..90 deg in 15 deg
steps and holds each pointing pose; every frame of the messenger's camera (its rendered depth for the
occlusion test, the scenario's landmark noise) is classified by the pose service's own
:func:`~services.pose.vocabulary.classify_frame`. Prints, per arm and turn, the fraction of frames read as
go_to; the trials' placement keeps her turn within the span where it is read
(:attr:`sim_bridge.trials.placement.PlacementParams.max_turn_from_messenger_deg`).
"""

from __future__ import annotations

import json
import math
import sys

from services.pose.vocabulary import ClassifierParams, classify_frame
from shared.args import ArgumentParser
from shared.machine import machine_info

DEFAULT_SCENARIO = "sim_bridge/scenarios/mission.yaml"


def read_fractions(scenario: str, frames: int = 20, human: str = "alice", robot: str = "messenger",
                   turns_deg=range(-90, 91, 15), bodies=("point_left", "point_right")) -> dict[str, dict[int, float]]:
    """Per pointing body and turn [deg] (positive: to her left), the fraction of frames read as go_to."""
    from sim_bridge.world import World

    world = World.from_scenario(scenario, seed=3)
    info = world.camera_info(robot)
    mx, my, _ = world.true_pose(robot)
    hx, hy, _ = world.true_pose(human)
    to_robot = math.atan2(my - hy, mx - hx)
    out: dict[str, dict[int, float]] = {}
    for body in bodies:
        out[body] = {}
        for turn in turns_deg:
            world.command_human(human, body="neutral", heading=to_robot + math.radians(turn))
            world.step(2.5)
            world.command_human(human, body=body)
            world.step(1.0)
            read = 0
            for _ in range(frames):
                world.step(0.1)
                seen = dict(world.landmarks(robot, world.render_camera(robot, want_truth_depth=True)))
                pts = seen.get(human)
                read += pts is not None and classify_frame(pts, ClassifierParams(), info.width,
                                                           info.height).label == "go_to"
            out[body][int(turn)] = read / frames
    return out


def main(argv: list[str] | None = None) -> int:
    p = ArgumentParser(prog="python -m sim_bridge.checks.pointing_view", description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default=DEFAULT_SCENARIO)
    p.add_argument("--frames", type=int, default=20, help="frames per turn (10 Hz)")
    p.add_argument("--json", metavar="OUT")
    args = p.parse_args(argv)
    if args.frames < 1:
        p.error("--frames: at least 1")
    fractions = read_fractions(args.scenario, args.frames)
    for body, row in fractions.items():
        print(f"{body:12s} " + " ".join(f"{t:+4d}:{f:4.2f}" for t, f in row.items()))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"scenario": args.scenario, "frames": args.frames, "read_fraction": fractions,
                       "machine": machine_info()}, fh, indent=1)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
