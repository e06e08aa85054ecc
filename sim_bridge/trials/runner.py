"""Random missions: place one per seed, run it (in lock-step or as processes) and tally the verdicts.

Each mission is the demo's mission (its phases, its judge) on a scenario written from a placement
(:mod:`sim_bridge.trials.placement`). In-process missions (the default) run on the same services in
lock-step with the simulator (:mod:`sim_bridge.mission.inprocess`); ``processes=True`` runs each through
``waggle demo`` itself, every service its own process over zenoh.
"""

from __future__ import annotations

import json
import logging
import math
import time
from pathlib import Path

import numpy as np
import yaml

from sim_bridge.trials.placement import POINT_BODIES, PlacementError, PlacementParams, place_mission

HUMAN = "alice"


def map_reference(map_arg: str) -> str:
    """``testbed`` -> the simulator's builtin hall; anything else is a ROS map_server YAML (absolute path)."""
    if map_arg == "testbed":
        return "builtin:testbed"
    path = Path(map_arg).expanduser().resolve()
    if not path.is_file():
        raise ValueError(f"--map {map_arg}: no such map file")
    return str(path)


class MapContext:
    """What placing missions on one map needs, built once: the world's walls, wall distances, a planner."""

    def __init__(self, map_ref: str) -> None:
        from services.plan.astar import plan_path
        from services.plan.costmap import build_costmap
        from services.plan.navigate import NavParams
        from shared.gesture_code import GestureCode
        from shared.maps import load_any_map
        from sim_bridge.mission import walks
        from sim_bridge.world import World

        occupancy = load_any_map("testbed" if map_ref.startswith("builtin:") else map_ref)
        costmap = build_costmap(occupancy, NavParams().costmap_params())
        self.reachable = lambda a, b: plan_path(costmap, tuple(a), tuple(b)).ok
        probe = self._probe_places(costmap)
        world = World.from_scenario(self.scenario(map_ref, probe, with_mission=False))
        self.map_ref = map_ref
        self.static = world.static
        self.stations = dict(world.stations)
        self.clearance = walks.clearance_field(self.static)
        self.code = GestureCode()
        self.arm_offsets = {body: walks.pointing_arm_offset(World.from_scenario(self.scenario(map_ref, probe,
                                                                                              with_mission=False)),
                                                            HUMAN, body)
                            for body in POINT_BODIES}

    @staticmethod
    def _probe_places(costmap) -> dict:
        """Three spots well apart on free floor, where the map's probe world puts its bodies."""
        rows, cols = np.nonzero(costmap.clearance_m > 1.0)
        if rows.size == 0:
            raise ValueError("the map has no free floor 1 m from every wall")
        xy = np.column_stack([costmap.origin_x + (cols + 0.5) * costmap.resolution,
                              costmap.origin_y + (rows + 0.5) * costmap.resolution])
        spots = [xy[0]]
        for p in xy[:: max(1, len(xy) // 5000)]:
            if all(np.hypot(*(p - q)) > 1.5 for q in spots):
                spots.append(p)
            if len(spots) == 3:
                break
        if len(spots) < 3:
            raise ValueError("the map has no room for two robots and a person")
        names = ("package", "messenger", "human")
        return {name: (float(p[0]), float(p[1]), 0.0) for name, p in zip(names, spots, strict=True)}

    @staticmethod
    def scenario(map_ref: str, places: dict, seed: int = 0, with_mission: bool = True) -> dict:
        """A scenario (with its ``mission:`` section) for ``places`` (a placement)."""
        def pose(name):
            x, y, yaw = places[name]
            return [round(float(x), 3), round(float(y), 3), round(math.degrees(yaw), 2)]

        data = {
            "name": f"trial-{seed}", "seed": int(seed), "map": map_ref,
            "robots": [
                # 15 Hz, as in the demo's scenarios and the full evaluation
                {"name": "package", "kind": "package", "pose": pose("package"), "camera": {"rate_hz": 15}},
                {"name": "messenger", "kind": "messenger", "pose": pose("messenger")},
            ],
            "humans": [{"name": HUMAN, "pose": pose("human"), "body": "neutral", "shirt": [200, 60, 40]}],
        }
        if with_mission:
            gx, gy = places["destination"]
            data["stations"] = {"destination": [round(float(gx), 3), round(float(gy), 3), 0.0]}
            data["mission"] = {"human": HUMAN, "point_body": places["point_body"], "destination": "destination",
                               "walk_to": [round(float(v), 3) for v in places["walk_to"]],
                               "order": list(places["order"])}
        return data


def run_one(ctx: MapContext, seed: int, out_dir: Path, processes: bool, params: PlacementParams | None = None,
            wall_timeout_s: float = 900.0, log_level: str = "WARNING") -> dict:
    """Place and run mission ``seed``; returns its record (the report's verdict, placement and timings).

    ``log_level``: the in-process services' log level (their log is ``run/log.txt`` in the mission's folder).
    """
    rng = np.random.default_rng(seed)
    wall0 = time.monotonic()
    try:
        places = place_mission(rng, ctx.static, ctx.clearance, ctx.reachable, ctx.code, ctx.arm_offsets,
                               ctx.stations, params)
    except PlacementError as exc:
        return {"seed": seed, "success": False, "phase": "placement", "reason": str(exc), "wall_s": 0.0}
    mission_dir = out_dir / f"mission_{seed}"
    mission_dir.mkdir(parents=True, exist_ok=True)
    scenario_file = mission_dir / "mission.yaml"
    scenario_file.write_text(yaml.safe_dump(MapContext.scenario(ctx.map_ref, places, seed), sort_keys=False))
    if processes:
        from sim_bridge import demo

        code = demo.main(["--scenario", str(scenario_file), "--out", str(mission_dir / "run"),
                          "--wall-timeout", str(wall_timeout_s)])
        report_path = mission_dir / "run" / "report.json"
        report = json.loads(report_path.read_text()) if report_path.is_file() else {"success": False}
        if code == 2:
            report.setdefault("failure", {"phase": "startup", "expected": "a valid scenario",
                                          "seen": "waggle demo exited 2"})
    else:
        from sim_bridge.mission.inprocess import run_mission

        report = run_mission(scenario_file, mission_dir / "run", wall_timeout_s=wall_timeout_s,
                             log_level=logging.getLevelName(log_level))
    failure = report.get("failure") or {}
    return {
        "seed": seed, "success": bool(report.get("success")),
        "phase": failure.get("phase"), "reason": (f"expected {failure.get('expected')}; saw {failure.get('seen')}"
                                                  if failure else ""),
        "phases": [{"name": p["name"], "ok": p["ok"], "detail": p.get("detail", "")} for p in report.get("phases", [])],
        "goal_error_m": (report.get("goal") or {}).get("error_m"),
        "contacts": (report.get("contacts") or {}).get("counts", {}),
        "decode": report.get("decode"),  # the first triangle against truth, with the messenger's own pose error
        "stop": report.get("stop", {}),
        "order": places["order"], "placement": {k: [round(float(v), 3) for v in places[k]]
                                                for k in ("package", "messenger", "human", "destination")},
        "point_body": places["point_body"], "draws": places["draws"],
        "sim_s": report.get("sim_s"), "wall_s": round(time.monotonic() - wall0, 1),
        "topview": str(mission_dir / "run" / "topview.png"),
    }


def _p50_max(values) -> dict:
    """Median and maximum of ``values``, rounded to 3 decimals (NaN for none)."""
    values = [float(v) for v in values]
    if not values:
        return {"p50": math.nan, "max": math.nan}
    return {"p50": round(float(np.median(values)), 3), "max": round(max(values), 3)}


def tally(records: list[dict]) -> dict:
    """The JSON summary of many missions' records."""
    n = len(records)
    ok = sum(r["success"] for r in records)
    by_phase: dict[str, dict[str, int]] = {}
    for r in records:
        for p in r.get("phases", []):
            entry = by_phase.setdefault(p["name"], {"ok": 0, "failed": 0})
            entry["ok" if p["ok"] else "failed"] += 1
        if r.get("phase") == "placement":
            by_phase.setdefault("placement", {"ok": 0, "failed": 0})["failed"] += 1
    errs = [r["goal_error_m"] for r in records if r.get("goal_error_m") is not None]
    stops = [t for r in records for t in (r.get("stop") or {}).values() if t.get("heard")]
    # missions where a robot touched the other robot or the human (walls aside)
    bodies = {"package", "messenger", HUMAN}
    touched = [r["seed"] for r in records
               if any(other in bodies for per in (r.get("contacts") or {}).values() for other in per)]
    return {
        "missions": n, "succeeded": ok, "success_rate": round(ok / n, 3) if n else None,
        "by_phase": by_phase,
        "failures": [{"seed": r["seed"], "phase": r["phase"], "reason": r["reason"]} for r in records
                     if not r["success"]],
        "goal_error_m": _p50_max(errs) if errs else None,
        "robot_or_person_contact_seeds": touched,
        "stop": ({"command_s": _p50_max(s["command_s"] for s in stops),
                  "zero_s": _p50_max(s["zero_s"] for s in stops if s["zero_s"] is not None),
                  "met": sum(bool(s["met"]) for s in stops), "robots_that_saw_it": len(stops)}
                 if stops else None),
    }
