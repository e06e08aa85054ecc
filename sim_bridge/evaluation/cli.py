"""``waggle eval``'s command line."""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import time

from shared.args import ArgumentParser
from shared.machine import describe, load_avg, machine_info

from .grid import DEFAULT_ESTIMATOR, ESTIMATORS, PAPER_TABLE2, SPLITS, EvalParams, build_cases
from .runner import run_cases
from .summary import format_table, json_safe, summarize, write_plots


def _parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog="waggle eval",
                                description="the paper's experiment (Table 2) in the simulator, "
                                            "with the whole pipeline in-process")
    p.add_argument("--quick", action="store_true",
                   help="reduced grid: 8 cases at 15 Hz + 3x4 shape trials at 10 Hz")
    p.add_argument("--json", metavar="PATH", help="write the results object here")
    p.add_argument("--plots", metavar="DIR", help="write PNG plots (figs. 9, 11, 12, 13) here")
    p.add_argument("--split", choices=tuple(SPLITS), default="report",
                   help="report: the published grid (seed 0, the paper's 16 directions); development: seed 1 and 8 "
                        "other directions, where defaults are chosen (default report)")
    p.add_argument("--seed", type=int, default=None, help="override the split's seed")
    p.add_argument("--noise", choices=("default", "off", "both"), default="default")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="processes (default: cores)")
    p.add_argument("--detector", choices=("builtin", "truth"), default="builtin",
                   help="builtin ONNX detector (default) or the renderer's ground-truth boxes (diagnosis only)")
    p.add_argument("--rate", type=float, default=None,
                   help="camera rate [Hz] (default 30, quick 15); the messenger control runs at 60 Hz")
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
    p.add_argument("--approach", action="store_true",
                   help="instead: direction cases where the messenger starts 3-6 m away at any heading, finds the "
                        "package robot, approaches and aligns by itself, then draws (the real services in "
                        "lock-step on the testbed map; sim_bridge.evaluation.approach)")
    p.add_argument("--out", metavar="DIR", help="--approach: keep every case's files here (default: a temporary "
                                               "folder)")
    p.add_argument("--humans", action="store_true",
                   help="instead: the pose vocabulary read off random people (1.5-1.9 m, 1.5-6 m away, any heading, "
                        "some partly hidden) under MediaPipe's envelope (sim_bridge.evaluation.humans)")
    p.add_argument("--people", type=int, default=240, help="--humans: how many (default 240)")
    p.add_argument("--no-progress", action="store_true")
    return p


def _main_humans(args) -> int:
    from .humans import SEEDS, format_summary, run_people, summarise

    if not 1 <= args.people <= 100000:
        print("waggle eval: --people must lie in [1, 100000]", file=sys.stderr)
        return 2
    seed = SEEDS[args.split] if args.seed is None else args.seed
    machine = machine_info()
    print(f"waggle eval --humans: {args.people} people, split {args.split} (seed {seed}) on {describe(machine)}",
          flush=True)
    t0 = time.perf_counter()

    def progress(done: int, n: int) -> None:
        if not args.no_progress:
            print(f"  {done}/{n} people, {time.perf_counter() - t0:.0f} s", flush=True)

    rows = run_people(args.people, seed, progress=progress)
    summary = summarise(rows)
    wall = time.perf_counter() - t0
    text = format_summary(summary, args.split, seed) + f"\nwall time: {wall:.0f} s\n"
    print(text, flush=True)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump({"settings": {"split": args.split, "seed": seed, "people": args.people}, "summary": summary,
                       "people": rows, "wall_s": round(wall, 1), "machine": dict(machine, load_avg_end=load_avg())},
                      fh, indent=1)
        print(f"wrote {args.json}")
    if args.table:
        with open(args.table, "w", encoding="utf-8") as fh:
            fh.write(text)
    return 0


def _main_approach(args, seed: int, directions) -> int:
    import tempfile
    from pathlib import Path

    from .approach import approach_cases, format_approach, run_approach, summarize_approach, write_json

    cases = approach_cases(seed, directions)
    out_dir = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="waggle-eval-approach-"))
    machine = machine_info()
    print(f"waggle eval --approach: {len(cases)} cases, split {args.split} (seed {seed}), {args.workers} workers on "
          f"{describe(machine)}; files in {out_dir}", flush=True)
    t0 = time.perf_counter()
    records = run_approach(cases, out_dir, workers=min(args.workers, len(cases)), progress=not args.no_progress)
    summary = summarize_approach(records)
    wall = time.perf_counter() - t0
    text = format_approach(summary) + f"\nwall time: {wall:.0f} s for {len(cases)} cases with {args.workers} workers\n"
    print(text, flush=True)
    if args.json:
        write_json(args.json, summary, records, {
            "settings": {"split": args.split, "seed": seed, "directions_deg": list(directions), "map": "testbed",
                         "mode": "in-process lock-step, the real services"},
            "wall_s": round(wall, 1), "machine": dict(machine, load_avg_end=load_avg())})
        print(f"wrote {args.json}")
    if args.table:
        with open(args.table, "w", encoding="utf-8") as fh:
            fh.write(text)
    return 0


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
    if args.humans:
        return _main_humans(args)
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
    seed, split_directions = SPLITS[args.split]
    seed = seed if args.seed is None else args.seed
    if args.approach:
        return _main_approach(args, seed, directions or (split_directions[::4] if args.quick else split_directions))
    if directions is None and not args.quick:
        directions = split_directions
    cases = build_cases(seed, args.quick, trials, base.standoff_m, directions, speeds)
    noises = ("default", "off") if args.noise == "both" else (args.noise,)
    machine = machine_info()
    print(f"waggle eval: {len(cases)} cases, split {args.split} (seed {seed}), {args.workers} workers on "
          f"{describe(machine)}", flush=True)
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
        summary["settings"] = {"split": args.split, "seed": seed, "quick": bool(args.quick), "detector": args.detector,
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
        top["machine"] = dict(machine, load_avg_end=load_avg())
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(json_safe(top), fh, indent=1)
        print(f"wrote {args.json}")
    if args.table:
        with open(args.table, "w", encoding="utf-8") as fh:
            fh.write("\n".join(tables))
    if args.records:
        with open(args.records, "w", encoding="utf-8") as fh:
            for noise, recs in all_records.items():
                for r in recs:
                    fh.write(json.dumps(json_safe({"noise": noise, **r})) + "\n")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
