"""Gesture shape classifiers: the paper's extent bands and the default robust one.

``paper``
    §3.2.3 / §5.1: the trace's area (eq. 2) over its *axis-aligned* bounding
    box, mapped to fixed bands (triangle < 0.45 ≤ square < 0.63 ≤ circle < 0.9,
    :data:`shared.equations.PAPER_BANDS`, configurable). For perfect shapes a
    square's axis-aligned extent runs from 0.5 (at 45°) to 1.0 (at 0°) with
    rotation, and an equilateral triangle's from 0.46 to 0.50, so the fixed
    bands hold only for the orientations the paper tried: a square turned
    by more than about 25° lands in the triangle or square band depending on
    its angle, and one near 0° is 'unknown' (extent ≥ 0.9).
``robust`` (default)
    Rotation-, scale- and start-point-invariant features of the cleaned,
    closed, resampled contour (:mod:`services.classify.features`):
    ``rect_extent`` (hull area / minimum-area rotated rectangle),
    ``circularity`` (4πA/P² of the hull) and ``tri_fill`` (largest inscribed
    triangle / hull area). Each class is a Gaussian in this 3-D feature
    space, fitted from simulated traces by ``waggle classify calibrate``; the
    confidence is the class posterior (equal priors), discounted when the
    trace is far from every class (Mahalanobis distance beyond ``gate``),
    and the answer is ``unknown`` when it falls below ``threshold``. Traces
    that are too short, too small or not closed are ``unknown`` with
    confidence 0.

Why these features (measured)
-----------------------------
``waggle classify calibrate --seed 0 --trials 200`` (recorded in the
shipped ``classifier_config.json``; held-out half, noise 0–1.5× the
synthetic default, speeds 0.05–0.2 m/s, 1.5–4 m away): the combination is
right on 0.990 of traces (0.003 wrong, 0.007 unknown); each feature alone
(a 1-D Gaussian per class) gets rect_extent 0.978, circularity 0.980,
tri_fill 0.938, solidity 0.532; the paper's bands 0.425.
``python -m services.decode.synth_report --seed 0`` (section 3, default
noise): taken on the convex hull, circularity is 0.68 ± 0.03 / 0.83 ± 0.02 /
0.97 ± 0.02 for triangle / square / circle, but on the contour itself
0.41 ± 0.11 / 0.63 ± 0.12 / 0.75 ± 0.13 — depth jitter inflates the
perimeter — hence the hull. The corner count (approxPolyDP) alone gets only
0.711: jitter adds corners to the triangle and square and cuts the circle
into 7–8. Section 1: on perfect shapes at every 15°, three scales and
three start points the robust classifier is right on all, the paper's bands
on 0 % of triangles (their extent, 0.46–0.50, is above the 0.45 bound),
50 % of squares and all circles.

Examples
--------
>>> import numpy as np
>>> cfg = load_config()                                   # the shipped, calibrated config
>>> s = np.linspace(0, 1, 300)
>>> tri = np.array([[0, 0], [0.4, 0], [0.2, 0.3464], [0, 0]])
>>> x = np.interp(s, np.linspace(0, 1, 4), tri[:, 0]) + 2.0
>>> y = np.interp(s, np.linspace(0, 1, 4), tri[:, 1])
>>> r = classify(s * 30, x, y, cfg)
>>> r.shape, r.confidence > 0.9
('triangle', True)
>>> classify([0, 1, 2], [0, 0.01, 0], [0, 0, 0.01], cfg).shape
'unknown'
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from services.classify.features import (
    PrepParams,
    ShapeFeatures,
    TraceRejected,
    clean_trace,
    prepare_contour,
    shape_features,
)
from shared import equations
from shared.vocabulary import SHAPES  # the classes a config may model (calibrate.py imports it from here)

METHODS = ("robust", "paper")
FEATURES = ("rect_extent", "circularity", "tri_fill")
DEFAULT_CONFIG_PATH = Path(__file__).with_name("classifier_config.json")
CONFIG_VERSION = 1


@dataclass(frozen=True)
class ClassModel:
    """A Gaussian over the feature vector: mean and covariance (row-major lists)."""

    mean: tuple[float, ...]
    cov: tuple[tuple[float, ...], ...]


def _perfect_models() -> dict[str, ClassModel]:
    """Uncalibrated fallback: the perfect shapes' features with a generous spread."""
    means = {"triangle": (0.56, 0.67, 0.95), "square": (0.95, 0.83, 0.52), "circle": (0.80, 0.97, 0.43)}
    sd = (0.05, 0.05, 0.05)
    return {k: ClassModel(v, tuple(tuple(sd[i] ** 2 if i == j else 0.0 for j in range(3)) for i in range(3)))
            for k, v in means.items()}


