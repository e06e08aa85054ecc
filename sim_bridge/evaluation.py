"""``waggle eval``: the paper's experiment (Table 2) in the simulator, with the whole pipeline in-process.

Per case, one deterministic :class:`~sim_bridge.world.World` (pymunk) holds the
package robot (observer, standing still, localised at its spawn pose) and
the messenger, which stands ``distance_m`` in front of it facing it head-on.
Every control tick (the camera rate, 30 Hz sim time by default):

1. the messenger's shape controller reads the messenger's **noisy odometry**
   and commands a velocity (closed loop on odometry only; see
   :mod:`sim_bridge.eval_messenger`, a temporary adapter until
   ``services/dance`` lands);
2. the world steps;
3. the package robot's camera renders RGB-D (:mod:`sim_bridge.render`, with
   the D435 depth noise model unless noise is off);
4. detect (the builtin ONNX detector; ``--detector truth`` uses the
   renderer's ground-truth boxes instead, clearly labelled in the output),
   then :class:`services.track.pipeline.TrackPipeline` (box depth -> ground
   plane -> Kalman -> gesture segmentation -> GestureTrace);
5. each GestureTrace is classified (:mod:`services.classify`, robust and the
   paper's bands) and decoded (:mod:`services.decode.decoder`, the default
   triangle fit and the paper's eqs. 8-9 estimator) with the paper's code
   ``r = k·T`` (k = 0.278 m/s) unless ``--code full_range``.

Nothing in steps 1-5 reads ground truth (except ``--detector truth``,
which is an option for diagnosis, never the default). Ground truth is read
only afterwards, to score: intended θ and r, the intended map goal, and, as
diagnostics, the triangle the messenger really drew and the time it really
took.

Errors (direction cases): ``e_theta`` = decoded θ − intended θ, wrapped,
degrees; ``e_r`` = decoded r − intended r [m]; ``e_d`` = distance between
decoded and intended map goals [m]. Each is summarised as the true RMSE
sqrt(mean e²) and in the form printed in the paper's eqs. 10-11,
(1/N)·sqrt(Σe²) (:func:`shared.geometry.paper_form_error`), each labelled.

Cases
-----
* 64 direction cases: 16 directions in [−150°, 150°] (20° apart, so ±30° are
  included) × v ∈ {0.05, 0.08, 0.1, 0.2} m/s; intended r = k·T(v) (eq. 1, 7),
  stand-off 2.5 m.
* Shape trials: ``--shape-trials`` (30) per shape (triangle, square,
  circle), random orientation, turning sense, speed (of the four) and
  stand-off distance U(1.5, 4) m.

``--quick`` runs 8 direction cases with the camera at 15 Hz and 4 trials per
shape at 10 Hz (see :func:`build_cases`). The messenger's controller always runs at
``control_hz`` (60 Hz), whatever the camera rate.

Camera: 424x240 at 30 Hz by default, a RealSense D435 mode (the depth
noise model uses that mode's focal length, so it is noisier per pixel than
640x480). The builtin detector's input is 320x256, so a 640x480 frame would
be shrunk further than a 424x240 one before detection; 424x240 costs about
half the CPU of 640x480 per frame and gave the same errors on a 6-case check
(``--camera 640x480`` to rerun it).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import multiprocessing
import os
import sys
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from shared import geometry
from shared.gesture_code import GestureCode

SPEEDS = (0.05, 0.08, 0.1, 0.2)  # [m/s] the paper's
DIRECTIONS_DEG = tuple(float(d) for d in np.linspace(-150.0, 150.0, 16))  # 20° apart: includes ±30°
SHAPES = ("triangle", "square", "circle")
#: direction/distance estimators scored: the paper's eqs. 8-9 + segmenter T (the decoder's default), the triangle
#: fit, and a candidate
ESTIMATORS = ("fit", "paper", "vertices")
DEFAULT_ESTIMATOR = "paper"
ESTIMATOR_TEXT = {"fit": "triangle fit (ends median, area centroid) and motion-timed T",
                  "paper": "decoder default: the paper's eqs. 8-9 (5+5 end points, point mean) and the segmenter's T",
                  "vertices": "candidate: theta from the three fitted corners, T as the fit"}
PAPER_TABLE2 = {  # constants quoted from the paper (Table 2, simulation column): NOT results
    "per_speed": {"0.05": (5.295, 0.391), "0.08": (6.378, 0.371), "0.1": (7.621, 0.343), "0.2": (8.542, 0.292)},
    "average": (6.959, 0.349),
    "e_r_sim": "~0", "e_r_exp_m": 1.006,
    "shape_accuracy_sim": 0.90, "shape_accuracy_exp": 0.933,
}
TARGETS = {"shape_accuracy": 0.99, "theta_deg": 2.5, "r_m": 0.10, "d_m": 0.30}
OBSERVER_POSE = (3.0, 3.0, 0.0)  # package robot in the builtin testbed: x [m], y [m], yaw [rad]


@dataclass(frozen=True)
class EvalParams:
    """Settings of one evaluation run (units in the names)."""

    noise: str = "default"  # "default" | "off": sensor (depth/RGB) and odometry noise
    detector: str = "builtin"  # "builtin" (ONNX) | "truth" (renderer ground-truth boxes; diagnosis only)
    rate_hz: float = 30.0  # [Hz] camera rate, sim time
    control_hz: float = 60.0  # [Hz] messenger control rate (a multiple of rate_hz is best), sim time
    width: int = 424  # [px] package robot camera: a D435 mode, and the builtin detector's input is 320x256
    height: int = 240  # [px]
    code: str = "paper"  # gesture distance code
    standoff_m: float = 2.5  # [m] direction cases
    max_wait_s: float = 15.0  # [s] after the drawing ends, wait this long for a gesture
    model: str | None = None  # builtin detector override (.onnx path)

    def __post_init__(self) -> None:
        if self.noise not in ("default", "off"):
            raise ValueError(f"noise must be default or off, not {self.noise!r}")
        if self.detector not in ("builtin", "truth"):
            raise ValueError(f"detector must be builtin or truth, not {self.detector!r}")
        if not 5.0 <= self.rate_hz <= 60.0:
            raise ValueError("rate_hz must lie in [5, 60]")


@dataclass(frozen=True)
class Case:
    """One trial."""

    index: int
    kind: str  # "direction" | "shape"
    shape: str
    theta_deg: float  # triangle: direction (observer frame); square/circle: first heading offset
    speed_m_s: float  # [m/s]
    distance_m: float  # [m] stand-off
    ccw: bool  # square/circle turning sense (triangle: from the plan)
    seed: int


# --------------------------------------------------------------------------
# The grid
# --------------------------------------------------------------------------


def build_cases(seed: int = 0, quick: bool = False, shape_trials: int = 30, standoff_m: float = 2.5,
                directions_deg: tuple[float, ...] | None = None, speeds: tuple[float, ...] | None = None) -> list[Case]:
    """The direction cases then the shape trials, each with its own seed derived from ``seed``.

    ``quick``: directions (−150, −30, 30, 90) × speeds (0.1, 0.2) and ``shape_trials`` (default 4 there)
    per shape at 0.2 m/s.
    """
    if directions_deg is None:
        directions_deg = (-150.0, -30.0, 30.0, 90.0) if quick else DIRECTIONS_DEG
    if speeds is None:
        speeds = (0.1, 0.2) if quick else SPEEDS
    seeds = np.random.SeedSequence([int(seed), 20221]).generate_state(4096)
    cases: list[Case] = []
    for v in speeds:
        for d in directions_deg:
            i = len(cases)
            cases.append(Case(i, "direction", "triangle", float(d), float(v), float(standoff_m), True, int(seeds[i])))
    rng = np.random.default_rng([int(seed), 7])
    for _ in range(shape_trials):
        for shape in SHAPES:
            i = len(cases)
            theta = float(rng.uniform(-180.0, 180.0))
            v = 0.2 if quick else float(rng.choice(SPEEDS))
            dist = float(rng.uniform(1.5, 4.0))
            ccw = bool(rng.random() < 0.5)
            cases.append(Case(i, "shape", shape, theta, v, dist, ccw, int(seeds[i % 4096])))
    return cases


def scenario_for(case: Case, params: EvalParams) -> dict[str, Any]:
    """The world of one case: observer and messenger in the builtin testbed."""
    ox, oy, oyaw = OBSERVER_POSE
    mx, my = ox + case.distance_m * math.cos(oyaw), oy + case.distance_m * math.sin(oyaw)
    sc: dict[str, Any] = {
        "name": f"eval-{case.index}",
        "seed": int(case.seed % (2**31)),
        "map": "builtin:testbed",
        "physics_hz": 4.0 * _control_hz(params),  # whole physics steps per control tick
        "robots": [
            {"name": "package", "kind": "package", "pose": [ox, oy, math.degrees(oyaw)],
             "camera": {"width": params.width, "height": params.height, "rate_hz": params.rate_hz}},
            {"name": "messenger", "kind": "messenger", "pose": [mx, my, math.degrees(oyaw) + 180.0]},
        ],
    }
    if params.noise == "off":
        sc["odometry"] = {"scale_error": 0.0, "heading_drift_deg_per_m": 0.0, "turn_scale_error": 0.0,
                          "slip_std": 0.0, "noise_dist_m_per_sqrt_m": 0.0, "noise_yaw_deg_per_sqrt_m": 0.0,
                          "noise_yaw_deg_per_sqrt_rad": 0.0}
        sc["render"] = {"depth_noise": False, "edge_dropout": 0.0, "rgb_noise_std": 0.0}
    return sc


def _control_hz(params: EvalParams) -> float:
    """The control rate rounded to a whole multiple of the camera rate [Hz]."""
    return params.rate_hz * max(1, round(params.control_hz / params.rate_hz))


def intended(case: Case, code: GestureCode) -> tuple[float, float]:
    """Intended (r [m], θ [rad]) of a direction case: r = code.decode(T(v)) so the messenger drives at v."""
    t = float(geometry.triangle_duration_s(case.speed_m_s))
    return code.decode(t), math.radians(case.theta_deg)


# --------------------------------------------------------------------------
# One case
# --------------------------------------------------------------------------


def _make_detector(params: EvalParams):
    if params.detector == "truth":
        return None
    from services.detect.backends import BuiltinDetector

    return BuiltinDetector(params.model, threads=1)


def _truth_boxes(frame) -> list:
    from shared.messages import Box

    return [Box(label=b.label, score=1.0, x1=float(b.x1), y1=float(b.y1), x2=float(b.x2), y2=float(b.y2))
            for b in frame.boxes]


def _drawn_truth(path: np.ndarray, shape: str) -> dict[str, float]:
    """Diagnostics from the messenger's true path (observer frame): the direction of the drawn triangle."""
    if shape != "triangle" or path.shape[0] < 20:
        return {}
    from services.decode.decoder import DecodeError, fit_triangle

    try:
        fit = fit_triangle(path[:, 0], path[:, 1], path[:, 2])
    except DecodeError:
        return {}
    return {"drawn_theta_deg": math.degrees(fit.theta_rad), "drawn_side_m": fit.side_m}


