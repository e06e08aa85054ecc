"""``waggle classify calibrate``: fit the robust classifier from simulated traces.

Traces come from :mod:`services.classify.synthetic` (the messenger's true
path with odometry-like drift, RGB-D depth jitter growing with range²,
dropouts and outliers), at the paper's four speeds, ranges of 1.5–4 m, random
orientations and noise levels from none to 1.5× the default. Three sets of
the same size, each drawn from its own seed (:data:`ROLE_SEED_OFFSETS`),
play three roles so that no figure is measured on data that chose it:

``calibration``
    fits the model (per class: mean and covariance of the features) and the
    distance gate;
``selection``
    chooses the confidence threshold (least cost, :data:`WRONG_COST` /
    :data:`UNKNOWN_COST`); its accuracy at the chosen threshold is kept as
    ``selection``, optimistic by construction;
``report``
    seen by neither: the accuracy of the combination, of every single
    feature, of the paper's bands, and by noise level.

The numbers, and the seed and size of every set, land in the config's
``calibration`` block. The shipped ``classifier_config.json`` is
``waggle classify calibrate --seed 0 --trials 200``.

Examples
--------
>>> cfg, report = calibrate(seed=1, trials=6)      # tiny: just shows the API
>>> sorted(cfg.robust.classes)
['circle', 'square', 'triangle']
>>> 0.0 < cfg.robust.threshold < 1.0
True
>>> [report["sets"][role]["seed"] for role in ROLES]
[1, 1000004, 2000007]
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
    class_scores,
    classify_features,
    classify_paper,
    robust_features,
)
from services.classify.features import PrepParams, ShapeFeatures, TraceRejected
from services.classify.synthetic import NoiseModel, synth_trace
from shared.args import ArgumentParser

SPEEDS_M_S = (0.05, 0.08, 0.1, 0.2)
#: Costs used to pick the threshold: a wrong shape moves a robot, an unknown only asks again.
WRONG_COST, UNKNOWN_COST = 3.0, 1.0
#: The three sets, in the order they are drawn.
ROLES = ("calibration", "selection", "report")
#: Each set's seed is ``seed`` plus its offset: three independent draws (selection keeps the old held-out seed).
ROLE_SEED_OFFSETS = {"calibration": 0, "selection": 1_000_003, "report": 2_000_006}

#: One sample: (shape, features or None if the trace was rejected, noise scale, trace with t, x, y).
Sample = tuple[str, ShapeFeatures | None, float, object]


@dataclass(frozen=True)
class CalibrationParams:
    """How the calibration sets are drawn.

    Parameters
    ----------
    trials : int
        Traces per shape in each of the three sets (calibration, selection, report).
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
                      progress: Callable[[int, int], None] | None = None) -> list[Sample]:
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


def fit_models(samples: list[Sample], features: tuple[str, ...]) -> dict[str, ClassModel]:
    """Per-class mean and covariance of the features of the accepted samples."""
    models = {}
    for shape in SHAPES:
        rows = np.array([f.vector(features) for s, f, *_ in samples if s == shape and f is not None])
        if rows.shape[0] < len(features) + 2:
            raise ValueError(f"too few usable {shape} traces ({rows.shape[0]}) to fit a model")
        cov = np.atleast_2d(np.cov(rows, rowvar=False))
        models[shape] = ClassModel(tuple(rows.mean(axis=0).tolist()), tuple(tuple(r) for r in cov.tolist()))
    return models


def evaluate(samples: list[Sample], params: RobustParams) -> dict[str, float]:
    """Fractions of ``samples`` classified right, wrong and unknown by the robust classifier (rejected: unknown).

    Examples
    --------
    >>> evaluate([("circle", None, 0.0, None)], RobustParams())
    {'accuracy': 0.0, 'wrong': 0.0, 'unknown': 1.0}
    """
    right = wrong = unknown = 0
    for shape, feats, *_ in samples:
        pred = classify_features(feats, params).shape if feats is not None else "unknown"
        right += pred == shape
        unknown += pred == "unknown"
        wrong += pred not in (shape, "unknown")
    n = max(1, len(samples))
    return {"accuracy": right / n, "wrong": wrong / n, "unknown": unknown / n}