@dataclass(frozen=True)
class RobustParams:
    """Parameters of :func:`classify_robust`.

    Parameters
    ----------
    prep : PrepParams
        Trace preparation (despiking, resampling, rejection limits).
    features : tuple of str
        Feature names (attributes of :class:`ShapeFeatures`) used by the model.
    classes : dict
        Class name -> :class:`ClassModel`.
    threshold : float
        Smallest confidence for a definite answer; below it, ``unknown``.
    gate : float
        Mahalanobis distance to the best class beyond which the confidence
        is discounted by ``exp(-(d - gate))``.
    min_solidity : float
        Contours less convex than this are not gestures (``unknown``).
    cov_floor : float
        Standard deviation added in quadrature to every feature's variance.
    """

    prep: PrepParams = field(default_factory=PrepParams)
    features: tuple[str, ...] = FEATURES
    classes: dict[str, ClassModel] = field(default_factory=_perfect_models)
    threshold: float = 0.6
    gate: float = 4.5
    min_solidity: float = 0.4
    cov_floor: float = 0.01


@dataclass(frozen=True)
class PaperParams:
    """The paper's method: extent bands (lower inclusive, upper exclusive)."""

    bands: dict[str, tuple[float, float]] = field(default_factory=lambda: dict(equations.PAPER_BANDS))


@dataclass(frozen=True)
class ClassifierConfig:
    """Everything :func:`classify` needs; stored as JSON by ``waggle classify calibrate``."""

    robust: RobustParams = field(default_factory=RobustParams)
    paper: PaperParams = field(default_factory=PaperParams)
    calibration: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class ShapeResult:
    """Outcome of one classification."""

    shape: str  # triangle | square | circle | unknown
    confidence: float  # [0, 1]
    extent: float  # the method's extent (paper: axis-aligned; robust: rotated rectangle)
    method: str
    reason: str = ""  # why unknown, if it is
    features: dict[str, float] = field(default_factory=dict)
    scores: dict[str, float] = field(default_factory=dict)  # per-class posterior (robust)

    def to_json(self) -> dict[str, Any]:
        out = {"shape": self.shape, "confidence": round(self.confidence, 6), "extent": round(self.extent, 6),
               "method": self.method}
        if self.reason:
            out["reason"] = self.reason
        if self.features:
            out["features"] = {k: round(float(v), 6) for k, v in self.features.items()}
        if self.scores:
            out["scores"] = {k: round(float(v), 6) for k, v in self.scores.items()}
        return out


# --------------------------------------------------------------------------
# The paper's method
# --------------------------------------------------------------------------


def classify_paper(t, x, y, params: PaperParams | None = None, prep: PrepParams | None = None) -> ShapeResult:
    """The paper's classifier: axis-aligned extent of the raw trace, fixed bands.

    The confidence is 1 at a band's centre falling linearly to 0.5 at its
    edges (the paper gives none; this only orders answers). Too few points
    give ``unknown`` with confidence 0.

    >>> s = np.linspace(0, 2 * np.pi, 100)
    >>> classify_paper(s, np.cos(s), np.sin(s)).shape      # extent π/4 ≈ 0.785
    'circle'
    """
    params = params or PaperParams()
    prep = prep or PrepParams()
    try:
        t, x, y = clean_trace(t, x, y)
    except ValueError as exc:
        return ShapeResult("unknown", 0.0, 0.0, "paper", reason=str(exc))
    if t.size < prep.min_points:
        return ShapeResult("unknown", 0.0, 0.0, "paper", reason=f"too few points ({t.size} < {prep.min_points})")
    extent = equations.axis_aligned_extent(x, y)
    shape = equations.paper_band_shape(extent, params.bands)
    if shape == "unknown":
        return ShapeResult("unknown", 0.0, extent, "paper", reason=f"extent {extent:.3f} outside every band")
    low, high = params.bands[shape]
    half = 0.5 * (high - low)
    conf = 1.0 - 0.5 * abs(extent - (low + half)) / half if half > 0 else 1.0
    return ShapeResult(shape, float(min(max(conf, 0.0), 1.0)), extent, "paper")


