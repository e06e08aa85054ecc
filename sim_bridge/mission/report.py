"""What ``waggle demo`` leaves in its ``--out`` folder: ``report.json`` (:func:`build_report`), ``topview.png``
(every truth trail and both goals, :func:`write_topview`) and ``gestures.json`` (every classified trace,
:func:`write_gestures`)."""

from __future__ import annotations

import json
import logging
import math
from pathlib import Path

import numpy as np

from sim_bridge.mission.judge import Judge
from sim_bridge.mission.phases import DemoError, MissionRunner
from sim_bridge.mission.scenario import Mission

log = logging.getLogger("waggle.demo")


def build_report(runner: MissionRunner | None, judge: Judge | None, mission: Mission, failure: DemoError | None,
                 wall_s: float) -> dict:
    """The fields of ``report.json``.

    Parameters
    ----------
    runner : MissionRunner or None
        The phases run so far and the goals (None: the demo failed before it had a runner).
    judge : Judge or None
        Its isolation findings (None: no judge yet).
    mission : Mission
        The intended goal when there is no runner.
    failure : DemoError or None
        The phase that failed, if one did.
    wall_s : float
        [s] the demo's wall time.
    """
    report = {
        "success": failure is None,
        "phases": [vars(p) for p in (runner.phases if runner else [])],
        "goal": {
            "intended": list(runner.intended) if runner else list(mission.destination),
            "decoded": list(runner.decoded) if runner and runner.decoded else None,
            "error_m": (math.hypot(runner.decoded[0] - runner.intended[0], runner.decoded[1] - runner.intended[1])
                        if runner and runner.decoded else None),
            "reached": bool(runner and runner.reached),
        },
        # the first triangle's decoded theta and r against ground truth (MissionRunner._decode_measure)
        "decode": {k: round(float(v), 4) for k, v in runner.decode_measure.items()}
        if runner and runner.decode_measure else None,
        # per robot: stop command and zero-speed latencies [s] (sim_bridge.mission.stop_timing)
        "stop": {r: t.as_dict() for r, t in runner.stop_timings.items()} if runner else {},
        "wall_s": round(wall_s, 1),
        "isolation": judge.isolation() if judge is not None and judge.sessions else None,
        # what each robot's bumper touched (the simulator's contacts): robots, people, walls
        "contacts": judge.contacts() if judge is not None else None,
    }
    if failure is not None:
        report["failure"] = {"phase": failure.phase, "expected": failure.expected, "seen": failure.seen}
    return report


def write_gestures(path: Path, judge: Judge) -> None:
    """Every gesture the package robot classified, with its trace (observer frame), for replaying the decoder
    offline (``services.decode.decoder.decode_trace``)."""
    import dataclasses

    with judge.seen.lock:
        shapes = list(judge.seen.shapes)
        goals = list(judge.seen.goals)
    out = [{"shape": c.shape, "confidence": c.confidence, "stamp": c.stamp, "trace": dataclasses.asdict(c.trace)}
           for c in shapes]
    path.write_text(json.dumps({"gestures": out, "goals": [dataclasses.asdict(g) for g in goals]}, default=float))


def write_judged_views(out_dir: Path, static, judge: Judge, report: dict) -> None:
    """``gestures.json`` and ``topview.png`` in ``out_dir``; a failure to write either is only logged
    (the report matters more)."""
    try:
        write_gestures(out_dir / "gestures.json", judge)
    except OSError as exc:
        log.warning("could not write the gesture traces: %s", exc)
    try:
        write_topview(out_dir / "topview.png", static, judge, report["goal"]["intended"], report["goal"]["decoded"])
    except Exception as exc:  # noqa: BLE001 - the report matters more than the picture
        log.warning("could not draw the top view: %s", exc)


def write_topview(path: Path, static, judge: Judge, intended, decoded) -> None:
    """The top view of the run: every truth trail (robots in their colours), the intended and the decoded
    goal (x, y [m], or None)."""
    import cv2

    from sim_bridge.topview import HUMAN_COLOUR, ROBOT_COLOURS, TopView, save_png

    view = TopView(static)
    img = view.background.copy()
    with judge.seen.lock:
        trails = {k: list(v) for k, v in judge.seen.trails.items()}
    for name, trail in trails.items():
        if len(trail) < 2:
            continue
        colour = ROBOT_COLOURS.get(name, HUMAN_COLOUR)
        pts = np.round(view.px([t[1] for t in trail], [t[2] for t in trail]) * 16).astype(np.int32)
        cv2.polylines(img, [pts], False, colour, 2, cv2.LINE_AA, 4)
        end = tuple(int(v) for v in view.px(trail[-1][1], trail[-1][2]))
        cv2.circle(img, end, 6, colour, -1, cv2.LINE_AA)
        cv2.putText(img, name, (end[0] + 8, end[1] - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (20, 20, 20), 1, cv2.LINE_AA)
    for xy, colour, label in ((intended, (30, 160, 30), "intended goal"), (decoded, (220, 30, 30), "decoded goal")):
        if xy is None:
            continue
        c = tuple(int(v) for v in view.px(*xy))
        cv2.drawMarker(img, c, colour, cv2.MARKER_TILTED_CROSS, 18, 3)
        cv2.putText(img, label, (c[0] + 10, c[1] + 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, colour, 1, cv2.LINE_AA)
    save_png(path, img)

