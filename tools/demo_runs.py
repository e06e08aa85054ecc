"""Run ``waggle demo`` several times back to back and tally the outcomes (how reliable the mission is).

    python tools/demo_runs.py --runs 5 --out demo_runs [-- extra waggle demo flags]

Each run writes its own ``<out>/run<i>/`` (report.json, topview.png, logs). Prints one line per run as it
ends, then the success count, wall times and decoded-goal errors; exits 0 only if every run succeeded.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--out", default="demo_runs")
    parser.add_argument("demo_args", nargs="*", help="passed to waggle demo (after --)")
    args = parser.parse_args(argv)
    if args.runs < 1:
        parser.error("--runs must be >= 1")
    results = []
    for i in range(1, args.runs + 1):
        out = Path(args.out) / f"run{i}"
        start = time.monotonic()
        proc = subprocess.run([sys.executable, "-m", "shared.cli", "demo", "--out", str(out), *args.demo_args],
                              capture_output=True, text=True)
        try:
            report = json.loads((out / "report.json").read_text())
        except (OSError, ValueError):
            report = {"success": False, "failure": {"phase": "no report", "seen": proc.stderr[-300:]}}
        report["exit"] = proc.returncode
        results.append(report)
        failure = report.get("failure") or {}
        goal = (report.get("goal") or {}).get("error_m")
        print(f"run {i}/{args.runs}: {'SUCCESS' if report['success'] else 'FAILED in ' + str(failure.get('phase'))}"
              f" exit {proc.returncode}, {report.get('wall_s', time.monotonic() - start):.0f} s wall"
              + (f", goal error {goal:.2f} m" if goal is not None else "")
              + ("" if report["success"] else f"; saw {failure.get('seen', '')[:200]}"), flush=True)
    ok = [r for r in results if r["success"]]
    walls = [r["wall_s"] for r in results if "wall_s" in r]
    errors = [r["goal"]["error_m"] for r in results if (r.get("goal") or {}).get("error_m") is not None]
    print(f"{len(ok)}/{len(results)} runs succeeded"
          + (f"; wall {min(walls):.0f}-{max(walls):.0f} s (median {statistics.median(walls):.0f})" if walls else "")
          + (f"; goal error {min(errors):.2f}-{max(errors):.2f} m" if errors else ""))
    return 0 if len(ok) == len(results) else 1


if __name__ == "__main__":
    sys.exit(main())
