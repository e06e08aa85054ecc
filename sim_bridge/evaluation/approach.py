"""``waggle eval --approach``: direction cases where the messenger first finds the package robot and comes to it.

The head-on table (:mod:`sim_bridge.evaluation.trial`) spawns the messenger exactly ``standoff_m`` in front of
the package robot, facing it. Here each case starts as a user would set it up, on the testbed map:

* the package robot at a random free place, facing any way; the messenger 3-6 m from it at a random place
  with a path to it, facing any way (:func:`sim_bridge.trials.placement.place_mission`'s rules);
* the destination at the case's direction theta (the split's directions: the paper's 16 on ``report``, 8 others
  on ``development``) from the package robot's bearing of the messenger at the start, at a random distance in
  the gesture code's range: a target to decode, as in the head-on table, so it may lie beyond the hall's walls;
  the go_to comes to the messenger's command key directly (her pointing is measured elsewhere);
* the real services, in lock-step with the simulator (as ``waggle trials`` runs them), until the package robot
  decodes the triangle: the messenger reads her, finds the package robot, drives to a gesture spot, aligns,
  draws; the package robot looks for it, squares up, reads it.

Errors against ground truth ("true", as the head-on table's): e_theta = decoded theta - the theta the intended
destination needed from where the package robot truly stood at the gesture's end; e_r = decoded r - needed r;
e_d = the decoded goal's distance from the destination. A case that never decodes a triangle counts as failed
(listed, not in the RMSE).

Examples
--------
>>> cases = approach_cases(seed=0, directions=(-30.0, 30.0))
>>> [(c["index"], c["theta_deg"]) for c in cases]
[(0, -30.0), (1, 30.0)]
>>> 0.0 < cases[0]["r_m"] < 10.0
True
"""

from __future__ import annotations

import json
import math
import multiprocessing
import time
from pathlib import Path

import numpy as np
import yaml

MAP_REF = "builtin:testbed"
SEED_BASE = 7_000_000  # case seeds: SEED_BASE + 1000 * split seed + index, apart from every trial seed in use
_CTX = None  # the worker's MapContext


def approach_cases(seed: int, directions, margin_m: float = 0.3) -> list[dict]:
    """One case per direction [deg]: its seed and a distance r [m] drawn in the default code's range."""
    from shared.gesture_code import GestureCode

    code = GestureCode()
    rng = np.random.default_rng(SEED_BASE + 1000 * seed)
    lo, hi = code.r_min_m + margin_m, code.d_max_m - margin_m
    return [{"index": i, "theta_deg": float(d), "r_m": round(float(rng.uniform(lo, hi)), 3),
             "seed": SEED_BASE + 1000 * seed + i} for i, d in enumerate(directions)]


def _init() -> None:
    global _CTX
    from sim_bridge.trials.runner import MapContext

    _CTX = MapContext(MAP_REF)


def run_case(case: dict, out_dir: str) -> dict:
    """Place and run one case up to the decoded triangle; its record (errors, or why it failed)."""
    from sim_bridge.mission.inprocess import run_mission
    from sim_bridge.trials.placement import PlacementError, place_mission
    from sim_bridge.trials.runner import MapContext

    if _CTX is None:
        _init()
    ctx = _CTX
    wall0 = time.monotonic()
    rec = {"index": case["index"], "seed": case["seed"], "theta_deg": case["theta_deg"], "r_m": case["r_m"]}
    try:
        places = place_mission(np.random.default_rng(case["seed"]), ctx.static, ctx.clearance, ctx.reachable,
                               ctx.code, ctx.arm_offsets, ctx.stations, aim=(math.radians(case["theta_deg"]),
                                                                             case["r_m"]))
    except PlacementError as exc:
        return dict(rec, ok=False, phase="placement", reason=str(exc), wall_s=0.0)
    places["order"] = ["go_to", "follow_messenger", "follow_me"]
    data = MapContext.scenario(ctx.map_ref, places, case["seed"])
    data["name"] = f"approach-{case['index']}"
    data["mission"]["stop_after"] = "decode"
    data["mission"]["point"] = False
    mission_dir = Path(out_dir) / f"case_{case['index']:02d}"
    mission_dir.mkdir(parents=True, exist_ok=True)
    scenario_file = mission_dir / "mission.yaml"
    scenario_file.write_text(yaml.safe_dump(data, sort_keys=False))
    report = run_mission(scenario_file, mission_dir / "run", wall_timeout_s=900.0)
    measure = report.get("decode") or {}
    phases = {p["name"]: p for p in report.get("phases", [])}
    rec.update(start={k: [round(float(v), 3) for v in places[k]] for k in ("package", "messenger", "destination")},
               wall_s=round(time.monotonic() - wall0, 1), sim_s=report.get("sim_s"))
    if "theta_needed_deg" not in measure:
        failure = report.get("failure") or {}
        return dict(rec, ok=False, phase=failure.get("phase", "decode"),
                    reason=f"expected {failure.get('expected')}; saw {failure.get('seen')}")
    rec.update(ok=True, e_theta_deg=math.remainder(measure["theta_decoded_deg"] - measure["theta_needed_deg"], 360.0),
               e_r_m=measure["r_decoded_m"] - measure["r_needed_m"], e_d_m=measure["goal_error_m"],
               theta_needed_deg=measure["theta_needed_deg"], r_needed_m=measure["r_needed_m"],
               stance=(phases.get("triangle") or {}).get("detail", ""))
    if "theta_drawn_deg" in measure:  # the messenger's share of the direction error
        rec["e_theta_drawn_deg"] = math.remainder(measure["theta_drawn_deg"] - measure["theta_needed_deg"], 360.0)
    return rec