def _rounded(res: dict[str, float]) -> dict[str, float]:
    return {k: round(v, 4) for k, v in res.items()}


def features_from_files(paths, prep: PrepParams) -> list[Sample]:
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


def split_three_ways(rows: list[Sample]) -> tuple[list[Sample], list[Sample], list[Sample]]:
    """Deal each shape's samples, in order, to the calibration, selection and report sets in turn.

    Examples
    --------
    >>> rows = [(s, None, -1.0, i) for i, s in enumerate(["circle"] * 4 + ["square"] * 2)]
    >>> [[r[3] for r in part] for part in split_three_ways(rows)]
    [[0, 3, 4], [1, 5], [2]]
    """
    parts: tuple[list[Sample], list[Sample], list[Sample]] = ([], [], [])
    dealt: dict[str, int] = {}
    for row in rows:
        i = dealt.get(row[0], 0)
        parts[i % 3].append(row)
        dealt[row[0]] = i + 1
    return parts


def _choose_threshold(selection: list[Sample], robust: RobustParams, thresholds) -> tuple[float, dict]:
    """Least cost on the selection set; among equally good thresholds, the middle one."""
    costs, table = {}, {}
    for thr in thresholds:
        res = evaluate(selection, dataclasses.replace(robust, threshold=float(thr)))
        costs[float(thr)] = WRONG_COST * res["wrong"] + UNKNOWN_COST * res["unknown"]
        table[f"{thr:.2f}"] = _rounded(res)
    least = min(costs.values())
    tied = sorted(t for t, c in costs.items() if c <= least + 1e-12)
    return tied[len(tied) // 2], table


def _set_record(rows: list[Sample], seed: int | None, use: str) -> dict:
    """What the config records about one set: its seed (synthetic only), size per shape, rejects and role."""
    rec = {} if seed is None else {"seed": seed}
    rec["traces_per_shape"] = {s: sum(r[0] == s for r in rows) for s in SHAPES}
    rec["rejected_traces"] = sum(r[1] is None for r in rows)
    rec["used_for"] = use
    return rec


def calibrate(seed: int = 0, trials: int = 200, params: CalibrationParams | None = None,
              base: ClassifierConfig | None = None, progress: Callable[[int, int], None] | None = None,
              samples: tuple[list[Sample], list[Sample], list[Sample]] | None = None) -> tuple[ClassifierConfig, dict]:
    """Fit the robust classifier's models, gate and threshold; return the config and a report.

    ``samples`` = (calibration, selection, report) lists as from :func:`features_from_files`
    (e.g. via :func:`split_three_ways`) replaces the simulation.
    """
    params = dataclasses.replace(params or CalibrationParams(), trials=trials)
    base = base or ClassifierConfig()
    prep = base.robust.prep
    per_set = trials * len(SHAPES)
    seeds = {role: seed + ROLE_SEED_OFFSETS[role] for role in ROLES}

    if samples is not None:
        fit_set, select_set, report_set = samples
    else:
        drawn = []
        for i, role in enumerate(ROLES):
            def role_progress(done, _n, first=i * per_set):
                if progress:
                    progress(first + done, len(ROLES) * per_set)

            drawn.append(simulate_features(seeds[role], trials, params, prep, role_progress))
        fit_set, select_set, report_set = drawn

    # calibration set: the models, and the gate = the distance that 99.5 % of its correct-class traces stay within
    models = fit_models(fit_set, FEATURES)
    probe = dataclasses.replace(base.robust, classes=models, features=FEATURES, threshold=0.0, gate=1e9)
    dists = [class_scores(f.vector(FEATURES), probe)[1][s] for s, f, *_ in fit_set if f is not None]
    gate = float(max(3.5, np.quantile(dists, 0.995))) if dists else 4.5
    robust = dataclasses.replace(probe, gate=gate)
    # selection set: the threshold
    best_t, table = _choose_threshold(select_set, robust, params.thresholds)
    robust = dataclasses.replace(robust, threshold=best_t)
    # report set: every figure quoted
    synthetic = samples is None
    uses = {"calibration": "per-shape Gaussians and the gate", "selection": "the confidence threshold",
            "report": "every accuracy quoted; seen by neither fit nor choice"}
    sets = {role: _set_record(rows, seeds[role] if synthetic else None, uses[role])
            for role, rows in zip(ROLES, (fit_set, select_set, report_set), strict=True)}
    report = {
        "seed": seed,
        "trials_per_shape": trials,
        "source": "synthetic" if synthetic else "files",
        "noise_scales": list(params.noise_scales) if synthetic else [],
        "sets": sets,
        "gate": round(gate, 4),
        "threshold": best_t,
        "selection": _rounded(evaluate(select_set, robust)),
        "selection_by_threshold": table,
        "report": _rounded(evaluate(report_set, robust)),
    }
    # single features, same recipe (fit on the calibration set, no gate or threshold), to justify the choice
    single = {}
    for name in (*FEATURES, "solidity"):
        p1 = dataclasses.replace(robust, features=(name,), classes=fit_models(fit_set, (name,)), gate=1e9,
                                 threshold=0.0)
        single[name] = round(evaluate(report_set, p1)["accuracy"], 4)
    report["single_feature_accuracy"] = single
    paper_right = sum(classify_paper(tr.t, tr.x, tr.y, base.paper, prep).shape == s for s, _, _, tr in report_set)
    report["paper_accuracy_report"] = round(paper_right / max(1, len(report_set)), 4)
    by_noise = {}
    for scale in sorted(set(params.noise_scales)) if synthetic else ():
        subset = [row for row in report_set if row[2] == scale]
        if subset:
            by_noise[f"{scale:g}"] = _rounded(evaluate(subset, robust))
    report["report_by_noise"] = by_noise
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

    from services.classify.classifier import DEFAULT_CONFIG_PATH, load_config, save_config

    parser = ArgumentParser(prog="waggle classify calibrate",
                                     description="fit the robust classifier's thresholds from simulated traces")
    parser.add_argument("--out", default=str(DEFAULT_CONFIG_PATH), help="config file to write (.json or .yaml)")
    parser.add_argument("--seed", type=int, default=0,
                        help="random seed (default 0); the selection and report sets use seed+1000003, seed+2000006")
    parser.add_argument("--trials", type=int, default=200,
                        help="traces per shape in each of the calibration, selection and report sets (default 200)")
    parser.add_argument("--base", default=None, help="config whose prep/paper settings to keep (default: shipped)")
    parser.add_argument("--traces", default=None, metavar="DIR",
                        help="calibrate from labelled trace files DIR/<shape>_*.csv|jsonl (e.g. recorded from the "
                             "simulator) instead of the synthetic model; each shape's files, in name order, go to "
                             "the calibration, selection and report sets in turn")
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
        samples = split_three_ways(rows)
        short = [s for s in SHAPES if not all(any(r[0] == s for r in part) for part in samples)]
        if len(rows) < 10 or short:
            print(f"waggle classify calibrate: {args.traces}: too few trace files ({len(rows)}; every shape needs "
                  f"at least 3, one per set{', missing for ' + ', '.join(short) if short else ''})", file=sys.stderr)
            return 2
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
    rep = report["report"]
    print(f"wrote {args.out}: gate {report['gate']:.2f} (calibration set), threshold {report['threshold']:.2f} "
          f"(selection set); report-set accuracy {rep['accuracy']:.4f} (wrong {rep['wrong']:.4f}, unknown "
          f"{rep['unknown']:.4f}); paper bands {report['paper_accuracy_report']:.4f}; "
          f"single features {report['single_feature_accuracy']}")
    return 0
