"""How well the messenger ranges the package robot it approaches, from its camera's detection boxes.

    python -m sim_bridge.checks.dance_ranging_bench [--frames 5] [--seed 0]

The messenger has no depth camera; its camera sits 0.22 m above the floor. It renders the messenger's view
of the package robot in the simulator at stand-off distances around 2.5 m (several offsets and package
headings), runs the builtin detector, and compares two ways of ranging the box with the true centre-to-centre
distance:

* ``floor``: where the box's bottom edge meets the floor (:func:`services.dance.approach.target_from_box`);
  from a camera this low one pixel of box error moves the range by about 5 cm at 2.5 m;
* ``height``: the box's top and bottom rays spanning the robot's known height, plus its radius
  (:func:`shared.box_ranging.box_range_bearing`), several times less sensitive to box noise, but the
  builtin detector's boxes stop short of the thin mast's top, so it reads long;
* ``height, scaled``: the same with the height the detector's boxes really span
  (``GestureApproachParams.box_height_scale`` times the robot's height; the messenger's default), per frame and
  as the median over ``--frames`` frames at one spot (the approach takes the median once settled).

Prints bias and RMSE [m] per method, and the ratio of detected to true box height that the scale comes from.

``--near`` instead places the messenger 0.7-2.2 m from the package robot (it came up behind the messenger, or
the messenger came out of a turn beside it) and prints what the messenger's ranging
(:func:`services.dance.approach.range_package_robot`) reads there: the detector never marks a box that near as
cut by the image's edge, so the box reads the robot farther than it is, and how near a box may read before the
lidar's nearer returns are believed (``GestureApproachParams.near_box_m``) comes from this table.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from shared.args import ArgumentParser


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description="messenger-to-package-robot ranging from detection boxes")
    parser.add_argument("--frames", type=int, default=5, help="frames per spot (the median is also scored)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--near", action="store_true", help="near spots: what the box reads at 0.7-2.2 m")
    args = parser.parse_args(argv)
    if args.near:
        return near_table(args.frames, args.seed)
    from services.dance.approach import GestureApproachParams, target_from_box
    from services.detect.backends import BuiltinDetector
    from shared.box_ranging import box_range_bearing
    from sim_bridge.world import ROBOT_KINDS

    height_m = GestureApproachParams().target_height_m
    radius_m = ROBOT_KINDS["package"].radius_m  # [m] the box edges are its near surface
    detector = BuiltinDetector(threads=1)
    rng = np.random.default_rng(args.seed)
    scale = GestureApproachParams().box_height_scale
    errors: dict[str, list[float]] = {"floor": [], "height": [], "height, scaled": [], "height, scaled, median": []}
    ratios: list[float] = []
    spots = [(r, lateral, yaw) for r in (2.0, 2.25, 2.5, 2.75) for lateral in (-0.3, 0.0, 0.3) for yaw in (-20, 0, 20)]
    for i, (r, lateral, yaw_deg) in enumerate(spots):
        world = _facing_world(rng, r, lateral, yaw_deg)
        (mx, my, _), (px, py, _) = world.true_pose("messenger"), world.true_pose("package")
        info = world.camera_info("messenger")
        truth = math.hypot(px - mx, py - my)
        per_spot: dict[str, list[float]] = {"floor": [], "height": [], "height, scaled": []}
        for _ in range(args.frames):
            world.step(0.1)
            frame = world.render_camera("messenger")
            boxes = [b for b in detector.detect(frame.rgb) if b.label == "package_robot"]
            if not boxes:
                continue
            b = max(boxes, key=lambda b: b.score * (b.y2 - b.y1))
            truth_boxes = [t for t in frame.boxes if t.label == "package_robot"]
            if truth_boxes and truth_boxes[0].y2 > truth_boxes[0].y1:
                ratios.append((b.y2 - b.y1) / (truth_boxes[0].y2 - truth_boxes[0].y1))
            _, floor = target_from_box(b.x1, b.y1, b.x2, b.y2, info, height_m)
            plain = box_range_bearing(b, info, height_m, near_surface_m=radius_m)
            scaled = box_range_bearing(b, info, height_m * scale, near_surface_m=radius_m)
            for name, value in (("floor", floor), ("height", plain.range_m if plain.method == "height" else None),
                                ("height, scaled", scaled.range_m if scaled.method == "height" else None)):
                if value is not None and math.isfinite(value):
                    per_spot[name].append(value - truth)
                    errors[name].append(value - truth)
        if per_spot["height, scaled"]:
            errors["height, scaled, median"].append(float(np.median(per_spot["height, scaled"])))
        print(f"spot {i + 1}/{len(spots)}: {truth:.2f} m, offset {lateral:+.1f} m, package heading {yaw_deg:+d} deg: "
              + ", ".join(f"{n} {np.median(v):+.2f}" for n, v in per_spot.items() if v), flush=True)
    print(f"\nrange error [m] vs the true centre distance ({len(spots)} spots, {args.frames} frames each):")
    for name, values in errors.items():
        v = np.asarray(values)
        if v.size:
            print(f"  {name:<23} n={v.size:3d}  bias {v.mean():+.3f}  RMSE {math.sqrt(float(np.mean(v ** 2))):.3f}"
                  f"  worst {np.abs(v).max():.3f}")
    if ratios:
        print(f"detector box height / true box height: median {np.median(ratios):.3f} "
              f"(IQR {np.percentile(ratios, 25):.3f}-{np.percentile(ratios, 75):.3f}); "
              f"GestureApproachParams.box_height_scale is {scale}")
    return 0


def _facing_world(rng: np.random.Generator, range_m: float, lateral_m: float, package_yaw_deg: float):
    """The testbed with the package robot at (2.5, 3) heading ``package_yaw_deg`` and the messenger ``range_m``
    ahead along +x and ``lateral_m`` aside, facing it, as the approach leaves it (a fresh scene seed from ``rng``)."""
    from sim_bridge.world import World

    scenario = {"name": "ranging", "seed": int(rng.integers(1 << 30)), "map": "builtin:testbed",
                "robots": [{"name": "package", "kind": "package", "pose": [2.5, 3.0, package_yaw_deg]},
                           {"name": "messenger", "kind": "messenger", "pose": [2.5 + range_m, 3.0 + lateral_m, 180.0]}]}
    world = World.from_scenario(scenario)
    (mx, my, _), (px, py, _) = world.true_pose("messenger"), world.true_pose("package")
    scenario["robots"][1]["pose"][2] = math.degrees(math.atan2(py - my, px - mx))
    return World.from_scenario(scenario)


def near_table(frames: int, seed: int) -> int:
    """The messenger's box range of a package robot 0.7-2.2 m away (see the module's ``--near``)."""
    from services.dance.approach import GestureApproachParams, range_package_robot
    from services.detect.backends import BuiltinDetector

    detector = BuiltinDetector(threads=1)
    rng = np.random.default_rng(seed)
    params = GestureApproachParams()
    print(f"true range [m] -> the messenger's box range [m] (median, min-max over offsets, headings and {frames} "
          f"frames; 'cut' = the box gave no range; GestureApproachParams.near_box_m is {params.near_box_m})")
    for r in (0.7, 0.9, 1.1, 1.4, 1.7, 2.0, 2.2, 2.5):
        read, cut, missed = [], 0, 0
        for lateral in (-0.2, 0.0, 0.2):
            for yaw_deg in (-30, 0, 30):
                world = _facing_world(rng, r, lateral, yaw_deg)
                info = world.camera_info("messenger")
                for _ in range(frames):
                    world.step(0.1)
                    boxes = [b for b in detector.detect(world.render_camera("messenger").rgb)
                             if b.label == "package_robot"]
                    if not boxes:
                        missed += 1
                        continue
                    b = max(boxes, key=lambda b: b.score * (b.y2 - b.y1))
                    _, value = range_package_robot(b.x1, b.y1, b.x2, b.y2, info, params)
                    if value is None:
                        cut += 1
                    else:
                        read.append(value)
        v = np.asarray(read)
        where = f"{np.median(v):.2f} ({v.min():.2f}-{v.max():.2f})" if v.size else "-"
        print(f"  {r:.1f} m -> {where}; {v.size} read, {cut} cut, {missed} not detected", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