# --------------------------------------------------------------------------
# The robust method
# --------------------------------------------------------------------------


def class_scores(vector: np.ndarray, params: RobustParams) -> tuple[dict[str, float], dict[str, float]]:
    """Per-class posterior (equal priors) and Mahalanobis distance of a feature vector."""
    logl, dist = {}, {}
    floor = params.cov_floor**2
    for name, model in params.classes.items():
        mean = np.asarray(model.mean, dtype=float)
        cov = np.asarray(model.cov, dtype=float) + floor * np.eye(mean.size)
        diff = vector - mean
        d2 = float(diff @ np.linalg.solve(cov, diff))
        _, logdet = np.linalg.slogdet(cov)
        logl[name] = -0.5 * (d2 + logdet)
        dist[name] = math.sqrt(max(d2, 0.0))
    top = max(logl.values())
    total = sum(math.exp(v - top) for v in logl.values())
    return {k: math.exp(v - top) / total for k, v in logl.items()}, dist


def robust_features(t, x, y, prep: PrepParams | None = None) -> ShapeFeatures:
    """Features of a raw trace (raises TraceRejected / ValueError like :func:`prepare_contour`)."""
    return shape_features(prepare_contour(t, x, y, prep))


def classify_features(feats: ShapeFeatures, params: RobustParams) -> ShapeResult:
    """Score measured features against the class models (the robust decision)."""
    fdict = {n: float(getattr(feats, n)) for n in (*params.features, "solidity", "corners", "axis_extent", "size_m")}
    if feats.solidity < params.min_solidity:
        return ShapeResult("unknown", 0.0, feats.rect_extent, "robust",
                           reason=f"not a convex loop (solidity {feats.solidity:.2f})", features=fdict)
    posterior, dist = class_scores(feats.vector(params.features), params)
    best = max(posterior, key=posterior.get)
    conf = posterior[best]
    if dist[best] > params.gate:
        conf *= math.exp(-(dist[best] - params.gate))
    conf = float(min(max(conf, 0.0), 1.0))
    shape, reason = best, ""
    if conf < params.threshold:
        shape = "unknown"
        reason = f"confidence {conf:.2f} below {params.threshold:.2f} (best {best}, distance {dist[best]:.1f})"
    return ShapeResult(shape, conf, feats.rect_extent, "robust", reason=reason, features=fdict, scores=posterior)


def classify_robust(t, x, y, params: RobustParams | None = None) -> ShapeResult:
    """The default classifier; see the module docstring.

    Never raises on bad data: unusable traces give ``unknown`` with confidence 0.
    """
    params = params or RobustParams()
    try:
        feats = robust_features(t, x, y, params.prep)
    except (TraceRejected, ValueError) as exc:
        return ShapeResult("unknown", 0.0, 0.0, "robust", reason=str(exc))
    return classify_features(feats, params)


def classify(t, x, y, config: ClassifierConfig | None = None, method: str = "robust") -> ShapeResult:
    """Classify one trace (t [s], x [m], y [m], observer frame) with ``method``."""
    config = config or load_config()
    if method == "robust":
        return classify_robust(t, x, y, config.robust)
    if method == "paper":
        return classify_paper(t, x, y, config.paper, config.robust.prep)
    raise ValueError(f"method {method!r} not one of {METHODS}")


# --------------------------------------------------------------------------
# Config files
# --------------------------------------------------------------------------


