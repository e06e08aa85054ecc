"""Check the messenger's triangles in the pymunk world (noisy odometry, TurtleBot3 limits), no cameras.

``python -m sim_bridge.checks.dance_sim_check [--control-hz 60] [--seed 0]`` drives :class:`DanceController`
in :class:`sim_bridge.world.World` (the ``waggle eval`` scenario: observer and messenger 2.5 m apart,
head-on) for 6 directions × 2 speeds and prints, per case and as RMS, the direction of the triangle
*really drawn* (true poses, observer frame; :func:`services.decode.decoder.fit_triangle`) against the
intended θ, and the controller's T (first side to end of the last corner turn) against eq. 1.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from services.dance.controller import DanceController, DanceParams, plan_shape
from services.decode.decoder import fit_triangle
from shared import equations
from shared.args import ArgumentParser


def run(control_hz: float, seed: int, params: DanceParams | None = None, out=sys.stdout) -> tuple[float, float]:
    from sim_bridge.evaluation import OBSERVER_POSE, Case, EvalParams, scenario_for
    from sim_bridge.world import World

    params = params or DanceParams()
    ox, oy, oyaw = OBSERVER_POSE
    c, s = math.cos(oyaw), math.sin(oyaw)
    e_theta, e_t = [], []
    for v in (0.05, 0.2):
        for th in range(-150, 151, 60):
            case = Case(0, "direction", "triangle", float(th), v, 2.5, True, seed + abs(th) + int(v * 100))
            world = World.from_scenario(scenario_for(case, EvalParams(rate_hz=15.0, control_hz=control_hz)),
                                        seed=case.seed)
            plan = plan_shape("triangle", math.radians(th), v, params)
            ctl = DanceController(plan, params)
            segs = plan.segments
            first = next(i for i, sg in enumerate(segs) if sg.kind == "line")
            last = max(i for i, sg in enumerate(segs) if sg.kind == "turn")
            t1 = t2 = None
            path = []
            while not ctl.done:
                cmd, _ = ctl.step(world.odometry("messenger"), world.time)
                if ctl.index >= first and t1 is None:
                    t1 = world.time
                if ctl.index > last and t2 is None:
                    t2 = world.time
                world.set_cmd_vel("messenger", cmd.linear, cmd.angular)
                world.step(1.0 / control_hz)
                x, y, _ = world.true_pose("messenger")
                path.append((world.time, c * (x - ox) + s * (y - oy), -s * (x - ox) + c * (y - oy)))
            p = np.array(path)
            fit = fit_triangle(p[:, 0], p[:, 1], p[:, 2])
            e_theta.append(float(equations.angle_errors_deg(fit.theta_rad, math.radians(th))))
            e_t.append(t2 - t1 - float(equations.triangle_duration_s(v)))
            out.write(f"v {v:.2f} theta {th:5d} deg: drawn - intended {e_theta[-1]:+6.2f} deg, "
                      f"T - eq.1 {e_t[-1]:+.3f} s, side {fit.side_m:.3f} m\n")
    out.write(f"RMS: drawn theta error {equations.rmse(e_theta):.3f} deg, T error {equations.rmse(e_t):.3f} s "
              f"(control {control_hz:g} Hz)\n")
    return equations.rmse(e_theta), equations.rmse(e_t)


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="python -m sim_bridge.checks.dance_sim_check",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--control-hz", type=float, default=60.0)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    run(args.control_hz, args.seed)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
