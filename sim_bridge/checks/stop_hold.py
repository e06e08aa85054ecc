"""How long the stop pose must hold: its latency against false stops, on the simulator's humans.

    python -m sim_bridge.checks.stop_hold [--holds 0.2,0.3,0.4,0.5] [--trials 40] [--split development|report]

For each candidate hold of the stop pose it measures, with the simulator's landmark noise and the package
robot's camera (0.9 m up, 15 deg down, 15 Hz):

* **latency**: a person 4.1-4.9 m away (where she gives the stop: the package robot follows people at 4.5 m,
  where its camera has her face in frame), roughly facing the camera, goes from ``neutral`` to ``stop_crossed``
  (limbs blending over the simulator's 0.5 s); the time from her arms reaching the pose to the debounced stop;
* **false stops**: the same person moving between every pair of the other poses of the vocabulary (blended
  the same way, 2 s each); any stop emitted is a false stop.

Seeds: ``development`` uses seeds 1000+, where the default is chosen; ``report`` seeds 2000+, where it is
then reported. Prints one line per hold and, with ``--json``, writes them.
"""

from __future__ import annotations

import itertools
import json
import math
import sys

import numpy as np

from services.pose.reader import CommandReader, ReaderParams
from services.pose.vocabulary import DebounceParams, all_poses
from shared.args import ArgumentParser
from shared.camera import intrinsics_from_fov
from shared.machine import machine_info
from shared.messages import PoseLandmarks
from sim_bridge import humans, render
from sim_bridge.world import BODY_BLEND_S

CAMERA = intrinsics_from_fov(640, 480, hfov_deg=69.0, mount_height_m=0.9, tilt_down_rad=math.radians(15.0))
FPS = 15.0  # the demo's package camera
SEEDS = {"development": 1000, "report": 2000}
DISTANCE_M = (4.1, 4.9)  # [m] from the camera: the follow distance (4.5 m) +- the judge's tolerance


def _reader(stop_hold_s: float) -> CommandReader:
    p = ReaderParams()
    return CommandReader(ReaderParams(classifier=p.classifier, pointing=p.pointing, body=p.body,
                                      debounce=DebounceParams(stop_hold_s=stop_hold_s)))


def _frames(rng, reader, poses: list, seconds_each: float, x: float, y: float, heading: float, t0: float = 0.0):
    """Feed a person blending through ``poses``; yields (stamp, command or None)."""
    noise = render.LandmarkNoise()
    t = t0
    for prev, cur in itertools.pairwise(poses):
        a, b = humans.pose_angles(prev), humans.pose_angles(cur)
        for i in range(int(seconds_each * FPS)):
            s = min(1.0, ((i + 1) / FPS) / BODY_BLEND_S)  # the pose at this frame's stamp
            pts = humans.human_landmarks_3d(a.lerp(b, s), x=x, y=y, heading=heading)
            lm = render.project_landmarks(pts, (0.0, 0.0, 0.0), CAMERA, None, noise, rng)
            t += 1.0 / FPS
            if lm is None:
                continue
            _, cmd = reader.update(PoseLandmarks(human="h", points=lm.tolist(), stamp=t), CAMERA, (0.0, 0.0, 0.0))
            yield t, cmd


def measure(stop_hold_s: float, trials: int, seed: int) -> dict:
    rng = np.random.default_rng(seed)
    latencies, missed = [], 0
    for _ in range(trials):
        x, y, heading = rng.uniform(*DISTANCE_M), rng.uniform(-0.4, 0.4), math.pi + rng.uniform(-0.4, 0.4)
        reader = _reader(stop_hold_s)
        seen = None
        # 2 s standing (neutral), then the stop: her limbs start blending at t = 2 s and reach the pose 0.5 s later
        for t, cmd in _frames(rng, reader, ["neutral", "neutral", "stop_crossed"], 2.0, x, y, heading):
            if cmd is not None and cmd.command == "stop":
                seen = t
                break
        if seen is None:
            missed += 1
        else:
            latencies.append(seen - (2.0 + BODY_BLEND_S))
    others = [n for n, d in all_poses().items() if d.command != "stop"]
    false_stops = transitions = 0
    for a, b in itertools.permutations(others, 2):
        x, y, heading = rng.uniform(*DISTANCE_M), rng.uniform(-0.4, 0.4), math.pi + rng.uniform(-0.4, 0.4)
        reader = _reader(stop_hold_s)
        transitions += 1
        false_stops += any(c is not None and c.command == "stop" for _, c in _frames(rng, reader, [a, b], 2.0, x, y,
                                                                                       heading))
    lat = np.array(latencies) if latencies else np.array([math.nan])
    return {"stop_hold_s": stop_hold_s, "trials": trials, "missed": missed,
            "latency_s": {"p50": round(float(np.median(lat)), 3), "p90": round(float(np.quantile(lat, 0.9)), 3),
                          "max": round(float(lat.max()), 3)},
            "transitions": transitions, "false_stops": int(false_stops)}


def main(argv: list[str] | None = None) -> int:
    p = ArgumentParser(prog="python -m sim_bridge.checks.stop_hold", description=__doc__.splitlines()[0])
    p.add_argument("--holds", default="0.2,0.3,0.4,0.5", help="candidate stop holds [s], comma-separated")
    p.add_argument("--trials", type=int, default=40, help="stop gestures per hold (default 40)")
    p.add_argument("--split", choices=sorted(SEEDS), default="development")
    p.add_argument("--json", help="also write the rows here")
    args = p.parse_args(argv)
    try:
        holds = [float(h) for h in args.holds.split(",")]
    except ValueError:
        p.error(f"--holds {args.holds!r}: expected seconds, comma-separated")
    if not all(0.0 < h <= 2.0 for h in holds) or args.trials < 1:
        p.error("holds must lie in (0, 2] s and --trials be >= 1")
    rows = []
    for h in holds:
        row = measure(h, args.trials, SEEDS[args.split])
        rows.append(row)
        lat = row["latency_s"]
        print(f"stop hold {h:.2f} s ({args.split}): latency p50 {lat['p50']:.3f} s, p90 {lat['p90']:.3f} s, "
              f"max {lat['max']:.3f} s; missed {row['missed']}/{row['trials']}; false stops "
              f"{row['false_stops']}/{row['transitions']} transitions", flush=True)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump({"split": args.split, "rows": rows, "machine": machine_info()}, fh, indent=2)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