def _job(args: tuple) -> dict:
    case, out_dir = args
    try:
        return run_case(case, out_dir)
    except Exception as exc:  # noqa: BLE001 - one broken case is a failed case, not a lost run
        return {"index": case["index"], "seed": case["seed"], "theta_deg": case["theta_deg"], "ok": False,
                "phase": "error", "reason": f"{type(exc).__name__}: {exc}"}


def run_approach(cases: list[dict], out_dir: Path, workers: int = 1, progress: bool = True) -> list[dict]:
    """Run every case (``workers`` side by side); records in case order, one progress line per case."""
    jobs = [(c, str(out_dir)) for c in cases]
    records = []

    def say(rec: dict) -> None:
        records.append(rec)
        if not progress:
            return
        if rec["ok"]:
            what = (f"e_theta {rec['e_theta_deg']:+.2f} deg, e_r {rec['e_r_m']:+.3f} m, e_d {rec['e_d_m']:.3f} m "
                    f"(r {rec['r_needed_m']:.2f} m)")
        else:
            what = f"FAILED at {rec['phase']}: {rec['reason'][:200]}"
        print(f"[{len(records):>3}/{len(cases)}] approach case {rec['index']:>2} theta {rec['theta_deg']:+6.1f} deg "
              f"{rec.get('wall_s', 0):5.0f} s wall: {what}", flush=True)

    if workers <= 1:
        for job in jobs:
            say(_job(job))
    else:
        with multiprocessing.get_context("spawn").Pool(workers, initializer=_init) as pool:
            for rec in pool.imap_unordered(_job, jobs):
                say(rec)
    return sorted(records, key=lambda r: r["index"])


def summarize_approach(records: list[dict]) -> dict:
    """RMSE of e_theta [deg], e_r and e_d [m] over the cases that decoded, with the failures listed."""
    from .grid import TARGETS

    ok = [r for r in records if r.get("ok")]

    def rmse(key: str) -> float:
        v = np.array([r[key] for r in ok if key in r], dtype=float)
        return round(float(math.sqrt(np.mean(v ** 2))), 4) if v.size else math.nan

    summary = {"cases": len(records), "decoded": len(ok), "e_theta_deg": rmse("e_theta_deg"), "e_r_m": rmse("e_r_m"),
               "e_d_m": rmse("e_d_m"), "e_theta_drawn_deg": rmse("e_theta_drawn_deg"),
               "targets": {"theta_deg": TARGETS["theta_deg"], "d_m": TARGETS["d_m"]},
               "failures": [{"index": r["index"], "seed": r["seed"], "phase": r.get("phase"), "reason": r.get("reason")}
                            for r in records if not r.get("ok")]}
    summary["met"] = bool(ok) and len(ok) == len(records) and summary["e_theta_deg"] <= TARGETS["theta_deg"] \
        and summary["e_d_m"] <= TARGETS["d_m"]
    return summary


def format_approach(summary: dict) -> str:
    """The printed table."""
    t = summary["targets"]
    return "\n".join([
        f"approach cases (messenger 3-6 m away, any heading; true RMSE over {summary['decoded']} of "
        f"{summary['cases']} decoded):",
        f"  e_theta {summary['e_theta_deg']:.3f} deg (target <= {t['theta_deg']}; the messenger's drawing alone "
        f"{summary['e_theta_drawn_deg']:.3f} deg)",
        f"  e_r     {summary['e_r_m']:.3f} m",
        f"  e_d     {summary['e_d_m']:.3f} m (target <= {t['d_m']})",
        f"  {'met' if summary['met'] else 'NOT met'}"
        + "".join(f"\n  case {f['index']} failed at {f['phase']}: {str(f['reason'])[:200]}"
                  for f in summary["failures"])])


def write_json(path: str, summary: dict, records: list[dict], extra: dict) -> None:
    from .summary import json_safe

    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(json.dumps(json_safe(dict(summary, **extra, records=records)), indent=1) + "\n")