def theta_from_vertices(t, x, y) -> float:
    """Candidate direction estimator [rad]: start corner minus the mean of the three *fitted* corners.

    :func:`services.decode.decoder.fit_triangle` fits a line through the
    middle of each side and intersects them; its default θ then uses the
    median of the trace's ends (partly samples already driving away along
    the first side) and the contour's area centroid. Here both ends of the
    vector come from the side-line fits, which average hundreds of samples.
    Raises DecodeError like fit_triangle.
    """
    from services.decode.decoder import fit_triangle

    v = fit_triangle(t, x, y).vertices
    c = v.mean(axis=0)
    return math.atan2(v[0, 1] - c[1], v[0, 0] - c[0])


def run_case(case: Case, params: EvalParams, detector=None) -> dict[str, Any]:
    """Run one trial end to end; returns a JSON-able record (deterministic for the case's seed)."""
    from collections import Counter

    from services.classify.classifier import classify, load_config
    from services.dance.controller import DanceController, DanceParams, plan_shape
    from services.decode.decoder import DecodeError, DecodeParams, decode_trace
    from services.track.pipeline import TrackParams, TrackPipeline
    from shared.messages import Detections, Image
    from sim_bridge.world import World

    wall0 = time.perf_counter()
    code = GestureCode(name=params.code)
    world = World.from_scenario(scenario_for(case, params), seed=int(case.seed % (2**31)))
    if detector is None and params.detector != "truth":
        detector = _make_detector(params)
    rejects: Counter[str] = Counter()
    pipe = TrackPipeline(TrackParams(odom_to_map=OBSERVER_POSE), reject=lambda reason, detail: rejects.update([reason]))
    pipe.on_camera_info(world.camera_info("package"))
    dance = DanceParams(square_speed_m_s=case.speed_m_s, circle_speed_m_s=case.speed_m_s)
    plan = plan_shape(case.shape, math.radians(case.theta_deg), case.speed_m_s, dance, ccw=case.ccw)
    drawer = DanceController(plan, dance)
    segs = plan.segments
    first_move = next(i for i, sg in enumerate(segs) if sg.kind in ("line", "arc"))
    last_turn = max(i for i, sg in enumerate(segs) if sg.kind != "still" or sg.phase == "final_hold")
    per_frame = max(1, round(params.control_hz / params.rate_hz))  # control ticks per camera frame
    dt = 1.0 / (params.rate_hz * per_frame)
    ox, oy, oyaw = OBSERVER_POSE
    c, s = math.cos(oyaw), math.sin(oyaw)
    traces = []
    path = []
    t_first_side = t_turns_end = math.nan
    seq = 0
    t_done = None
    detections = 0
    while True:
        for _ in range(per_frame):
            cmd, _ = drawer.step(world.odometry("messenger"), world.time)
            # ground truth for diagnostics only: when the controller began the first side and ended the last turn
            if drawer.index >= first_move and math.isnan(t_first_side):
                t_first_side = world.time
            if drawer.index > last_turn and math.isnan(t_turns_end):
                t_turns_end = world.time
            world.set_cmd_vel("messenger", cmd.linear, cmd.angular)
            world.step(dt)
        seq += 1
        now = world.time
        mxp, myp, _ = world.true_pose("messenger")
        path.append((now, c * (mxp - ox) + s * (myp - oy), -s * (mxp - ox) + c * (myp - oy)))
        frame = world.render_camera("package")
        boxes = _truth_boxes(frame) if detector is None else detector.detect(frame.rgb)
        detections += any(b.label == "messenger" for b in boxes)
        h, w = frame.depth_mm.shape
        pipe.on_odom(world.odometry("package"))
        pipe.on_depth(Image.from_array(frame.depth_mm, "depth_mm", frame_seq=seq))
        det = Detections(frame_seq=seq, frame_stamp=now, width=w, height=h, boxes=boxes)
        for res in pipe.on_detections(det, now_wall=now):
            if res.gesture is not None:
                traces.append(res.gesture)
        if drawer.done and t_done is None:
            t_done = now
        if t_done is not None and (traces and now - t_done > 1.0 or now - t_done > params.max_wait_s):
            break
    record: dict[str, Any] = dataclasses.asdict(case)
    record.update(frames=seq, detected_frames=int(detections), gestures=len(traces), rejects=dict(rejects),
                  segmenter_dropped=dict(pipe.segmenter.dropped),
                  true_T_s=float(t_turns_end - t_first_side), sim_s=float(world.time))
    record.update(_drawn_truth(np.array(path), case.shape))
    config = load_config()
    if traces:
        trace = max(traces, key=lambda tr: tr.t_end - tr.t_start)
        for method in ("robust", "paper"):
            res = classify(trace.t, trace.x, trace.y, config, method)
            record[f"shape_{method}"] = res.shape
            record[f"confidence_{method}"] = float(res.confidence)
            if res.reason:
                record[f"reason_{method}"] = res.reason
        record["segment_T_s"] = float(trace.t_end - trace.t_start)
        if case.shape == "triangle":
            for name, dp in (("fit", DecodeParams(theta_method="fit", duration_method="motion")),
                             ("paper", DecodeParams(theta_method="paper", duration_method="segment"))):
                try:
                    d = decode_trace(trace, code, dp)
                except DecodeError as exc:
                    record[f"decode_{name}_error"] = str(exc)
                    continue
                record[f"decoded_{name}"] = {"r_m": d.r_m, "theta_deg": math.degrees(d.theta_rad), "T_s": d.duration_s,
                                             "goal_x": d.goal_x, "goal_y": d.goal_y, "duration_method": d.duration_method}
            fit = record.get("decoded_fit")
            if fit is not None:  # candidate estimator: θ from the fitted corners, r as the default decoder's
                try:
                    th = theta_from_vertices(trace.t, trace.x, trace.y)
                except DecodeError as exc:
                    record["decode_vertices_error"] = str(exc)
                else:
                    gxv, gyv = geometry.polar_to_map(fit["r_m"], th, trace.observer_x, trace.observer_y, trace.observer_yaw)
                    record["decoded_vertices"] = dict(fit, theta_deg=math.degrees(th), goal_x=gxv, goal_y=gyv)
    else:
        record["shape_robust"] = record["shape_paper"] = "unknown"
    if case.kind == "direction":
        r_int, th_int = intended(case, code)
        gx, gy = geometry.polar_to_map(r_int, th_int, ox, oy, oyaw)
        record.update(intended_r_m=r_int, intended_goal_x=gx, intended_goal_y=gy)
        for name in ESTIMATORS:
            d = record.get(f"decoded_{name}")
            if d is not None:
                record[f"errors_{name}"] = {
                    "theta_deg": float(geometry.angle_errors_deg(math.radians(d["theta_deg"]), th_int)),
                    "r_m": d["r_m"] - r_int,
                    "d_m": math.hypot(d["goal_x"] - gx, d["goal_y"] - gy),
                }
    record["wall_s"] = time.perf_counter() - wall0
    return record


