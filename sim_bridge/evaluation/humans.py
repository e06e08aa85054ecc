"""``waggle eval --humans``: the pose vocabulary read off random people, under MediaPipe's envelope.

Each random person stands in view of one robot's camera (the messenger's and the package robot's in turn):
a height of 1.5-1.9 m, 1.5-6 m away, anywhere across the view, facing any way, and in a share of cases
partly behind something (a shelf up to her hips, or a stack hiding her one side). She stands for 1.5 s,
takes one pose of the vocabulary (limbs blending over the simulator's 0.5 s), holds it 3 s and lowers her
arms. The simulator's landmark stand-in (:func:`sim_bridge.render.project_landmarks`, with the envelope of
:mod:`sim_bridge.landmark_envelope` and the scenario default noise) feeds the pose service's own
:class:`~services.pose.reader.CommandReader` at the camera's rate. Counted:

* **read**: a pose that means a command gave that command (a go_to within :data:`GO_TO_OFF_M` of where
  her arm's ray meets the floor);
* **wrong**: any command she did not give (a stop while she pointed, a go_to from a raised arm, another
  package's number). The goal is none for stop and go_to;
* **go_to off**: a go_to she gave, placed :data:`GO_TO_OFF_M` or more from where her arm's ray meets the
  floor (no stations here: the floor point, whose range swings with the ray's elevation). Counted apart from
  the wrong commands, with the error of every go_to;
* **latency**: from her arms reaching the pose to the command, over the commands read.

Nothing here is tuned: it measures the defaults. The seeds of the two splits differ (``development`` 3000+,
``report`` 4000+), as everywhere in waggle, so that whatever is later chosen on this is reported on the other.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from services.pose.reader import CommandReader
from services.pose.vocabulary import LEFT_SHOULDER, LEFT_WRIST, RIGHT_SHOULDER, RIGHT_WRIST, all_poses
from shared.messages import PoseLandmarks
from sim_bridge import humans, render
from sim_bridge.human_script import BODY_BLEND_S
from sim_bridge.robot_specs import ROBOT_KINDS

SEEDS = {"development": 3000, "report": 4000}
GO_TO_OFF_M = 1.0  # [m] a go_to this far from her aim is a wrong place (the mission's judge uses the same)
FPS = {"messenger": 10.0, "package": 15.0}  # [Hz] the cameras' rates in the demo's scenarios
FACING_BINS = (("front", 45.0), ("side", 110.0), ("back", 180.0))  # [deg] her turn from the camera, upper edges


@dataclass(frozen=True)
class HumansParams:
    """What the random people are drawn from."""

    heights_m: tuple[float, float] = (1.5, 1.9)  # [m]
    distances_m: tuple[float, float] = (1.5, 6.0)  # [m] from the camera
    edge_margin_deg: float = 8.0  # [deg] her centre this far inside the view's edge
    occluded_share: float = 0.3  # of people partly behind something
    stand_s: float = 1.5  # [s] standing before the pose
    hold_s: float = 3.0  # [s] holding it
    after_s: float = 1.0  # [s] arms down again, still watched


def _floor_target(pts_map: np.ndarray, arm: str) -> tuple[float, float] | None:
    """Where her arm's shoulder -> wrist ray meets the floor (None if it points up)."""
    sh, wr = (LEFT_SHOULDER, LEFT_WRIST) if arm == "left" else (RIGHT_SHOULDER, RIGHT_WRIST)
    d = pts_map[wr] - pts_map[sh]
    if d[2] >= -1e-3:
        return None
    s = -pts_map[sh, 2] / d[2]
    return float(pts_map[sh, 0] + s * d[0]), float(pts_map[sh, 1] + s * d[1])


def _occluder_depth(rng, kind: str, info, x: float, y: float) -> np.ndarray | None:
    """A depth image [m] of one occluder between the camera (at the origin, facing +x) and her at (x, y)."""
    if kind == "none":
        return None
    dist = math.hypot(x, y)
    d = dist * rng.uniform(0.4, 0.8)  # [m] the occluder's distance
    bearing = math.atan2(y, x)
    along = np.array([math.cos(bearing), math.sin(bearing)])
    across = np.array([-along[1], along[0]])
    if kind == "shelf":  # a shelf 0.6-1.0 m high, 1.2 m wide, across her
        top, lo, hi = rng.uniform(0.6, 1.0), -0.6, 0.6
    else:  # a stack 2 m high hiding one side of her from 0.12 m off her centre line (her face stays clear)
        top = 2.0
        lo, hi = (0.12, 0.9) if kind == "side_left" else (-0.9, -0.12)
    corners = []
    for a in (lo, hi):
        for z in (0.0, top):
            p = along * d + across * a
            corners.append((p[0], p[1], z))
    A, t = render.world_to_optical((0.0, 0.0, 0.0), info)
    opt = (np.asarray(corners) - t) @ A.T
    u = info.fx * opt[:, 0] / opt[:, 2] + info.cx
    v = info.fy * opt[:, 1] / opt[:, 2] + info.cy
    depth = np.full((info.height, info.width), np.inf)
    u0, u1 = int(np.clip(u.min(), 0, info.width)), int(np.clip(u.max(), 0, info.width))
    v0, v1 = int(np.clip(v.min(), 0, info.height)), int(np.clip(v.max(), 0, info.height))
    depth[v0:v1, u0:u1] = float(opt[:, 2].min())
    return depth


