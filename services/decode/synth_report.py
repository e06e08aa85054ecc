"""Figures for the gesture notes, measured on simulated traces (:mod:`services.classify.synthetic`).

``python -m services.decode.synth_report [--seed N] [--per-shape N]`` prints:

1. the classifiers on perfect shapes at every 15° of rotation, three scales
   and three start points (robust vs the paper's bands);
2. the classifiers on simulated messenger traces at noise levels 0–1.5× the
   default (drift, range² depth noise, dropouts, outliers);
3. the robust features per class at the default noise (mean ± std);
4. the decoder on the paper's 64-case grid (16 directions × 4 speeds) at
   noise off / 0.5× / 1×: θ error of the paper's estimator (eqs. 8–9) vs the
   trajectory fit, and r error of the motion-fit duration, as true RMSE and
   in the paper's (1/N)·sqrt(Σe²) form.

Sections 1–4 are not the simulator evaluation (``waggle eval``): those traces
come from the synthetic model, not from rendered RGB-D through detect and
track. Section 5 reads traces recorded from the simulator pipeline
(``python -m sim_bridge.checks.decode_capture_sim``, stored in tests/data/traces/sim).
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from services.classify.classifier import classify, classify_paper, load_config
from services.classify.features import prepare_contour, resample_closed
from services.classify.synthetic import NoiseModel, synth_trace
from services.decode.decoder import DecodeError, DecodeParams, decode_arrays, theta_paper
from shared import equations
from shared.args import ArgumentParser
from shared.gesture_code import GestureCode
from shared.vocabulary import SHAPES

#: the triangle-fit decoder this report studies (the decoder's default is the paper's eqs. 8-9)
FIT = DecodeParams(theta_method="fit", duration_method="motion")

SPEEDS = (0.05, 0.08, 0.1, 0.2)


def _perfect(shape: str, rot_deg: float, scale: float, start: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if shape == "triangle":
        pts = resample_closed(np.array([[0, 0], [1, 0], [0.5, math.sqrt(3) / 2]]), 240)
    elif shape == "square":
        pts = resample_closed(np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float), 240)
    else:
        s = np.linspace(0, 2 * np.pi, 240, endpoint=False)
        pts = 0.5 * np.column_stack([np.cos(s), np.sin(s)])
    pts = np.roll(pts - pts.mean(axis=0), -int(start * 240), axis=0)
    pts = np.vstack([pts, pts[:1]])
    a = math.radians(rot_deg)
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    pts = pts @ rot.T * scale + np.array([2.5, 0.0])
    return np.linspace(0, 30, pts.shape[0]), pts[:, 0], pts[:, 1]


def report(seed: int, per_shape: int, out=sys.stdout) -> None:
    cfg = load_config()
    w = out.write
    w("== 1. perfect shapes, every 15 deg x scales 0.3/0.4/0.8 m x 3 start points ==\n")
    for shape in SHAPES:
        rob = pap = n = 0
        ext = []
        for rot in range(0, 360, 15):
            for scale in (0.3, 0.4, 0.8):
                for start in (0.0, 0.37, 0.81):
                    t, x, y = _perfect(shape, rot, scale, start)
                    rob += classify(t, x, y, cfg).shape == shape
                    pap += classify_paper(t, x, y, cfg.paper).shape == shape
                    ext.append(equations.axis_aligned_extent(x, y))
                    n += 1
        w(f"{shape:9s} robust {rob / n:.3f}  paper {pap / n:.3f}  axis-aligned extent {min(ext):.3f}..{max(ext):.3f}\n")

    w(f"\n== 2. simulated messenger traces ({per_shape} per shape and level, speeds 0.05-0.2, range 1.5-4 m) ==\n")
    rng = np.random.default_rng(seed)
    feats: dict[str, list] = {s: [] for s in SHAPES}
    for level in (0.0, 0.5, 1.0, 1.5):
        noise = NoiseModel().scaled(level) if level else NoiseModel.off()
        rob = {s: 0 for s in SHAPES}
        pap = {s: 0 for s in SHAPES}
        unknown = wrong = 0
        for shape in SHAPES:
            for _ in range(per_shape):
                tr = synth_trace(shape, rng, noise=noise, speed_m_s=float(rng.choice(SPEEDS)))
                r = classify(tr.t, tr.x, tr.y, cfg)
                rob[shape] += r.shape == shape
                unknown += r.shape == "unknown"
                wrong += r.shape not in (shape, "unknown")
                pap[shape] += classify_paper(tr.t, tr.x, tr.y, cfg.paper).shape == shape
                if level == 1.0 and r.features:
                    contour = prepare_contour(tr.t, tr.x, tr.y, cfg.robust.prep)
                    area = equations.shoelace_area(contour[:, 0], contour[:, 1])
                    perim = float(np.sum(np.hypot(*np.diff(np.vstack([contour, contour[:1]]), axis=0).T)))
                    feats[shape].append([r.features[k] for k in cfg.robust.features]
                                        + [4 * math.pi * area / perim**2, r.features["corners"]])
        n = per_shape * len(SHAPES)
        w(f"noise x{level:<3g} robust {sum(rob.values()) / n:.3f} (wrong {wrong / n:.3f}, unknown {unknown / n:.3f}) "
          f"per shape {', '.join(f'{s} {rob[s] / per_shape:.2f}' for s in SHAPES)} | "
          f"paper {sum(pap.values()) / n:.3f} per shape {', '.join(f'{s} {pap[s] / per_shape:.2f}' for s in SHAPES)}\n")

    w("\n== 3. robust features at the default noise (mean +- std; hull-based, plus two rejected variants) ==\n")
    names = [*cfg.robust.features, "raw circularity", "corners"]
    w("          " + "  ".join(f"{k:>15s}" for k in names) + "\n")
    corner_right = 0
    for shape in SHAPES:
        a = np.array(feats[shape])
        w(f"{shape:9s} " + "  ".join(f"{m:7.3f} +- {s:5.3f}" for m, s in zip(a.mean(0), a.std(0), strict=True)) + "\n")
        guess = np.where(a[:, -1] == 3, "triangle", np.where(a[:, -1] == 4, "square", "circle"))
        corner_right += int(np.sum(guess == shape))
    w("(perfect shapes: triangle 0.500/0.605/1.000, square 1.000/0.785/0.500, circle 0.785/1.000/0.413; "
      "raw circularity is 4piA/P^2 of the contour itself, not its hull)\n")
    w(f"corner count alone (3 -> triangle, 4 -> square, else circle): accuracy "
      f"{corner_right / max(1, sum(len(v) for v in feats.values())):.3f}\n")

    w("\n== 4. decoder on the 64-case grid (16 directions in -150..150 deg x 4 speeds), paper code k = 0.278 ==\n")
    code = GestureCode()
    thetas = np.radians(np.linspace(-150, 150, 16))
    for level in (0.0, 0.5, 1.0):
        noise = NoiseModel().scaled(level) if level else NoiseModel.off()
        rng = np.random.default_rng(seed + 17)
        e_fit, e_corner, e_pap, e_r, e_d, fails = [], [], [], [], [], 0
        t0 = time.perf_counter()
        for v in SPEEDS:
            for th in thetas:
                tr = synth_trace("triangle", rng, noise=noise, theta_rad=float(th), speed_m_s=v)
                r_true = code.decode(tr.duration_s)
                try:
                    d = decode_arrays(tr.t, tr.x, tr.y, tr.t[0], tr.t[-1], code, observer_x=0.0, observer_y=0.0,
                                      observer_yaw=0.0)
                except DecodeError:
                    fails += 1
                    continue
                e_fit.append(float(equations.angle_errors_deg(d.theta_rad, th)))
                dc = decode_arrays(tr.t, tr.x, tr.y, tr.t[0], tr.t[-1], code, replace(FIT, vertex_from="fit"))
                e_corner.append(float(equations.angle_errors_deg(dc.theta_rad, th)))
                e_pap.append(float(equations.angle_errors_deg(theta_paper(tr.x, tr.y), th)))
                e_r.append(d.r_m - r_true)
                gx, gy = equations.polar_to_map(r_true, float(th), 0.0, 0.0, 0.0)
                e_d.append(math.hypot(d.goal_x - gx, d.goal_y - gy))
        per = (time.perf_counter() - t0) / max(1, len(e_fit))
        w(f"noise x{level:<3g} theta RMSE: paper {equations.rmse(e_pap):.3f} deg, fit {equations.rmse(e_fit):.3f} deg "
          f"(vertex from the fit: {equations.rmse(e_corner):.3f}) | "
          f"r RMSE {equations.rmse(e_r):.3f} m | d RMSE {equations.rmse(e_d):.3f} m | paper form (1/N)sqrt(sum e^2): "
          f"theta fit {equations.paper_form_error(e_fit):.3f} deg, r {equations.paper_form_error(e_r):.4f} m, "
          f"d {equations.paper_form_error(e_d):.4f} m | failures {fails} | {per * 1000:.0f} ms/case incl. generation\n")


def report_recorded(directory: Path, out=sys.stdout) -> None:
    """Section 5: traces recorded from the simulator pipeline (``sim_bridge.checks.decode_capture_sim``)."""
    import json

    from services.classify.trace_io import read_trace

    cfg = load_config()
    code = GestureCode()
    files = sorted(directory.glob("*.csv"))
    w = out.write
    w(f"\n== 5. {len(files)} traces recorded from the simulator pipeline ({directory}) ==\n")
    right = {"robust": 0, "paper": 0}
    variants = (("fit (vertex from the ends)", FIT),
                ("fit (vertex from the trajectory fit)", replace(FIT, vertex_from="fit")),
                ("fit (vertex and centroid from the side lines)", replace(FIT, vertex_from="lines")),
                ("fit (ends, mean shift 0.03 m onto the dwell)", replace(FIT, vertex_radius_m=0.03)))
    e = {name: [] for name, _ in variants}
    e["paper eqs. 8-9"] = []
    e_t = {"motion": [], "segment": []}
    for path in files:
        meta = json.loads(path.with_suffix(".json").read_text())
        t, x, y = read_trace(path)
        right["robust"] += classify(t, x, y, cfg).shape == meta["shape"]
        right["paper"] += classify_paper(t, x, y, cfg.paper).shape == meta["shape"]
        if meta["shape"] != "triangle" or "t_start" not in meta:
            continue
        th = math.radians(meta["theta_deg"])
        eq1 = float(equations.triangle_duration_s(meta["speed_m_s"]))
        for name, dp in variants:
            d = decode_arrays(t, x, y, meta["t_start"], meta["t_end"], code, dp)
            e[name].append(float(equations.angle_errors_deg(d.theta_rad, th)))
            if dp == FIT:
                e_t["motion"].append(d.duration_s - eq1)
        e["paper eqs. 8-9"].append(float(equations.angle_errors_deg(theta_paper(x, y), th)))
        e_t["segment"].append(meta["t_end"] - meta["t_start"] - eq1)
    n = max(1, len(files))
    w(f"shape accuracy: robust {right['robust'] / n:.3f}, paper bands {right['paper'] / n:.3f} ({len(files)} traces)\n")
    for name, errs in e.items():
        w(f"theta RMSE vs intended, {name}: {equations.rmse(errs):.3f} deg "
          f"(mean {np.mean(errs):+.3f}, n={len(errs)})\n")
    for name, errs in e_t.items():
        w(f"T - eq. 1, {name}: RMS {equations.rmse(errs):.3f} s (mean {np.mean(errs):+.3f}) -> "
          f"r error k*dT {code.k_m_s * equations.rmse(errs):.3f} m\n")


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="python -m services.decode.synth_report", description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--per-shape", type=int, default=60)
    parser.add_argument("--recorded", type=Path,
                        default=Path(__file__).resolve().parents[2] / "tests" / "data" / "traces" / "sim",
                        help="directory of traces recorded from the simulator (section 5)")
    parser.add_argument("--only-recorded", action="store_true", help="print section 5 only")
    args = parser.parse_args(argv)
    if not args.only_recorded:
        report(args.seed, args.per_shape)
    if args.recorded.is_dir():
        report_recorded(args.recorded)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