def config_to_dict(config: ClassifierConfig) -> dict[str, Any]:
    r = config.robust
    return {
        "version": CONFIG_VERSION,
        "robust": {
            "prep": dataclasses.asdict(r.prep),
            "features": list(r.features),
            "classes": {k: {"mean": list(m.mean), "cov": [list(row) for row in m.cov]} for k, m in r.classes.items()},
            "threshold": r.threshold,
            "gate": r.gate,
            "min_solidity": r.min_solidity,
            "cov_floor": r.cov_floor,
        },
        "paper": {"bands": {k: list(v) for k, v in config.paper.bands.items()}},
        "calibration": config.calibration,
    }


def config_from_dict(doc: Any) -> ClassifierConfig:
    """Parse a config document; raise ValueError naming the first problem."""
    if not isinstance(doc, dict):
        raise ValueError("classifier config must be a JSON object")
    if doc.get("version") != CONFIG_VERSION:
        raise ValueError(f"classifier config version {doc.get('version')!r}, expected {CONFIG_VERSION}")
    try:
        r = doc["robust"]
        features = tuple(str(f) for f in r["features"])
        known = {f.name for f in dataclasses.fields(ShapeFeatures)}
        bad = [f for f in features if f not in known]
        if bad:
            raise ValueError(f"unknown feature(s) {bad}")
        classes = {}
        for name, m in r["classes"].items():
            if name not in SHAPES:
                raise ValueError(f"unknown class {name!r}")
            mean = tuple(float(v) for v in m["mean"])
            cov = tuple(tuple(float(v) for v in row) for row in m["cov"])
            if len(mean) != len(features) or len(cov) != len(features) or any(len(row) != len(features) for row in cov):
                raise ValueError(f"class {name!r}: mean/cov do not match {len(features)} features")
            if not all(math.isfinite(v) for v in mean + sum(cov, ())):
                raise ValueError(f"class {name!r}: non-finite model")
            classes[name] = ClassModel(mean, cov)
        if not classes:
            raise ValueError("no classes")
        prep = PrepParams(**r.get("prep", {}))
        robust = RobustParams(prep=prep, features=features, classes=classes, threshold=float(r["threshold"]),
                              gate=float(r["gate"]), min_solidity=float(r["min_solidity"]),
                              cov_floor=float(r.get("cov_floor", 0.01)))
        if not 0.0 <= robust.threshold <= 1.0:
            raise ValueError("threshold not in [0, 1]")
        paper_bands = doc.get("paper", {}).get("bands", equations.PAPER_BANDS)
        bands = {str(k): (float(v[0]), float(v[1])) for k, v in paper_bands.items()}
        bad_bands = [k for k in bands if k not in SHAPES]
        if bad_bands:
            raise ValueError(f"unknown band(s) {bad_bands}")
    except (KeyError, TypeError, IndexError) as exc:
        raise ValueError(f"classifier config is missing or has a malformed entry ({exc!r})") from exc
    return ClassifierConfig(robust=robust, paper=PaperParams(bands), calibration=dict(doc.get("calibration", {})))


def load_config(path: str | Path | None = None) -> ClassifierConfig:
    """Load a classifier config (JSON, or YAML by extension); the shipped one if ``path`` is None.

    Falls back to the uncalibrated defaults only if the shipped file is
    missing (a fresh checkout before ``waggle classify calibrate``).
    """
    if path is None:
        if not DEFAULT_CONFIG_PATH.exists():
            return ClassifierConfig()
        path = DEFAULT_CONFIG_PATH
    path = Path(path)
    text = path.read_text(encoding="utf-8")
    try:
        if path.suffix.lower() in (".yaml", ".yml"):
            import yaml

            doc = yaml.safe_load(text)
        else:
            doc = json.loads(text)
    except Exception as exc:  # json / yaml errors
        raise ValueError(f"{path}: cannot parse ({str(exc).splitlines()[0]})") from exc
    return config_from_dict(doc)


def save_config(config: ClassifierConfig, path: str | Path) -> None:
    """Write a config as JSON (or YAML if the name ends in .yaml/.yml)."""
    path = Path(path)
    doc = config_to_dict(config)
    if path.suffix.lower() in (".yaml", ".yml"):
        import yaml

        path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    else:
        path.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