# --------------------------------------------------------------------------
# Many cases
# --------------------------------------------------------------------------


def _worker(job: tuple[Case, EvalParams]) -> dict[str, Any]:
    case, params = job
    return run_case(case, params)


def params_for(case: Case, params: EvalParams, shape_rate_hz: float | None = None) -> EvalParams:
    """The settings of one case: shape trials may run their camera at ``shape_rate_hz`` (classification
    needs no sub-frame timing; this halves their cost)."""
    if case.kind == "shape" and shape_rate_hz:
        return dataclasses.replace(params, rate_hz=float(shape_rate_hz))
    return params


def _progress(done: int, total: int, t0: float, label: str) -> None:
    elapsed = time.perf_counter() - t0
    eta = elapsed / done * (total - done) if done else float("nan")
    width = 30
    filled = int(width * done / total) if total else width
    eta_s = f"{eta:5.0f}s" if math.isfinite(eta) else "    ?"
    sys.stderr.write(f"\r{label} [{'#' * filled}{'.' * (width - filled)}] {done}/{total} cases "
                     f"{elapsed:5.0f}s elapsed, ETA {eta_s}")
    if done == total:
        sys.stderr.write("\n")
    sys.stderr.flush()


def run_cases(cases: list[Case], params: EvalParams, workers: int = 1, progress: bool = True,
              label: str = "eval", shape_rate_hz: float | None = None) -> list[dict[str, Any]]:
    """Run cases (in ``workers`` processes when > 1); records come back in case order."""
    t0 = time.perf_counter()
    out: list[dict[str, Any] | None] = [None] * len(cases)
    if progress:
        _progress(0, len(cases), t0, label)
    jobs = [(c, params_for(c, params, shape_rate_hz)) for c in cases]
    # longest first, so the pool does not end on one straggler
    order = sorted(range(len(cases)), key=lambda i: -float(geometry.triangle_duration_s(cases[i].speed_m_s)))
    if workers <= 1:
        detector = _make_detector(params)
        for n, i in enumerate(order, 1):
            out[i] = run_case(*jobs[i], detector)
            if progress:
                _progress(n, len(cases), t0, label)
    else:
        ctx = multiprocessing.get_context("fork")
        with ctx.Pool(workers) as pool:
            for n, rec in enumerate(pool.imap_unordered(_worker, [jobs[i] for i in order]), 1):
                out[rec["index"]] = rec
                if progress:
                    _progress(n, len(cases), t0, label)
    return [r for r in out if r is not None]


