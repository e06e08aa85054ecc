"""Where a decoded goal's error comes from: each robot's own map pose, their alignment, and the gesture's read.

    python -m sim_bridge.checks.goal_budget --map testbed|FILE --seeds 502,518 [--json OUT]

For each seed, ``waggle trials``' mission of that seed (same placement) runs in-process until the package
robot decodes its first triangle. At the moment the messenger starts to draw it, and again at the decode,
the script reads ground truth from the simulator and compares it with what the robots believed:

* the messenger's map pose (it places the target in the package robot's frame from it);
* the package robot's map pose (the decode turns (r, theta) into a map goal with it: ``observer`` in the
  triangle's trace);
* how far each robot's heading is off the line to the other (the code assumes head-on);
* the goal's error, and the error it would have had with the package robot's true pose (the gesture's read
  alone: drawing, tracking, decoding).

The services are the real ones (the trials' in-process lock-step); the script wraps two of their methods to
take its readings, which changes nothing they do. Ground truth is read by this script only.
"""

from __future__ import annotations

import json
import logging
import math
import sys
import tempfile
from pathlib import Path

from shared.args import ArgumentParser


class _Decoded(BaseException):
    """Raised by the wrapped decode to end the mission at its first triangle (past the lock-step's handler of
    a service's errors, which catches Exception)."""


def _wrap_deg(a: float) -> float:
    return math.degrees(math.remainder(a, 2 * math.pi))


def budget(map_arg: str, seed: int, out_dir: Path, wall_timeout_s: float = 900.0) -> dict:
    """Run mission ``seed`` on ``map_arg`` to its first decoded triangle; the error budget (see the module)."""
    import numpy as np
    import yaml

    from services.dance.service import DanceService
    from services.decode.service import DecodeService
    from sim_bridge.mission.inprocess import run_mission
    from sim_bridge.trials.placement import place_mission
    from sim_bridge.trials.runner import MapContext, map_reference
    from sim_bridge.world import World

    ctx = MapContext(map_reference(map_arg))
    places = place_mission(np.random.default_rng(seed), ctx.static, ctx.clearance, ctx.reachable, ctx.code,
                           ctx.arm_offsets, ctx.stations)
    if places["order"][0] != "go_to":
        return {"seed": seed, "skipped": "its first command is not go_to"}
    out_dir.mkdir(parents=True, exist_ok=True)
    scenario = out_dir / "mission.yaml"
    scenario.write_text(yaml.safe_dump(MapContext.scenario(ctx.map_ref, places, seed), sort_keys=False))
    worlds: list[World] = []
    rec: dict = {"seed": seed, "destination": [round(float(v), 3) for v in places["destination"]]}

    def truth(name: str) -> tuple[float, float, float]:
        return max(worlds, key=lambda w: w.time).true_pose(name)

    world_init, start_drawing, handle = World.__init__, DanceService._start_drawing, DecodeService.handle

    def init(self, *a, **k):
        world_init(self, *a, **k)
        worlds.append(self)

    def drawing(self, now):
        odom = self.last_odom
        if odom is not None and "messenger_true" not in rec:
            rec["messenger_believed"] = self.frame.to_map(odom.x, odom.y, odom.yaw)
            rec["messenger_true"] = truth("messenger")
        start_drawing(self, now)

    def decoded(self, msg):
        goal = handle(self, msg)
        if goal is not None and msg.shape == "triangle":
            t = msg.trace
            rec["package_believed"] = (t.observer_x, t.observer_y, t.observer_yaw)
            rec["package_true"] = truth("package")
            rec["goal"] = (goal.x, goal.y, goal.r_m, goal.theta_rad)
            raise _Decoded
        return goal

    World.__init__, DanceService._start_drawing, DecodeService.handle = init, drawing, decoded
    try:
        run_mission(scenario, out_dir / "run", wall_timeout_s=wall_timeout_s, log_level=logging.WARNING)
    except _Decoded:
        pass
    finally:
        World.__init__, DanceService._start_drawing, DecodeService.handle = world_init, start_drawing, handle
    if "goal" not in rec or "messenger_true" not in rec:
        return {"seed": seed, "skipped": "no triangle decoded"}
    rec.update(error_budget(rec["destination"], rec.pop("messenger_believed"), rec.pop("messenger_true"),
                            rec.pop("package_believed"), rec.pop("package_true"), rec.pop("goal")))
    return rec


