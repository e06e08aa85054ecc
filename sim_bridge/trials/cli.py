"""``waggle trials``: random missions on any map, judged as the demo judges its own.

    waggle trials --map testbed|FILE --n N --seed S [--workers W] [--processes] [--json OUT] [--png DIR]

Mission ``i`` uses seed ``S + i``: its placement (:mod:`sim_bridge.trials.placement`), its command order
and the simulator's noise all come from it, so a mission is reproduced by its seed. Prints one line per
mission as it ends and a per-phase tally with the failure reasons; ``--json`` writes the summary
(:func:`sim_bridge.trials.runner.tally`) with every mission's record; ``--png`` copies the top view of each
failed mission there.

The JSON is written again after every mission, with ``"complete": false`` until the last one ends: a long
batch that is stopped (Ctrl-C, a lost machine) keeps the missions it finished, and its partial file says so.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import shlex
import shutil
import sys
import tempfile
import time
from pathlib import Path

from shared.args import ArgumentParser
from shared.machine import machine_info

_CTX = None  # the worker's MapContext (built once per worker process)


def build_parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog="waggle trials", description=__doc__.splitlines()[0])
    p.add_argument("--map", default="testbed", help="testbed (the simulator's hall) or a ROS map_server YAML")
    p.add_argument("--n", type=int, default=10, help="missions (default 10)")
    p.add_argument("--seed", type=int, default=1, help="seed of the first mission (default 1)")
    p.add_argument("--workers", type=int, default=1, help="missions run side by side (default 1)")
    p.add_argument("--processes", action="store_true",
                   help="run each mission through waggle demo (every service its own process over zenoh) "
                        "instead of in-process lock-step")
    p.add_argument("--json", metavar="OUT", help="write the summary and every mission's record here")
    p.add_argument("--png", metavar="DIR", help="copy the top view of each failed mission here")
    p.add_argument("--out", metavar="DIR", help="keep every mission's files here (default: a temporary folder)")
    p.add_argument("--wall-timeout", type=float, default=900.0, help="wall seconds per mission (default 900)")
    p.add_argument("--log-level", default="WARNING", type=str.upper, choices=("DEBUG", "INFO", "WARNING", "ERROR"),
                   help="the in-process services' log level, in each mission's run/log.txt (default WARNING)")
    return p


def _init(map_ref: str) -> None:
    global _CTX
    from sim_bridge.trials.runner import MapContext

    _CTX = MapContext(map_ref)


def _run(job: tuple) -> dict:
    from sim_bridge.trials.runner import run_one

    seed, out_dir, processes, wall_timeout_s, log_level = job
    try:
        return run_one(_CTX, seed, Path(out_dir), processes, wall_timeout_s=wall_timeout_s, log_level=log_level)
    except Exception as exc:  # noqa: BLE001 - one broken mission is a failed mission, not a lost run
        return {"seed": seed, "success": False, "phase": "error", "reason": f"{type(exc).__name__}: {exc}",
                "wall_s": 0.0}


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from sim_bridge.trials.runner import map_reference, tally

    if not 1 <= args.n <= 10000:
        print("waggle trials: --n must be in [1, 10000]", file=sys.stderr)
        return 2
    if not 1 <= args.workers <= 64:
        print("waggle trials: --workers must be in [1, 64]", file=sys.stderr)
        return 2
    if args.processes and args.workers != 1:
        print("waggle trials: --processes runs one mission at a time (each is 13 processes)", file=sys.stderr)
        return 2
    try:
        map_ref = map_reference(args.map)
        _init(map_ref)
    except (ValueError, OSError) as exc:
        print(f"waggle trials: {exc}", file=sys.stderr)
        return 2
    out_dir = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="waggle-trials-"))
    machine = machine_info()
    mode = "processes over zenoh" if args.processes else "in-process lock-step"
    print(f"waggle trials: {args.n} missions on {args.map} (seeds {args.seed}..{args.seed + args.n - 1}), {mode}, "
          f"{args.workers} worker(s); files in {out_dir}; {machine['cores']} cores, load {machine['load_avg'][0]}",
          flush=True)
    jobs = [(args.seed + i, str(out_dir), args.processes, args.wall_timeout, args.log_level) for i in range(args.n)]
    wall0 = time.monotonic()
    records = []

    def summarise(complete: bool) -> dict:
        ordered = sorted(records, key=lambda r: r["seed"])
        summary = tally(ordered)
        summary.update(command="waggle trials " + shlex.join(sys.argv[1:] if argv is None else argv), map=args.map,
                       mode=mode, seeds=[args.seed, args.seed + args.n - 1], workers=args.workers,
                       wall_s=round(time.monotonic() - wall0, 1), complete=complete,
                       machine=dict(machine, load_avg_end=machine_info()["load_avg"]))
        if args.json:
            _write_json(Path(args.json), dict(summary, records=ordered))
        return summary

    def report(rec: dict) -> None:
        records.append(rec)
        verdict = "ok  " if rec["success"] else "FAIL"
        what = (f"goal {rec['goal_error_m']:.2f} m off" if rec.get("goal_error_m") is not None else "")
        why = "" if rec["success"] else f" at {rec['phase']}: {rec['reason'][:240]}"
        print(f"[{len(records):>3}/{args.n}] seed {rec['seed']:>5} {verdict} {rec.get('wall_s', 0):6.0f} s wall "
              f"order {','.join(rec.get('order', []))} {what}{why}", flush=True)
        if len(records) < args.n:
            summarise(complete=False)

    try:
        if args.workers == 1:
            for job in jobs:
                report(_run(job))
        else:
            with multiprocessing.get_context("spawn").Pool(args.workers, initializer=_init,
                                                           initargs=(map_ref,)) as pool:
                for rec in pool.imap_unordered(_run, jobs):
                    report(rec)
    except KeyboardInterrupt:
        summarise(complete=False)
        print(f"\nwaggle trials: stopped after {len(records)} of {args.n} missions"
              + (f"; {args.json} has them (complete: false)" if args.json else ""), file=sys.stderr)
        return 130
    summary = summarise(complete=True)
    print(f"waggle trials: {summary['succeeded']}/{summary['missions']} missions succeeded "
          f"({summary['success_rate']:.0%}) in {summary['wall_s']:.0f} s wall")
    for phase, c in summary["by_phase"].items():
        print(f"  {phase:<17} ok {c['ok']:>4}  failed {c['failed']:>4}")
    for f in summary["failures"]:
        print(f"  seed {f['seed']}: {f['phase']}: {f['reason'][:300]}")
    if args.png:
        png_dir = Path(args.png)
        png_dir.mkdir(parents=True, exist_ok=True)
        for r in records:
            if not r["success"] and r.get("topview") and Path(r["topview"]).is_file():
                shutil.copy(r["topview"], png_dir / f"mission_{r['seed']}.png")
    return 0


def _write_json(path: Path, doc: dict) -> None:
    """Write ``doc`` to ``path`` whole or not at all (a reader never sees half a file)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".part")
    tmp.write_text(json.dumps(doc, indent=2) + "\n")
    tmp.replace(path)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