def _errors_block(errors: list[dict[str, float]]) -> tuple[dict[str, float], dict[str, float]]:
    rm, pf = {}, {}
    for key in ("theta_deg", "r_m", "d_m"):
        e = np.array([er[key] for er in errors], dtype=float)
        rm[key] = geometry.rmse(e)
        pf[key] = geometry.paper_form_error(e)
    return rm, pf


def summarize(records: list[dict[str, Any]], noise: str, estimator: str = DEFAULT_ESTIMATOR) -> dict[str, Any]:
    """The ``--json`` object for one noise setting (fields of the issue, plus extras)."""
    directions = [r for r in records if r["kind"] == "direction"]
    shapes = [r for r in records if r["kind"] == "shape"]
    out: dict[str, Any] = {"cases": len(directions), "shape_trials": len(shapes), "noise": noise}
    acc, conf = {}, {}
    for method in ("robust", "paper"):
        table: dict[str, dict[str, int]] = {s: {} for s in SHAPES}
        for r in shapes:
            pred = r.get(f"shape_{method}", "unknown")
            table[r["shape"]][pred] = table[r["shape"]].get(pred, 0) + 1
        conf[method] = table
        acc[method] = (sum(r.get(f"shape_{method}") == r["shape"] for r in shapes) / len(shapes)) if shapes else float("nan")
    out["shape_accuracy"], out["confusion"] = acc, conf
    errs = [r[f"errors_{estimator}"] for r in directions if f"errors_{estimator}" in r]
    out["rmse"], out["paper_form"] = _errors_block(errs)
    out["mean_signed"] = {k: float(np.mean([e[k] for e in errs])) if errs else float("nan")
                          for k in ("theta_deg", "r_m", "d_m")}
    out["decoded"] = len(errs)
    out["per_speed"] = {}
    for v in sorted({r["speed_m_s"] for r in directions}):
        ev = [r[f"errors_{estimator}"] for r in directions if r["speed_m_s"] == v and f"errors_{estimator}" in r]
        rm, pf = _errors_block(ev)
        out["per_speed"][f"{v:g}"] = {"rmse": rm, "paper_form": pf, "decoded": len(ev),
                                      "cases": sum(r["speed_m_s"] == v for r in directions)}
    out["estimators"] = {}
    for name in ESTIMATORS:
        errs_o = [r[f"errors_{name}"] for r in directions if f"errors_{name}" in r]
        rm, pf = _errors_block(errs_o)
        out["estimators"][name] = {"rmse": rm, "paper_form": pf, "decoded": len(errs_o), "what": ESTIMATOR_TEXT[name]}
    out["estimator"] = estimator
    # diagnostics: how much of e_theta the messenger drew (odometry) vs the observation
    drawn = [(r["drawn_theta_deg"], r) for r in directions if "drawn_theta_deg" in r and f"decoded_{estimator}" in r]
    if drawn:
        draw_err = [float(geometry.wrap_deg(d - r["theta_deg"])) for d, r in drawn]
        obs_err = [float(geometry.wrap_deg(r[f"decoded_{estimator}"]["theta_deg"] - d)) for d, r in drawn]
        t_err = [r[f"decoded_{estimator}"]["T_s"] - r["true_T_s"] for _, r in drawn]
        out["diagnostics"] = {"theta_drawn_vs_intended_rmse_deg": geometry.rmse(draw_err),
                              "theta_decoded_vs_drawn_rmse_deg": geometry.rmse(obs_err),
                              "T_decoded_vs_true_rmse_s": geometry.rmse(t_err),
                              "true_T_vs_eq1_rmse_s": geometry.rmse(
                                  [r["true_T_s"] - float(geometry.triangle_duration_s(r["speed_m_s"])) for _, r in drawn])}
    triangles = [r for r in directions]
    out["direction_cases_classified_triangle"] = {
        m: (sum(r.get(f"shape_{m}") == "triangle" for r in triangles) / len(triangles)) if triangles else float("nan")
        for m in ("robust", "paper")}
    return out


