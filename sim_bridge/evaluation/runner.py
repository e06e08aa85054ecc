"""Many trials, in worker processes, with a progress line."""

from __future__ import annotations

import dataclasses
import math
import multiprocessing
import sys
import time
from typing import Any

from shared import equations

from .grid import Case, EvalParams
from .trial import _make_detector, run_case


def _worker(job: tuple[Case, EvalParams]) -> dict[str, Any]:
    case, params = job
    return run_case(case, params)


def params_for(case: Case, params: EvalParams, shape_rate_hz: float | None = None) -> EvalParams:
    """The settings of one case: shape trials may run their camera at ``shape_rate_hz`` (classification
    needs no sub-frame timing; this halves their cost)."""
    if case.kind == "shape" and shape_rate_hz:
        return dataclasses.replace(params, rate_hz=float(shape_rate_hz))
    return params


def _progress(done: int, total: int, t0: float, label: str) -> None:
    elapsed = time.perf_counter() - t0
    eta = elapsed / done * (total - done) if done else float("nan")
    width = 30
    filled = int(width * done / total) if total else width
    eta_s = f"{eta:5.0f}s" if math.isfinite(eta) else "    ?"
    sys.stderr.write(f"\r{label} [{'#' * filled}{'.' * (width - filled)}] {done}/{total} cases "
                     f"{elapsed:5.0f}s elapsed, ETA {eta_s}")
    if done == total:
        sys.stderr.write("\n")
    sys.stderr.flush()


def run_cases(cases: list[Case], params: EvalParams, workers: int = 1, progress: bool = True,
              label: str = "eval", shape_rate_hz: float | None = None) -> list[dict[str, Any]]:
    """Run cases (in ``workers`` processes when > 1); records come back in case order."""
    t0 = time.perf_counter()
    out: list[dict[str, Any] | None] = [None] * len(cases)
    if progress:
        _progress(0, len(cases), t0, label)
    jobs = [(c, params_for(c, params, shape_rate_hz)) for c in cases]
    # longest first, so the pool does not end on one straggler
    order = sorted(range(len(cases)), key=lambda i: -float(equations.triangle_duration_s(cases[i].speed_m_s)))
    if workers <= 1:
        detector = _make_detector(params)
        for n, i in enumerate(order, 1):
            out[i] = run_case(*jobs[i], detector)
            if progress:
                _progress(n, len(cases), t0, label)
    else:
        ctx = multiprocessing.get_context("fork")
        with ctx.Pool(workers) as pool:
            for n, rec in enumerate(pool.imap_unordered(_worker, [jobs[i] for i in order]), 1):
                out[rec["index"]] = rec
                if progress:
                    _progress(n, len(cases), t0, label)
    return [r for r in out if r is not None]
