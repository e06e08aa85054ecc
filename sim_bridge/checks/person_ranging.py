"""How far the package robot reads a person it follows: box-size ranging against the depth track's reading.

    python -m sim_bridge.checks.person_ranging [--frames 4] [--seed 1] [--json OUT]

The package robot's camera (0.9 m up, tilted 15 deg down) cuts off a standing person's head at every distance
it follows her from (the testbed's default person, 1.75 m; 1.8-4 m away), so the box's top edge is not her
top. The builtin detector's box does not always touch the image's top edge either, and then
:func:`shared.box_ranging.box_range_bearing` ranges her by her height and reads her far; when it does touch,
the box's bottom edge on the floor reads her near, since the detector's box reaches below her feet. This renders
her in the testbed (facing the robot and turned 30 deg, walking pose), runs the builtin detector, and compares
with the true centre-to-centre distance:

* ``box``: :func:`~shared.box_ranging.box_range_bearing` on the detector's box, as the plan service's fallback;
* ``depth``: the track service's reading of that box (:func:`services.track.depth.box_depth` and
  :func:`services.track.ground.ground_measurement` with the person's depth offset), what following uses now.

Prints the error per distance and both methods' bias and RMSE, and writes them as JSON with the machine.
"""

from __future__ import annotations

import json
import math
import sys

import numpy as np

from shared.args import ArgumentParser

DISTANCES_M = (1.8, 2.1, 2.4, 2.7, 3.0, 3.3, 3.6, 4.0)
TURNS_DEG = (0.0, 30.0)  # her front, off the line to the robot


def measure(frames: int = 4, seed: int = 1) -> dict:
    """Per distance and turn, the box and depth ranges' errors [m] (see the module docstring)."""
    from services.detect.backends import BuiltinDetector
    from services.track.depth import DepthParams, DepthUnavailable, box_depth
    from services.track.ground import GroundParams, ground_measurement
    from shared.bodies import PERSON
    from shared.box_ranging import box_range_bearing
    from sim_bridge.world import World

    detector = BuiltinDetector(threads=1)
    rng = np.random.default_rng(seed)
    ground = GroundParams()
    rows = []
    for distance in DISTANCES_M:
        for turn in TURNS_DEG:
            scenario = {"name": "person-ranging", "seed": int(rng.integers(1 << 30)), "map": "builtin:testbed",
                        "robots": [{"name": "package", "kind": "package", "pose": [4.0, 3.0, 0.0]}],
                        "humans": [{"name": "alice", "pose": [4.0 + distance, 3.0, 180.0 - turn], "body": "neutral",
                                    "shirt": [200, 60, 40]}]}
            world = World.from_scenario(scenario)
            info = world.camera_info("package")
            (rx, ry, _), (hx, hy, _) = world.true_pose("package"), world.true_pose("alice")
            truth = math.hypot(hx - rx, hy - ry)
            row = {"distance_m": distance, "turn_deg": turn, "box_error_m": [], "box_method": [], "depth_error_m": []}
            for _ in range(frames):
                world.step(0.1)
                frame = world.render_camera("package")
                boxes = [b for b in detector.detect(frame.rgb) if b.label == "person"]
                if not boxes:
                    continue
                b = max(boxes, key=lambda b: b.score)
                where = box_range_bearing(b, info, PERSON.height_m, PERSON.near_surface_m, PERSON.box_width_m)
                if math.isfinite(where.range_m):
                    row["box_error_m"].append(round(where.range_m - truth, 4))
                    row["box_method"].append(where.method)
                try:
                    est = box_depth(frame.depth_mm, (b.x1, b.y1, b.x2, b.y2), DepthParams())
                    m = ground_measurement(est.u_px, est.v_px, est.z_m, info, ground.radius_for("person"), ground)
                except (DepthUnavailable, ValueError):
                    continue
                row["depth_error_m"].append(round(float(math.hypot(m.x_m, m.y_m)) - truth, 4))
            rows.append(row)
            box = np.median(row["box_error_m"]) if row["box_error_m"] else math.nan
            dep = np.median(row["depth_error_m"]) if row["depth_error_m"] else math.nan
            methods = "/".join(sorted(set(row["box_method"])))
            print(f"{distance:.1f} m, turned {turn:2.0f} deg: box {box:+.2f} m ({methods}), depth {dep:+.2f} m",
                  flush=True)
    summary = {}
    for name in ("box_error_m", "depth_error_m"):
        v = np.array([e for r in rows for e in r[name]], dtype=float)
        summary[name] = ({"n": int(v.size), "bias": round(float(v.mean()), 4),
                          "rmse": round(float(math.sqrt(np.mean(v ** 2))), 4),
                          "worst": round(float(np.abs(v).max()), 4)} if v.size else {"n": 0})
    return {"rows": rows, "summary": summary}


def main(argv: list[str] | None = None) -> int:
    from shared.machine import machine_info

    parser = ArgumentParser(description="person ranging from the package robot's camera: box size vs depth")
    parser.add_argument("--frames", type=int, default=4, help="frames per spot")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--json", default=None, metavar="OUT", help="write the table here")
    args = parser.parse_args(argv)
    result = measure(args.frames, args.seed)
    for name, s in result["summary"].items():
        if s["n"]:
            print(f"{name[:-8]:>5}: n={s['n']:3d}  bias {s['bias']:+.3f} m  RMSE {s['rmse']:.3f} m  "
                  f"worst {s['worst']:.3f} m")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({**result, "machine": machine_info()}, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
