"""``waggle classify calibrate``: fit the robust classifier from simulated traces.

Traces come from :mod:`services.classify.synthetic` (the messenger's true
path with odometry-like drift, RGB-D depth jitter growing with range²,
dropouts and outliers), at the paper's four speeds, ranges of 1.5–4 m, random
orientations and noise levels from none to 1.5× the default. Half the trials
fit the model (per class: mean and covariance of the features), the other
half — different random draws — choose the threshold and measure the
held-out accuracy of every single feature, of the combination and of the
paper's bands. The numbers land in the config's ``calibration`` block.

Examples
--------
>>> cfg, report = calibrate(seed=1, trials=6)      # tiny: just shows the API
>>> sorted(cfg.robust.classes)
['circle', 'square', 'triangle']
>>> 0.0 < cfg.robust.threshold < 1.0
True
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from services.classify.classifier import (
    FEATURES,
    SHAPES,
    ClassifierConfig,
    ClassModel,
    PaperParams,
    RobustParams,
    classify_features,
    classify_paper,
    robust_features,
)
from services.classify.features import PrepParams, ShapeFeatures, TraceRejected
from services.classify.synthetic import NoiseModel, synth_trace

SPEEDS_M_S = (0.05, 0.08, 0.1, 0.2)
#: Costs used to pick the threshold: a wrong shape moves a robot, an unknown only asks again.
WRONG_COST, UNKNOWN_COST = 3.0, 1.0


@dataclass(frozen=True)
class CalibrationParams:
    """How the calibration set is drawn.

    Parameters
    ----------
    trials : int
        Traces per shape in each of the fit and held-out halves.
    noise_scales : tuple of float
        Noise levels (multiples of the default :class:`NoiseModel`), drawn uniformly.
    thresholds : tuple of float
        Candidate confidence thresholds.
    """

    trials: int = 200
    noise_scales: tuple[float, ...] = (0.0, 0.5, 1.0, 1.0, 1.5)
    thresholds: tuple[float, ...] = tuple(np.round(np.arange(0.40, 0.96, 0.05), 2))


def _draw(rng: np.random.Generator, shape: str, params: CalibrationParams):
    scale = float(rng.choice(params.noise_scales))
    noise = NoiseModel().scaled(scale) if scale > 0 else NoiseModel.off()
    noise = dataclasses.replace(noise, rate_hz=float(rng.uniform(10.0, 30.0)))
    return synth_trace(shape, rng, noise=noise, speed_m_s=float(rng.choice(SPEEDS_M_S))), scale


def simulate_features(seed: int, trials: int, params: CalibrationParams, prep: PrepParams,
                      progress: Callable[[int, int], None] | None = None) -> list[tuple[str, ShapeFeatures | None, float, object]]:
    """Features of ``trials`` simulated traces per shape: (shape, features or None if rejected, noise, trace)."""
    rng = np.random.default_rng(seed)
    out = []
    total = trials * len(SHAPES)
    for _ in range(trials):
        for shape in SHAPES:
            trace, scale = _draw(rng, shape, params)
            try:
                feats = robust_features(trace.t, trace.x, trace.y, prep)
            except (TraceRejected, ValueError):
                feats = None
            out.append((shape, feats, scale, trace))
            if progress:
                progress(len(out), total)
    return out


def fit_models(samples, features: tuple[str, ...]) -> dict[str, ClassModel]:
    """Per-class mean and covariance of the features of the accepted samples."""
    models = {}
    for shape in SHAPES:
        rows = np.array([f.vector(features) for s, f, *_ in samples if s == shape and f is not None])
        if rows.shape[0] < len(features) + 2:
            raise ValueError(f"too few usable {shape} traces ({rows.shape[0]}) to fit a model")
        cov = np.atleast_2d(np.cov(rows, rowvar=False))
        models[shape] = ClassModel(tuple(rows.mean(axis=0).tolist()), tuple(tuple(r) for r in cov.tolist()))
    return models


def _evaluate(samples, params: RobustParams) -> dict[str, float]:
    right = wrong = unknown = 0
    for shape, feats, *_ in samples:
        pred = classify_features(feats, params).shape if feats is not None else "unknown"
        right += pred == shape
        unknown += pred == "unknown"
        wrong += pred not in (shape, "unknown")
    n = max(1, len(samples))
    return {"accuracy": right / n, "wrong": wrong / n, "unknown": unknown / n}


def features_from_files(paths, prep: PrepParams) -> list[tuple[str, ShapeFeatures | None, float, object]]:
    """Samples from labelled trace files: the shape is the file name's first word (``square_07.csv``).

    For calibrating on traces recorded from the simulator pipeline (or a robot)
    instead of the synthetic model. Noise level is reported as -1 (unknown).
    """
    from types import SimpleNamespace

    from services.classify.trace_io import read_trace

    out = []
    for path in paths:
        shape = path.name.split("_")[0].split(".")[0].lower()
        if shape not in SHAPES:
            raise ValueError(f"{path.name}: file name must start with one of {SHAPES}")
        t, x, y = read_trace(path)
        try:
            feats = robust_features(t, x, y, prep)
        except (TraceRejected, ValueError):
            feats = None
        out.append((shape, feats, -1.0, SimpleNamespace(t=t, x=x, y=y)))
    return out


def calibrate(seed: int = 0, trials: int = 200, params: CalibrationParams | None = None,
              base: ClassifierConfig | None = None, progress: Callable[[int, int], None] | None = None,
              samples: tuple[list, list] | None = None) -> tuple[ClassifierConfig, dict]:
    """Fit the robust classifier's models, gate and threshold; return the config and a report.

    ``samples`` = (fit, held-out) lists as from :func:`features_from_files` replaces the simulation.
    """
    params = dataclasses.replace(params or CalibrationParams(), trials=trials)
    base = base or ClassifierConfig()
    prep = base.robust.prep
    total = 2 * trials * len(SHAPES)

    def fit_progress(done, _n):
        if progress:
            progress(done, total)

    def held_progress(done, _n):
        if progress:
            progress(trials * len(SHAPES) + done, total)

    if samples is not None:
        fit_set, held_set = samples
    else:
        fit_set = simulate_features(seed, trials, params, prep, fit_progress)
        held_set = simulate_features(seed + 1_000_003, trials, params, prep, held_progress)
    models = fit_models(fit_set, FEATURES)
    # gate: the distance that 99.5 % of the fit set's correct-class traces stay within
    probe = dataclasses.replace(base.robust, classes=models, features=FEATURES, threshold=0.0, gate=1e9)
    from services.classify.classifier import class_scores

    dists = [class_scores(f.vector(FEATURES), probe)[1][s] for s, f, *_ in fit_set if f is not None]
    gate = float(max(3.5, np.quantile(dists, 0.995))) if dists else 4.5
    robust = dataclasses.replace(probe, gate=gate)
    # threshold: least cost on the held-out half; among equally good ones, the middle one
    costs, table = {}, {}
    for thr in params.thresholds:
        res = _evaluate(held_set, dataclasses.replace(robust, threshold=float(thr)))
        costs[float(thr)] = WRONG_COST * res["wrong"] + UNKNOWN_COST * res["unknown"]
        table[f"{thr:.2f}"] = res
    least = min(costs.values())
    tied = sorted(t for t, c in costs.items() if c <= least + 1e-12)
    best_t = tied[len(tied) // 2]
    robust = dataclasses.replace(robust, threshold=best_t)
    report = {
        "seed": seed,
        "trials_per_shape": trials,
        "source": "files" if samples is not None else "synthetic",
        "noise_scales": list(params.noise_scales) if samples is None else [],
        "gate": round(gate, 4),
        "threshold": best_t,
        "held_out": _evaluate(held_set, robust),
        "held_out_by_threshold": table,
        "rejected_traces_held_out": sum(f is None for _, f, *_ in held_set),
    }
    # single features, same recipe, to justify the choice
    single = {}
    for name in (*FEATURES, "solidity"):
        m = fit_models(fit_set, (name,))
        p1 = dataclasses.replace(robust, features=(name,), classes=m, gate=1e9, threshold=0.0)
        single[name] = round(_evaluate(held_set, p1)["accuracy"], 4)
    report["single_feature_accuracy"] = single
    paper_right = sum(classify_paper(tr.t, tr.x, tr.y, base.paper, prep).shape == s for s, _, _, tr in held_set)
    report["paper_accuracy_held_out"] = round(paper_right / max(1, len(held_set)), 4)
    # by noise level
    by_noise = {}
    for scale in sorted(set(params.noise_scales)):
        subset = [row for row in held_set if row[2] == scale]
        if subset:
            by_noise[f"{scale:g}"] = _evaluate(subset, robust)
    report["held_out_by_noise"] = by_noise
    for k in ("held_out",):
        report[k] = {a: round(b, 4) for a, b in report[k].items()}
    config = ClassifierConfig(robust=robust, paper=base.paper if base else PaperParams(), calibration=report)
    return config, report


def _bar(done: int, total: int) -> None:
    width = 30
    step = max(1, total // 50)
    if done % step and done < total:
        return
    filled = int(width * done / max(1, total))
    sys.stderr.write(f"\rcalibrating [{'#' * filled}{'.' * (width - filled)}] {done}/{total} traces")
    if done >= total:
        sys.stderr.write("\n")
    sys.stderr.flush()


def main(argv: list[str]) -> int:
    """``waggle classify calibrate [--out FILE] [--seed N] [--trials N]``."""
    import argparse

    from services.classify.classifier import DEFAULT_CONFIG_PATH, load_config, save_config

    parser = argparse.ArgumentParser(prog="waggle classify calibrate",
                                     description="fit the robust classifier's thresholds from simulated traces")
    parser.add_argument("--out", default=str(DEFAULT_CONFIG_PATH), help="config file to write (.json or .yaml)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--trials", type=int, default=200, help="traces per shape in each half (default 200)")
    parser.add_argument("--base", default=None, help="config whose prep/paper settings to keep (default: shipped)")
    parser.add_argument("--traces", default=None, metavar="DIR",
                        help="calibrate from labelled trace files DIR/<shape>_*.csv|jsonl (e.g. recorded from the "
                             "simulator) instead of the synthetic model; alternate files fit / hold out")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    if args.trials < 5:
        print("waggle classify calibrate: --trials must be at least 5", file=sys.stderr)
        return 2
    try:
        base = load_config(args.base)
    except (OSError, ValueError) as exc:
        print(f"waggle classify calibrate: {exc}", file=sys.stderr)
        return 2
    base = ClassifierConfig(robust=dataclasses.replace(RobustParams(), prep=base.robust.prep), paper=base.paper)
    samples = None
    if args.traces:
        from pathlib import Path

        from services.classify.trace_io import TraceFileError

        files = sorted(p for p in Path(args.traces).glob("*") if p.suffix.lower() in (".csv", ".jsonl"))
        try:
            rows = features_from_files(files, base.robust.prep)
        except (TraceFileError, ValueError) as exc:
            print(f"waggle classify calibrate: {exc}", file=sys.stderr)
            return 2
        if len(rows) < 10:
            print(f"waggle classify calibrate: {args.traces}: too few trace files ({len(rows)})", file=sys.stderr)
            return 2
        samples = (rows[0::2], rows[1::2])
    try:
        config, report = calibrate(args.seed, args.trials, base=base, progress=None if args.quiet else _bar,
                                   samples=samples)
    except ValueError as exc:
        print(f"waggle classify calibrate: {exc}", file=sys.stderr)
        return 2
    try:
        save_config(config, args.out)
    except OSError as exc:
        print(f"waggle classify calibrate: cannot write {args.out}: {exc}", file=sys.stderr)
        return 2
    held = report["held_out"]
    print(f"wrote {args.out}: threshold {report['threshold']:.2f}, gate {report['gate']:.2f}; held-out "
          f"accuracy {held['accuracy']:.4f} (wrong {held['wrong']:.4f}, unknown {held['unknown']:.4f}); "
          f"paper bands {report['paper_accuracy_held_out']:.4f}; single features {report['single_feature_accuracy']}")
    return 0
