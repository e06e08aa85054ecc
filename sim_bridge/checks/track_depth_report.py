"""Robust vs the paper's mean box depth on the simulator's rendered frames: ground error and jitter.

``python -m sim_bridge.checks.track_depth_report`` renders the messenger with
:mod:`sim_bridge.render` (640x480, D435 depth noise) at 1-4 m and three headings, runs
:func:`services.track.depth.box_depth` (robust and mean) and :func:`services.track.ground.ground_measurement`
on its ground-truth box, and prints the mean ground error and the frame-to-frame jitter per method.
(Once ``python -m services.track.evaluate --depth``.)
"""

from __future__ import annotations

import math
import sys

import numpy as np

from services.track.depth import DepthParams, box_depth
from services.track.ground import GroundParams, ground_measurement
from shared.args import ArgumentParser
from shared.camera import intrinsics_from_fov
from sim_bridge import models, render


def depth_report(frames: int = 20) -> int:
    """Print the table (see the module docstring) for ``frames`` renders per pose; returns 0."""
    info = intrinsics_from_fov(640, 480, 69.0, mount_height_m=0.9, tilt_down_rad=math.radians(15.0), has_depth=True)
    renderer = render.Renderer(info, render.RenderParams())
    radius = GroundParams().radius_for("messenger")
    rng = np.random.default_rng(0)
    print(f"messenger on sim_bridge.render frames (640x480, D435 noise), {frames} frames per pose; "
          "ground error = |estimated - true centre|, jitter = frame-to-frame std of the estimate")
    print(f"{'dist':>5} {'lat':>5} {'yaw':>5} | {'robust err':>10} {'jitter':>7} | {'mean err':>8} {'jitter':>7} [m]")
    for distance in (1.0, 2.0, 3.0, 4.0):
        for lateral, yaw in ((0.0, math.pi), (0.3, math.pi / 2), (-0.4, 0.7)):
            faces = models.robot_faces("messenger").transformed(distance, lateral, yaw, obj=1)
            obj = render.DynamicObject("messenger", "m", faces, centre=(distance, lateral, 0.1))
            got = {"robust": [], "mean": []}
            for _ in range(frames):
                frame = renderer.render((0.0, 0.0, 0.0), [obj], rng=rng)
                b = next(b for b in frame.boxes if b.label == "messenger")
                for method in got:
                    est = box_depth(frame.depth_mm, (b.x1, b.y1, b.x2, b.y2), DepthParams(method=method))
                    m = ground_measurement(est.u_px, est.v_px, est.z_m, info, radius)
                    got[method].append((m.x_m, m.y_m))
            cells = []
            for method in ("robust", "mean"):
                xy = np.array(got[method])
                err = float(np.mean(np.hypot(xy[:, 0] - distance, xy[:, 1] - lateral)))
                jitter = float(np.sqrt(np.sum(xy.var(axis=0))))
                cells.append(f"{err:>{10 if method == 'robust' else 8}.4f} {jitter:>7.4f}")
            print(f"{distance:>5.1f} {lateral:>5.1f} {yaw:>5.2f} | {cells[0]} | {cells[1]}", flush=True)
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="python -m sim_bridge.checks.track_depth_report",
                                     description=__doc__.splitlines()[0])
    parser.parse_args(argv)
    return depth_report()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