def one_person(rng: np.random.Generator, robot: str, pose: str, params: HumansParams) -> dict:
    """One random person showing ``pose`` to ``robot``'s camera; her record (see the module docstring)."""
    spec = ROBOT_KINDS[robot].camera
    info = spec.info()
    height = rng.uniform(*params.heights_m)
    dist = rng.uniform(*params.distances_m)
    half = math.radians(spec.hfov_deg / 2 - params.edge_margin_deg)
    bearing = rng.uniform(-half, half)
    x, y = dist * math.cos(bearing), dist * math.sin(bearing)
    turn = rng.uniform(-180.0, 180.0)  # [deg] her turn from facing the camera
    heading = math.atan2(-y, -x) + math.radians(turn)
    kind = "none"
    if rng.random() < params.occluded_share:
        kind = str(rng.choice(["shelf", "side_left", "side_right"]))
    depth = _occluder_depth(rng, kind, info, x, y)
    dims = humans.BodyDims().scaled(height / 1.75)
    want = all_poses()[pose]
    neutral, target_angles = humans.pose_angles("neutral"), humans.pose_angles(pose)
    pts_pose = humans.human_landmarks_3d(target_angles, x=x, y=y, heading=heading, dims=dims)
    aim = _floor_target(pts_pose, "left" if "left" in pose else "right") if want.command == "go_to" else None
    reader = CommandReader()
    noise = render.LandmarkNoise()
    fps = FPS[robot]
    reached = params.stand_s + BODY_BLEND_S  # [s] her arms reach the pose
    misses: dict[str, int] = {}
    commands, frames, seen = [], 0, 0
    t = 0.0
    end = params.stand_s + params.hold_s + params.after_s
    while t < end:
        t += 1.0 / fps
        if t < params.stand_s:
            angles = neutral
        elif t < params.stand_s + params.hold_s:
            angles = neutral.lerp(target_angles, (t - params.stand_s) / BODY_BLEND_S)
        else:
            angles = target_angles.lerp(neutral, (t - params.stand_s - params.hold_s) / BODY_BLEND_S)
        pts = humans.human_landmarks_3d(angles, x=x, y=y, heading=heading, dims=dims)
        lm = render.project_landmarks(pts, (0.0, 0.0, 0.0), info, depth, noise, rng, misses=misses)
        frames += 1
        if lm is None:
            continue
        seen += 1
        _, cmd = reader.update(PoseLandmarks(human="h", points=lm.tolist(), width=info.width, height=info.height,
                                             stamp=t), info, (0.0, 0.0, 0.0))
        if cmd is not None:
            commands.append((t, cmd))
    read, wrong, off, latency = False, [], 0, None
    go_to = []  # (stamp, off [m], off as she sees it [deg]) of every go_to
    for stamp, cmd in commands:
        off_m = math.inf
        if cmd.command == "go_to" and aim is not None:
            off_m = math.hypot(cmd.target_x - aim[0], cmd.target_y - aim[1])
            off_deg = math.degrees(abs(math.remainder(math.atan2(cmd.target_y - y, cmd.target_x - x)
                                                      - math.atan2(aim[1] - y, aim[0] - x), 2 * math.pi)))
            go_to.append((round(stamp, 2), round(off_m, 2), round(off_deg, 1)))
        right = cmd.command == want.command and (cmd.command != "package" or cmd.package == want.package)
        if not right:
            wrong.append(cmd.command)
            continue
        if cmd.command == "go_to" and off_m >= GO_TO_OFF_M:
            off += 1
            continue
        if not read:
            latency = stamp - reached
        read = True
    return {"robot": robot, "pose": pose, "command": want.command, "height_m": round(height, 3),
            "distance_m": round(dist, 3), "bearing_deg": round(math.degrees(bearing), 1), "turn_deg": round(turn, 1),
            "occluder": kind, "frames": frames, "frames_seen": seen, "misses": misses, "read": read,
            "wrong": wrong, "go_to_off": off, "latency_s": None if latency is None else round(latency, 3),
            "aim_m": None if aim is None else round(math.hypot(aim[0] - x, aim[1] - y), 2), "go_to": go_to}


