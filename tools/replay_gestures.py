"""Replay the decoder on the triangles of finished ``waggle demo`` runs, with each direction estimator.

    python tools/replay_gestures.py DEMO_OUT [DEMO_OUT ...]

Reads ``gestures.json`` (the classified traces) and the direction the messenger told (its dance log line
``triangle: r=... theta=...``) from each run's output folder, decodes the triangle with the decoder's
default (the paper's eqs. 8-9, the centroid a time average, and the segmenter's T), with the paper's own
eqs. 8-9 and with the triangle fit, and prints per run and in
total how far each decoded direction is from the told one. (Told, not intended: the messenger's own odometry
error is not the package robot's to fix.)
"""

from __future__ import annotations

import json
import math
import re
import sys
from pathlib import Path

TOLD = re.compile(r"triangle: r=([\d.]+) m theta=([-\d.]+) deg")


def main(argv: list[str] | None = None) -> int:
    from services.decode.decoder import DecodeError, DecodeParams, decode_trace
    from shared.messages import GestureTrace

    runs = argv if argv is not None else sys.argv[1:]
    if not runs:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    methods = {"default (timed)": DecodeParams(), "paper": DecodeParams(theta_method="paper"),
               "fit": DecodeParams(theta_method="fit", duration_method="motion")}
    errors: dict[str, list[float]] = {m: [] for m in methods}
    closer = 0
    for run in runs:
        folder = Path(run)
        try:
            gestures = json.loads((folder / "gestures.json").read_text())["gestures"]
            told = TOLD.findall((folder / "logs" / "messenger" / "dance-1.log").read_text())
        except (OSError, ValueError, KeyError) as exc:
            print(f"{run}: skipped ({exc})")
            continue
        triangles = [g for g in gestures if g["shape"] == "triangle"]
        if not triangles or not told:
            print(f"{run}: skipped (no triangle, or no told direction in the dance log)")
            continue
        fields = GestureTrace.__dataclass_fields__
        trace = GestureTrace(**{k: v for k, v in triangles[0]["trace"].items() if k in fields})
        told_deg = float(told[0][1])
        line = [f"{run}: told {told_deg:.1f} deg"]
        per_run = {}
        for name, params in methods.items():
            try:
                d = decode_trace(trace, None, params)
            except DecodeError as exc:
                line.append(f"{name}: {exc}")
                continue
            e = math.degrees(math.remainder(d.theta_rad - math.radians(told_deg), 2 * math.pi))
            per_run[name] = e
            errors[name].append(e)
            line.append(f"{name} {math.degrees(d.theta_rad):.1f} ({e:+.1f})")
        if {"default (timed)", "fit"} <= per_run.keys() and abs(per_run["default (timed)"]) < abs(per_run["fit"]):
            closer += 1
        print("; ".join(line))
    n = min(len(v) for v in errors.values())
    for name, v in errors.items():
        if v:
            print(f"{name}: RMS {math.sqrt(sum(e * e for e in v) / len(v)):.2f} deg from the told direction "
                  f"over {len(v)} triangles")
    if n:
        print(f"the default was closer to the told direction on {closer} of {n}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