def error_budget(destination, messenger_believed, messenger_true, package_believed, package_true, goal) -> dict:
    """The budget's terms (see the module) from the poses (x [m], y [m], yaw [rad]) each robot believed and had,
    and the decoded ``goal`` (x [m], y [m], r [m], theta [rad]).

    >>> b = error_budget((9.0, 0.0), (2.5, 0.0, math.pi), (2.5, 0.0, math.pi), (0.0, 0.0, math.radians(1.0)),
    ...                  (0.0, 0.0, 0.0), (8.9986, 0.1571, 9.0, 0.0))
    >>> b["package_heading_error_deg"], b["goal_error_m"], b["read_error_m"]   # 1 deg of heading: 0.16 m at 9 m
    (1.0, 0.157, 0.0)
    """
    mb, mt, pb, pt = messenger_believed, messenger_true, package_believed, package_true
    gx, gy, r, theta = goal
    dx, dy = destination
    # the gesture's read alone: (r, theta) placed with the package robot's true pose
    read_x, read_y = pt[0] + r * math.cos(pt[2] + theta), pt[1] + r * math.sin(pt[2] + theta)
    return {
        "r_m": round(r, 3), "true_r_m": round(math.dist(pt[:2], (dx, dy)), 3),
        "theta_deg": round(math.degrees(theta), 2),
        "true_theta_deg": round(_wrap_deg(math.atan2(dy - pt[1], dx - pt[0]) - pt[2]), 2),
        "goal_error_m": round(math.dist((gx, gy), (dx, dy)), 3),
        "read_error_m": round(math.dist((read_x, read_y), (dx, dy)), 3),
        "messenger_pose_error_m": round(math.dist(mb[:2], mt[:2]), 3),
        "messenger_heading_error_deg": round(_wrap_deg(mb[2] - mt[2]), 2),
        "package_pose_error_m": round(math.dist(pb[:2], pt[:2]), 3),
        "package_heading_error_deg": round(_wrap_deg(pb[2] - pt[2]), 2),
        # at the decode: the package robot's heading off the line to the messenger where it drew
        "package_off_line_deg": round(_wrap_deg(math.atan2(mt[1] - pt[1], mt[0] - pt[0]) - pt[2]), 2),
        "messenger_off_line_deg": round(_wrap_deg(math.atan2(pt[1] - mt[1], pt[0] - mt[0]) - mt[2]), 2),
    }


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="python -m sim_bridge.checks.goal_budget", description=__doc__.split("\n")[0])
    parser.add_argument("--map", default="testbed", help="testbed or a ROS map_server YAML")
    parser.add_argument("--seeds", required=True, help="comma-separated mission seeds (waggle trials' placement)")
    parser.add_argument("--json", default=None, help="write the records here")
    args = parser.parse_args(argv)
    try:
        seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
    except ValueError:
        parser.error(f"--seeds {args.seeds}: expected comma-separated integers")
    from shared.machine import machine_info

    records = []
    with tempfile.TemporaryDirectory(prefix="goal_budget_") as tmp:
        for seed in seeds:
            rec = budget(args.map, seed, Path(tmp) / f"mission_{seed}")
            records.append(rec)
            print(json.dumps(rec), flush=True)
    if args.json:
        out = {"command": "python -m sim_bridge.checks.goal_budget " + " ".join(sys.argv[1:] if argv is None else argv),
               "map": args.map, "machine": machine_info(), "missions": records}
        Path(args.json).write_text(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