def run_people(n: int, seed: int, params: HumansParams | None = None, progress=None) -> list[dict]:
    """``n`` random people (deterministic per seed), poses and robots taken in turn."""
    params = params or HumansParams()
    poses = sorted(all_poses())
    out = []
    for i in range(n):
        rng = np.random.default_rng([seed, i])
        out.append(one_person(rng, ("messenger", "package")[i % 2], poses[(i // 2) % len(poses)], params))
        if progress is not None and (i + 1) % 20 == 0:
            progress(i + 1, n)
    return out


def _bin(turn_deg: float) -> str:
    return next(name for name, edge in FACING_BINS if abs(turn_deg) <= edge)


def _rates(rows: list[dict]) -> dict:
    asked = [r for r in rows if r["command"] != "none"]
    return {"people": len(rows), "with_a_command": len(asked), "read": sum(r["read"] for r in asked),
            "read_share": round(sum(r["read"] for r in asked) / len(asked), 3) if asked else None,
            "wrong": sum(len(r["wrong"]) > 0 for r in rows)}


def summarise(rows: list[dict]) -> dict:
    """Totals, the wrong commands by kind, the latency, and the read share by robot, facing and occluder."""
    lat = np.array([r["latency_s"] for r in rows if r["latency_s"] is not None], float)
    wrong: dict[str, int] = {}
    for r in rows:
        for c in r["wrong"]:
            wrong[c] = wrong.get(c, 0) + 1
    misses: dict[str, int] = {}
    for r in rows:
        for k, v in r["misses"].items():
            misses[k] = misses.get(k, 0) + v
    go_to_err = np.array([g[1] for r in rows for g in r["go_to"]], float)
    return {
        **_rates(rows),
        "go_to_off": sum(r["go_to_off"] for r in rows),
        "go_to_error_m": ({"n": int(go_to_err.size), "p50": round(float(np.median(go_to_err)), 2),
                           "p90": round(float(np.quantile(go_to_err, 0.9)), 2),
                           "max": round(float(go_to_err.max()), 2)} if go_to_err.size else None),
        "wrong_commands": wrong, "wrong_stop": wrong.get("stop", 0), "wrong_go_to": wrong.get("go_to", 0),
        "latency_s": ({"p50": round(float(np.median(lat)), 3), "p90": round(float(np.quantile(lat, 0.9)), 3),
                       "max": round(float(lat.max()), 3)} if lat.size else None),
        "frames_lost_by_rule": misses,
        "by_robot": {k: _rates([r for r in rows if r["robot"] == k]) for k in ("messenger", "package")},
        "by_facing": {k: _rates([r for r in rows if _bin(r["turn_deg"]) == k]) for k, _ in FACING_BINS},
        "by_occluder": {k: _rates([r for r in rows if r["occluder"] == k])
                        for k in ("none", "shelf", "side_left", "side_right")},
        "by_distance": {f"{a:g}-{b:g} m": _rates([r for r in rows if a <= r["distance_m"] < b])
                        for a, b in ((1.5, 2.5), (2.5, 3.5), (3.5, 4.5), (4.5, 6.01))},
    }


def format_summary(s: dict, split: str, seed: int) -> str:
    lines = [f"waggle eval --humans ({split} seeds {seed}+): {s['people']} people, {s['with_a_command']} showing a "
             f"command: read {s['read']} ({100 * (s['read_share'] or 0):.0f} %); wrong commands: stop "
             f"{s['wrong_stop']}, go_to {s['wrong_go_to']}, all {sum(s['wrong_commands'].values())} "
             f"({s['wrong_commands'] or 'none'})"]
    if s["go_to_error_m"]:
        e = s["go_to_error_m"]
        lines.append(f"go_to placed from where her arm meets the floor: p50 {e['p50']:.2f} m, p90 {e['p90']:.2f} m, "
                     f"max {e['max']:.2f} m over {e['n']}; {s['go_to_off']} placed {GO_TO_OFF_M:g} m or more off")
    if s["latency_s"]:
        lat = s["latency_s"]
        lines.append(f"latency from her arms reaching the pose: p50 {lat['p50']:.2f} s, p90 {lat['p90']:.2f} s, "
                     f"max {lat['max']:.2f} s")
    for group in ("by_robot", "by_facing", "by_occluder", "by_distance"):
        cells = "; ".join(f"{k} {v['read']}/{v['with_a_command']}" for k, v in s[group].items())
        lines.append(f"read {group[3:]}: {cells}")
    lines.append("frames without landmarks, by the envelope's rule: "
                 + (", ".join(f"{k} {v}" for k, v in sorted(s["frames_lost_by_rule"].items())) or "none"))
    return "\n".join(lines)
