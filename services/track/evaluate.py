"""Accuracy of gesture timing: eq. 1's T recovered by the segmenter on many simulated triangles.

``python -m services.track.evaluate [--trials N] [--distance M ...] [--noise-scale S]``
(box depth on the simulator's rendered frames: ``python -m sim_bridge.checks.track_depth_report``)

For each of the paper's speeds (0.05, 0.08, 0.1, 0.2 m/s) and each observer
distance, it simulates ``--trials`` triangles with the paper's profile (a
random alignment turn at 15°/s, three 0.4 m sides, 120° corner turns at
30°/s), with the messenger's stillness convention of
:mod:`services.track.segment`, samples them at 30 Hz with a random phase,
adds measurement noise (depth: the D435 model RMS(z) = z² s/(f b) at that
distance times ``--noise-scale``; across: 2 px of box jitter), runs the
Kalman filter and the segmenter, and prints the error of T against eq. 1.

The per-frame noise is the per-pixel RMS of the camera model, which is
pessimistic for a median over hundreds of pixels (the real sensor's noise
is spatially correlated, so it does not average away fully either).
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from services.track.depth import d435_depth_rms_m
from services.track.kalman import TargetTracker
from services.track.segment import SegmentParams, segment_track
from services.track.simulate import sample_motion, triangle_phases
from shared.args import ArgumentParser

SPEEDS = (0.05, 0.08, 0.1, 0.2)
FOCAL_PX = 466.0  # 640 px wide at 69° horizontal field of view
#: The paper's profile changes speed instantly: no ramp correction (the defaults fit services/dance's ramps).
IDEAL = SegmentParams(accel_m_s2=math.inf, decel_m_s2=math.inf)


def one_trial(v_m_s: float, distance_m: float, rng: np.random.Generator, noise_scale: float = 1.0) -> float:
    """Signed error [s] of the segmented T for one simulated triangle (NaN if not exactly one gesture)."""
    align = math.radians(rng.uniform(-150.0, 150.0))
    lead_s = max(1.0, 7.0 - abs(align) / math.radians(15.0))
    phases, (t0, t1) = triangle_phases(v_m_s, align_rad=align, lead_still_s=lead_s, tail_still_s=4.0)
    t = np.arange(rng.uniform(0.0, 1.0 / 30.0), sum(p.duration_s for p in phases), 1.0 / 30.0)
    bearing = rng.uniform(-0.4, 0.4)
    x0, y0 = distance_m * math.cos(bearing), distance_m * math.sin(bearing)
    truth = sample_motion(phases, t, x0=x0, y0=y0, yaw0=bearing + math.pi)[:, :2]
    sz = noise_scale * float(d435_depth_rms_m(distance_m, FOCAL_PX))
    sl = 2.0 * distance_m / FOCAL_PX
    c, s = math.cos(bearing), math.sin(bearing)
    rot = np.array([[c, -s], [s, c]])
    r = rot @ np.diag([sz**2, sl**2]) @ rot.T
    meas = truth + rng.multivariate_normal(np.zeros(2), r, size=t.size)
    trk = TargetTracker()
    est = np.array([[st.x, st.y] for st in (trk.step(ti, zi, r) for ti, zi in zip(t, meas, strict=True))])
    gestures = segment_track(t, est[:, 0], est[:, 1], measured_x=meas[:, 0], measured_y=meas[:, 1],
                             measured_cov=[r] * t.size, params=IDEAL)
    if len(gestures) != 1:
        return math.nan
    return gestures[0].duration_s - (t1 - t0)


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="python -m services.track.evaluate", description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=20, help="triangles per speed and distance (default 20)")
    parser.add_argument("--distance", type=float, nargs="+", default=[1.5, 2.0, 3.0], help="observer distances [m]")
    parser.add_argument("--noise-scale", type=float, default=1.0, help="multiplier on the D435 depth noise")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--depth", action="store_true", help=argparse.SUPPRESS)  # moved: see below
    args = parser.parse_args(argv)
    if args.depth:  # the rendered-frame report needs the simulator, so it lives beside it now
        print("python -m services.track.evaluate: --depth moved to python -m sim_bridge.checks.track_depth_report",
              file=sys.stderr)
        return 2
    if args.trials < 1 or any(not 0.3 <= d <= 8.0 for d in args.distance) or args.noise_scale < 0:
        parser.error("need --trials >= 1, distances in [0.3, 8] m and --noise-scale >= 0")
    rng = np.random.default_rng(args.seed)
    print(f"T error against eq. 1, {args.trials} triangles per cell, noise x{args.noise_scale:g} "
          f"(D435 depth RMS at f = {FOCAL_PX:.0f} px)")
    print(f"{'distance':>9} {'v [m/s]':>8} {'T [s]':>6} {'median|e|':>10} {'p95|e|':>8} {'max|e|':>8} "
          f"{'<=0.1 s':>8} {'missed':>7}")
    for d in args.distance:
        for v in SPEEDS:
            errs = np.array([one_trial(v, d, rng, args.noise_scale) for _ in range(args.trials)])
            ok = errs[np.isfinite(errs)]
            a = np.abs(ok)
            t_true = 3 * 0.4 / v + 12.0
            if a.size:
                print(f"{d:>8.1f}m {v:>8.2f} {t_true:>6.1f} {np.median(a):>10.3f} {np.percentile(a, 95):>8.3f} "
                      f"{a.max():>8.3f} {np.mean(a <= 0.1) * 100:>7.0f}% {errs.size - ok.size:>7d}", flush=True)
            else:
                print(f"{d:>8.1f}m {v:>8.2f} {t_true:>6.1f} {'-':>10} {'-':>8} {'-':>8} {'-':>8} {errs.size:>7d}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