# --------------------------------------------------------------------------
# Output
# --------------------------------------------------------------------------


def format_table(summary: dict[str, Any], params: EvalParams) -> str:
    """Our results beside the paper's Table 2 (sim column) — the paper's numbers are quoted constants."""
    lines = []
    det = "builtin ONNX detector" if params.detector == "builtin" else "GROUND-TRUTH BOXES (--detector truth, diagnosis only)"
    lines.append(f"waggle eval: noise {summary['noise']}, {det}, camera {params.width}x{params.height} at "
                 f"{params.rate_hz:g} Hz (shape trials {summary.get('settings', {}).get('shape_rate_hz', params.rate_hz):g} Hz), "
                 f"code {params.code}, estimator {summary['estimator']}; "
                 f"{summary['cases']} direction cases ({summary['decoded']} decoded), {summary['shape_trials']} shape trials")
    lines.append("")
    hdr = (f"{'v [m/s]':>8} | {'ours: true RMSE':^29} | {'ours: paper form (1/N)sqrt(sum e^2)':^35} | "
           f"{'paper, Table 2 (sim)':^20}")
    sub = (f"{'':>8} | {'e_theta deg':>11} {'e_r m':>7} {'e_d m':>7} | {'e_theta deg':>11} {'e_r m':>10} {'e_d m':>10} | "
           f"{'e_theta':>9} {'e_d':>9}")
    lines += [hdr, sub, "-" * len(sub)]
    for v, block in summary["per_speed"].items():
        rm, pf = block["rmse"], block["paper_form"]
        paper = PAPER_TABLE2["per_speed"].get(v)
        pcol = f"{paper[0]:>9.3f} {paper[1]:>9.3f}" if paper else f"{'-':>9} {'-':>9}"
        lines.append(f"{v:>8} | {rm['theta_deg']:>11.3f} {rm['r_m']:>7.3f} {rm['d_m']:>7.3f} | "
                     f"{pf['theta_deg']:>11.4f} {pf['r_m']:>10.4f} {pf['d_m']:>10.4f} | {pcol}")
    rm, pf = summary["rmse"], summary["paper_form"]
    pa = PAPER_TABLE2["average"]
    lines.append(f"{'all':>8} | {rm['theta_deg']:>11.3f} {rm['r_m']:>7.3f} {rm['d_m']:>7.3f} | "
                 f"{pf['theta_deg']:>11.4f} {pf['r_m']:>10.4f} {pf['d_m']:>10.4f} | {pa[0]:>9.3f} {pa[1]:>9.3f} (average)")
    lines.append(f"paper, Table 2: e_r ~0 m in simulation, {PAPER_TABLE2['e_r_exp_m']} m in experiment; "
                 f"shape accuracy {PAPER_TABLE2['shape_accuracy_sim']:.0%} sim, {PAPER_TABLE2['shape_accuracy_exp']:.1%} exp")
    lines.append("(the paper's Table 2 rows are per-speed averages over its 16 cases; its printed form (1/N)sqrt(sum e^2) "
                 "is not an RMSE -- compare our true RMSE with its numbers only knowing that)")
    for name, alt in summary.get("estimators", {}).items():
        a = alt["rmse"]
        mark = "*" if name == summary["estimator"] else " "
        lines.append(f" {mark}estimator {name:<8} true RMSE e_theta {a['theta_deg']:6.3f} deg, e_r {a['r_m']:6.3f} m, "
                     f"e_d {a['d_m']:6.3f} m ({alt['decoded']} decoded) -- {alt['what']}")
    lines.append("")
    acc = summary["shape_accuracy"]
    if summary["shape_trials"]:
        lines.append(f"shape accuracy ({summary['shape_trials']} trials): robust {acc['robust']:.3f}, "
                     f"paper bands {acc['paper']:.3f}")
        for method in ("robust", "paper"):
            lines.append(f"  confusion ({method}), true -> predicted: " + "; ".join(
                f"{t}: " + ", ".join(f"{p} {n}" for p, n in sorted(row.items()))
                for t, row in summary["confusion"][method].items()))
    else:
        lines.append("shape trials: none in this run")
    diag = summary.get("diagnostics")
    if diag:
        lines.append(f"diagnostics: theta drawn vs intended {diag['theta_drawn_vs_intended_rmse_deg']:.3f} deg RMS "
                     f"(messenger odometry), decoded vs drawn {diag['theta_decoded_vs_drawn_rmse_deg']:.3f} deg RMS "
                     f"(perception); T decoded vs true {diag['T_decoded_vs_true_rmse_s']:.3f} s RMS, "
                     f"true T vs eq. 1 {diag['true_T_vs_eq1_rmse_s']:.3f} s RMS")
    lines.append("")
    verdict = []
    checks = [("shape accuracy (robust)", acc["robust"], TARGETS["shape_accuracy"], ">=")] if summary["shape_trials"] else []
    checks += [("e_theta RMSE [deg]", rm["theta_deg"], TARGETS["theta_deg"], "<="),
              ("e_r RMSE [m]", abs(rm["r_m"]), TARGETS["r_m"], "<="),
              ("e_d RMSE [m]", rm["d_m"], TARGETS["d_m"], "<=")]
    for name, value, target, op in checks:
        ok = value >= target if op == ">=" else value <= target
        verdict.append(f"{name} {value:.3f} (target {op} {target}): {'met' if ok else 'MISSED'}")
    lines.append("targets: " + "; ".join(verdict))
    return "\n".join(lines)


