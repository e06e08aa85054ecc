"""``waggle bench [NAME ...]``: run the speed benchmarks and print their figures.

Each benchmark lives beside the code it measures and prints its own
figures; this command only finds and runs them, so there is one way to
reproduce every speed figure in the README. Speed is measured here, never in
unit tests. Options after a single NAME go to that benchmark, e.g.
``waggle bench plan --map FILE --pairs 4``.
"""

from __future__ import annotations

import importlib
import sys
import time

from shared.args import ArgumentParser

#: name -> (module with main(argv) -> int, what it measures)
BENCHMARKS: dict[str, tuple[str, str]] = {
    "render": ("sim_bridge.bench", "simulator RGB-D render ms/frame (640x480)"),
    "detect": ("sim_bridge.checks.detect_bench", "builtin detector ms/frame (640x480)"),
    "track": ("services.track.bench", "frame-in to track-estimate-out latency through zenoh"),
    "plan": ("services.plan.bench", "A* corner to corner on depot.yaml (or --map), beside Python A*; DWA step"),
    "pose": ("services.pose.bench", "MediaPipe pose frames/s (640x480)"),
    "messages": ("shared.codec_bench", "message encode/decode us (scan, odometry, detections, landmarks)"),
}


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="waggle bench", description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", metavar="NAME",
                        help=f"benchmarks to run (default all): {', '.join(BENCHMARKS)}")
    args, rest = parser.parse_known_args(argv)
    if rest and len(args.names) != 1:
        parser.error(f"options {' '.join(rest)!r} go to one benchmark: give exactly one NAME before them")
    unknown = [n for n in args.names if n not in BENCHMARKS]
    if unknown:
        parser.error(f"unknown benchmark {unknown[0]!r}; choose from {', '.join(BENCHMARKS)}")
    names = args.names or list(BENCHMARKS)
    failures = 0
    usage = False  # a benchmark refused its input (exit status 2): so does this command
    for name in names:
        module_name, what = BENCHMARKS[name]
        print(f"== {name}: {what}", flush=True)
        started = time.monotonic()
        try:
            module = importlib.import_module(module_name)
            code = int(module.main(rest) or 0)
        except ModuleNotFoundError as exc:
            print(f"   skipped: {exc} (optional extra not installed?)")
            continue
        failures += code != 0
        usage |= code == 2
        print(f"   ({time.monotonic() - started:.1f} s)", flush=True)
    return 2 if usage else 1 if failures else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
