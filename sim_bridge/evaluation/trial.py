"""One evaluation trial end to end: the messenger draws, the package robot's camera sees, the pipeline reads."""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import numpy as np

from shared import equations
from shared.gesture_code import GestureCode

from .grid import ESTIMATORS, OBSERVER_POSE, Case, EvalParams, intended, scenario_for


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
                             ("paper", DecodeParams(theta_method="paper", duration_method="segment")),
                             ("timed", DecodeParams(theta_method="timed", duration_method="segment"))):
                try:
                    d = decode_trace(trace, code, dp)
                except DecodeError as exc:
                    record[f"decode_{name}_error"] = str(exc)
                    continue
                record[f"decoded_{name}"] = {"r_m": d.r_m, "theta_deg": math.degrees(d.theta_rad),
                                             "T_s": d.duration_s, "goal_x": d.goal_x, "goal_y": d.goal_y,
                                             "duration_method": d.duration_method}
            fit = record.get("decoded_fit")
            if fit is not None:  # candidate estimator: θ from the fitted corners, r as the default decoder's
                try:
                    th = theta_from_vertices(trace.t, trace.x, trace.y)
                except DecodeError as exc:
                    record["decode_vertices_error"] = str(exc)
                else:
                    gxv, gyv = equations.polar_to_map(fit["r_m"], th, trace.observer_x, trace.observer_y,
                                                     trace.observer_yaw)
                    record["decoded_vertices"] = dict(fit, theta_deg=math.degrees(th), goal_x=gxv, goal_y=gyv)
    else:
        record["shape_robust"] = record["shape_paper"] = "unknown"
    if case.kind == "direction":
        r_int, th_int = intended(case, code)
        gx, gy = equations.polar_to_map(r_int, th_int, ox, oy, oyaw)
        record.update(intended_r_m=r_int, intended_goal_x=gx, intended_goal_y=gy)
        for name in ESTIMATORS:
            d = record.get(f"decoded_{name}")
            if d is not None:
                record[f"errors_{name}"] = {
                    "theta_deg": float(equations.angle_errors_deg(math.radians(d["theta_deg"]), th_int)),
                    "r_m": d["r_m"] - r_int,
                    "d_m": math.hypot(d["goal_x"] - gx, d["goal_y"] - gy),
                }
    record["wall_s"] = time.perf_counter() - wall0
    return record