def write_plots(records: list[dict[str, Any]], summary: dict[str, Any], out_dir: str, suffix: str = "") -> list[str]:
    """PNGs like the paper's figs. 9, 11, 12, 13; returns the paths written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    os.makedirs(out_dir, exist_ok=True)
    paths = []
    est = summary["estimator"]
    labels = list(SHAPES) + ["unknown"]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2))
    for ax, method in zip(axes, ("robust", "paper"), strict=True):
        m = np.array([[summary["confusion"][method][t].get(p, 0) for p in labels] for t in SHAPES])
        ax.imshow(m, cmap="Blues")
        for i in range(m.shape[0]):
            for j in range(m.shape[1]):
                ax.text(j, i, str(m[i, j]), ha="center", va="center",
                        color="white" if m[i, j] > 0.5 * max(1, m.max()) else "black")
        ax.set_xticks(range(len(labels)), labels)
        ax.set_yticks(range(len(SHAPES)), SHAPES)
        ax.set_xlabel("predicted")
        ax.set_ylabel("true")
        ax.set_title(f"{method}: accuracy {summary['shape_accuracy'][method]:.3f}")
    fig.suptitle(f"Shape confusion ({summary['shape_trials']} trials, noise {summary['noise']}) -- cf. paper fig. 9")
    fig.tight_layout()
    p = os.path.join(out_dir, f"confusion{suffix}.png")
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)

    directions = [r for r in records if r["kind"] == "direction" and f"errors_{est}" in r]
    for key, unit, name, fig_no in (("theta_deg", "deg", "theta_error", 11), ("r_m", "m", "r_error", 12)):
        fig, ax = plt.subplots(figsize=(9, 4))
        for v in sorted({r["speed_m_s"] for r in directions}):
            rs = sorted((r for r in directions if r["speed_m_s"] == v), key=lambda r: r["theta_deg"])
            ax.plot([r["theta_deg"] for r in rs], [r[f"errors_{est}"][key] for r in rs], "o-", label=f"v = {v:g} m/s")
        ax.axhline(0.0, color="grey", lw=0.8)
        ax.set_xlabel("intended direction theta [deg]")
        ax.set_ylabel(f"{'e_theta' if key == 'theta_deg' else 'e_r'} [{unit}]")
        ax.set_title(f"{'Direction' if key == 'theta_deg' else 'Distance'} error per case (noise {summary['noise']}, "
                     f"estimator {est}, true RMSE {summary['rmse'][key]:.3f} {unit}) -- cf. paper fig. {fig_no}")
        ax.legend()
        ax.grid(alpha=0.3)
        fig.tight_layout()
        p = os.path.join(out_dir, f"{name}{suffix}.png")
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)

    fig = plt.figure(figsize=(6.5, 6.5))
    ax = fig.add_subplot(projection="polar")
    for v in sorted({r["speed_m_s"] for r in directions}):
        rs = [r for r in directions if r["speed_m_s"] == v]
        line = ax.plot(np.radians([r["theta_deg"] for r in rs]), [r["intended_r_m"] for r in rs], "o", mfc="none",
                       label=f"intended, v = {v:g}")[0]
        ax.plot(np.radians([r[f"decoded_{est}"]["theta_deg"] for r in rs]), [r[f"decoded_{est}"]["r_m"] for r in rs],
                "x", color=line.get_color(), label=f"decoded, v = {v:g}")
    ax.set_title(f"Intended (o) vs decoded (x) goals [m], observer frame\n(noise {summary['noise']}) -- cf. paper fig. 13")
    ax.legend(loc="lower left", fontsize=7, bbox_to_anchor=(-0.1, -0.12), ncol=2)
    fig.tight_layout()
    p = os.path.join(out_dir, f"polar_goals{suffix}.png")
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)
    return paths


def _json_safe(obj: Any) -> Any:
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, (np.floating, np.integer)):
        return _json_safe(obj.item())
    return obj


# --------------------------------------------------------------------------
# CLI
# --------------------------------------------------------------------------


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="waggle eval", description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true",
                   help="reduced grid: 8 cases at 15 Hz + 3x4 shape trials at 10 Hz")
    p.add_argument("--json", metavar="PATH", help="write the results object here")
    p.add_argument("--plots", metavar="DIR", help="write PNG plots (figs. 9, 11, 12, 13) here")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--noise", choices=("default", "off", "both"), default="default")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="processes (default: cores)")
    p.add_argument("--detector", choices=("builtin", "truth"), default="builtin",
                   help="builtin ONNX detector (default) or the renderer's ground-truth boxes (diagnosis only)")
    p.add_argument("--rate", type=float, default=None, help="camera rate [Hz] (default 30, quick 15); the messenger control runs at 60 Hz")
    p.add_argument("--shape-rate", type=float, default=None,
                   help="camera rate [Hz] of the shape trials only (default: --rate; quick 10)")
    p.add_argument("--camera", default=None, metavar="WxH",
                   help="package camera size (default 424x240, a D435 mode near the detector's 320x256 input)")
    p.add_argument("--code", choices=("paper", "full_range"), default="paper")
    p.add_argument("--shape-trials", type=int, default=None, help="trials per shape (default 30, quick 4)")
    p.add_argument("--directions", default=None, help="comma-separated directions [deg] (default: the 16)")
    p.add_argument("--speeds", default=None, help="comma-separated speeds [m/s] (default: the paper's 4)")
    p.add_argument("--estimator", choices=ESTIMATORS, default=DEFAULT_ESTIMATOR,
                   help="estimator whose errors fill the main fields (all are reported)")
    p.add_argument("--records", metavar="PATH", help="also write every case's record (JSON lines)")
    p.add_argument("--table", metavar="PATH", help="also write the printed table(s) to this text file")
    p.add_argument("--model", default=None, help="builtin detector .onnx override")
    p.add_argument("--no-progress", action="store_true")
    return p


def _floats(text: str, name: str) -> tuple[float, ...]:
    try:
        vals = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise ValueError(f"--{name}: not a comma-separated list of numbers: {text!r}") from None
    if not vals or not all(math.isfinite(v) for v in vals):
        raise ValueError(f"--{name}: need at least one finite number")
    return vals


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        rate = args.rate if args.rate is not None else (15.0 if args.quick else 30.0)
        width, height = 424, 240
        if args.camera:
            try:
                width, height = (int(v) for v in args.camera.lower().split("x"))
            except ValueError:
                raise ValueError(f"--camera: expected WxH like 640x480, got {args.camera!r}") from None
            if not (64 <= width <= 1920 and 48 <= height <= 1080):
                raise ValueError("--camera: size outside 64x48 .. 1920x1080")
        shape_rate = args.shape_rate if args.shape_rate is not None else (10.0 if args.quick else None)
        if shape_rate is not None and not 5.0 <= shape_rate <= 60.0:
            raise ValueError("--shape-rate must lie in [5, 60] Hz")
        if args.workers < 1:
            raise ValueError("--workers must be >= 1")
        trials = args.shape_trials if args.shape_trials is not None else (4 if args.quick else 30)
        if trials < 0:
            raise ValueError("--shape-trials must be >= 0")
        directions = _floats(args.directions, "directions") if args.directions else None
        speeds = _floats(args.speeds, "speeds") if args.speeds else None
        if speeds and not all(0.02 <= v <= 0.22 for v in speeds):
            raise ValueError("--speeds: each must lie in [0.02, 0.22] m/s (the messenger's range)")
        if directions and not all(-180.0 <= d <= 180.0 for d in directions):
            raise ValueError("--directions: each must lie in [-180, 180] deg")
        base = EvalParams(detector=args.detector, rate_hz=rate, width=width, height=height, code=args.code,
                          model=args.model)
        if args.detector == "builtin":
            from services.detect.backends import BuiltinDetector

            BuiltinDetector(args.model)  # fail now, with one line, if the model is missing
    except Exception as exc:  # noqa: BLE001 - one-line CLI error
        print(f"waggle eval: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}", file=sys.stderr)
        return 2
    cases = build_cases(args.seed, args.quick, trials, base.standoff_m, directions, speeds)
    noises = ("default", "off") if args.noise == "both" else (args.noise,)
    results = {}
    wall0 = time.perf_counter()
    all_records = {}
    tables = []
    for noise in noises:
        params = dataclasses.replace(base, noise=noise)
        t0 = time.perf_counter()
        records = run_cases(cases, params, workers=min(args.workers, max(1, len(cases))),
                            progress=not args.no_progress, label=f"eval noise={noise}", shape_rate_hz=shape_rate)
        summary = summarize(records, noise, args.estimator)
        summary["wall_s"] = time.perf_counter() - t0
        summary["settings"] = {"seed": args.seed, "quick": bool(args.quick), "detector": args.detector,
                               "rate_hz": rate, "shape_rate_hz": shape_rate or rate,
                               "camera": f"{width}x{height}", "code": args.code,
                               "workers": args.workers, "paper_table2_constants": PAPER_TABLE2}
        results[noise] = summary
        all_records[noise] = records
        text = format_table(summary, params) + (f"\nwall time: {summary['wall_s']:.0f} s for {len(cases)} cases "
                                                 f"with {args.workers} workers\n")
        print(text, flush=True)
        tables.append(text)
        if args.plots:
            suffix = "" if noise == noises[0] else f"_noise_{noise}"
            for path in write_plots(records, summary, args.plots, suffix):
                print(f"wrote {path}")
    if args.json:
        top = dict(results[noises[0]])
        if len(noises) == 2:
            top["noise_off"] = results["off"]
        top["total_wall_s"] = time.perf_counter() - wall0
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(_json_safe(top), fh, indent=1)
        print(f"wrote {args.json}")
    if args.table:
        with open(args.table, "w", encoding="utf-8") as fh:
            fh.write("\n".join(tables))
    if args.records:
        with open(args.records, "w", encoding="utf-8") as fh:
            for noise, recs in all_records.items():
                for r in recs:
                    fh.write(json.dumps(_json_safe({"noise": noise, **r})) + "\n")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
