"""The gesture shape classifiers: robust invariance, the paper's bands, confidence and rejection."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from services.classify import calibrate, classifier, features, trace_io
from services.classify.classifier import classify, classify_paper, load_config
from services.classify.synthetic import NoiseModel, synth_trace
from shared import equations

CONFIG = load_config()

# perfect unit shapes, vertices counter-clockwise
TRIANGLE = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, math.sqrt(3) / 2]])
SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


def polygon_path(vertices: np.ndarray, n: int) -> np.ndarray:
    """``n`` points walking once round the closed polygon, equally spaced."""
    return features.resample_closed(vertices, n)


def shape_points(shape: str, n: int = 240) -> np.ndarray:
    """A unit-ish perfect shape centred on the origin, size 1 (side or diameter)."""
    if shape == "triangle":
        pts = polygon_path(TRIANGLE, n)
    elif shape == "square":
        pts = polygon_path(SQUARE, n)
    else:
        s = np.linspace(0, 2 * np.pi, n, endpoint=False)
        pts = 0.5 * np.column_stack([np.cos(s), np.sin(s)])
    return pts - pts.mean(axis=0)


def make_trace(shape, rotation_deg, scale_m, start_frac, rng=None, jitter_m=0.0, outliers=0, gap=False,
               centre=(2.5, 0.3)):
    """A timed trace of a perfect shape: rotated, scaled, started anywhere, optionally noisy."""
    pts = shape_points(shape)
    n = pts.shape[0]
    pts = np.roll(pts, -int(start_frac * n), axis=0)
    pts = np.vstack([pts, pts[:1]])  # back to the start: a closed gesture
    a = math.radians(rotation_deg)
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    pts = pts @ rot.T * scale_m + np.asarray(centre)
    t = np.linspace(0.0, 30.0, pts.shape[0])
    if rng is not None and jitter_m > 0:
        pts = pts + rng.normal(0.0, jitter_m, pts.shape)
    if rng is not None and outliers:
        idx = rng.choice(pts.shape[0], outliers, replace=False)
        pts[idx] += rng.normal(0.0, 0.3 * scale_m, (outliers, 2))
    if gap:  # a detector dropout: 8 % of the samples missing in one place
        keep = np.ones(pts.shape[0], bool)
        start = int(0.4 * pts.shape[0])
        keep[start:start + int(0.08 * pts.shape[0])] = False
        t, pts = t[keep], pts[keep]
    return t, pts[:, 0], pts[:, 1]


ROTATIONS = list(range(0, 360, 15))
SCALES = (0.3, 0.4, 0.8)  # [m]
STARTS = (0.0, 0.37, 0.81)


@pytest.mark.parametrize("shape", ["triangle", "square", "circle"])
def test_robust_is_invariant_on_perfect_shapes(shape):
    wrong = [(rot, s, st) for rot in ROTATIONS for s in SCALES for st in STARTS
             if classify(*make_trace(shape, rot, s, st), CONFIG).shape != shape]
    assert wrong == []


@pytest.mark.parametrize("shape", ["triangle", "square", "circle"])
def test_robust_with_noise_jitter_outliers_and_gaps_at_every_15_degrees(shape):
    rng = np.random.default_rng(42)
    results, low_conf = [], 0
    for rot in ROTATIONS:
        for s in SCALES:
            for st in STARTS[:2]:
                gap = (rot // 15) % 2 == 0
                r = classify(*make_trace(shape, rot, s, st, rng, jitter_m=0.04 * s, outliers=4, gap=gap), CONFIG)
                results.append(r.shape == shape)
                low_conf += r.confidence < 0.9
    accuracy = float(np.mean(results))
    # every rotation, scale and start point: nearly always right, and sure of it (noise this size is no reason to
    # doubt; measured 0, 1 and 0 of the 144 traces per shape below 0.9)
    assert accuracy >= 0.98, accuracy
    assert low_conf <= 0.05 * len(results), f"{low_conf} of {len(results)} answers below 0.9 confidence"


def test_robust_on_simulated_messenger_traces():
    """Traces with the messenger's timing, odometry drift, range-dependent depth noise and dropouts."""
    rng = np.random.default_rng(7)
    right, wrong = 0, 0
    n = 0
    for _ in range(25):
        for shape in ("triangle", "square", "circle"):
            tr = synth_trace(shape, rng, speed_m_s=float(rng.choice([0.05, 0.08, 0.1, 0.2])))
            pred = classify(tr.t, tr.x, tr.y, CONFIG).shape
            right += pred == shape
            wrong += pred not in (shape, "unknown")
            n += 1
    assert right / n >= 0.97
    assert wrong / n <= 0.015


def test_paper_bands_fail_for_rotated_squares():
    """A perfect square's axis-aligned extent spans 0.5..1.0 with rotation; the fixed bands cannot hold."""
    extents, paper = [], []
    for rot in ROTATIONS:
        t, x, y = make_trace("square", rot, 0.4, 0.0)
        extents.append(equations.axis_aligned_extent(x, y))
        paper.append(classify_paper(t, x, y).shape)
    assert min(extents) == pytest.approx(0.5, abs=0.01)
    assert max(extents) == pytest.approx(1.0, abs=0.01)
    assert paper[0] == "unknown"  # axis-aligned: extent 1.0, above every band
    assert paper[1] == "circle"  # 15°: extent 0.67
    assert paper[3] == "square"  # 45°: extent 0.5
    accuracy = np.mean([p == "square" for p in paper])
    assert 0.2 < accuracy < 0.7, accuracy  # right only near the diagonal orientations
    robust = [classify(*make_trace("square", rot, 0.4, 0.0), CONFIG).shape for rot in ROTATIONS]
    assert robust == ["square"] * len(ROTATIONS)


def test_paper_bands_put_perfect_triangles_in_the_square_band():
    """An equilateral triangle's extent is 0.46..0.50 with rotation, above the paper's 0.45 triangle bound."""
    ext = [equations.axis_aligned_extent(*make_trace("triangle", rot, 0.4, 0.0)[1:]) for rot in ROTATIONS]
    assert 0.455 < min(ext) < 0.47 and max(ext) == pytest.approx(0.5, abs=0.005)
    assert {classify_paper(*make_trace("triangle", rot, 0.4, 0.0)).shape for rot in ROTATIONS} == {"square"}


def test_paper_bands_are_configurable():
    params = classifier.PaperParams(bands={"triangle": (0.0, 0.52), "square": (0.52, 0.75), "circle": (0.75, 0.9)})
    assert classify_paper(*make_trace("triangle", 0, 0.4, 0.0), params).shape == "triangle"


@pytest.mark.parametrize("method", ["robust", "paper"])
def test_too_short_traces_are_unknown_with_zero_confidence(method):
    t, x, y = make_trace("triangle", 0, 0.4, 0.0)
    few = classify(t[:5], x[:5], y[:5], CONFIG, method)
    assert (few.shape, few.confidence) == ("unknown", 0.0)
    if method == "robust":
        tiny = classify(*make_trace("square", 10, 0.03, 0.0), CONFIG)  # 3 cm: sensor noise, not a gesture
        half = classify(t[: t.size // 2], x[: t.size // 2], y[: t.size // 2], CONFIG)  # not closed
        still = classify(np.linspace(0, 20, 200), np.full(200, 2.0), np.zeros(200), CONFIG)
        for r in (tiny, half, still):
            assert (r.shape, r.confidence) == ("unknown", 0.0), r
        assert "not closed" in half.reason and "small" in tiny.reason


def test_garbage_is_unknown_or_low_confidence():
    rng = np.random.default_rng(3)
    answers = []
    for _ in range(30):
        t = np.linspace(0, 20, 200)
        walk = np.cumsum(rng.normal(0, 0.03, (200, 2)), axis=0)
        walk -= np.linspace(0, 1, 200)[:, None] * walk[-1]  # closed
        r = classify(t, 2 + walk[:, 0], walk[:, 1], CONFIG)
        assert 0.0 <= r.confidence <= 1.0
        answers.append(r.shape)
    # a closed random walk is not a gesture; most of them must be refused
    assert answers.count("unknown") >= 20, answers


def test_confidence_falls_with_noise():
    rng = np.random.default_rng(5)
    clean = classify(*make_trace("square", 30, 0.4, 0.0), CONFIG)
    noisy = [classify(*make_trace("square", 30, 0.4, 0.0, rng, jitter_m=0.05), CONFIG).confidence for _ in range(10)]
    assert clean.confidence > 0.99
    assert min(noisy) < clean.confidence


def test_features_of_perfect_shapes():
    tri = features.shape_features(shape_points("triangle"))
    sq = features.shape_features(shape_points("square"))
    circ = features.shape_features(shape_points("circle"))
    assert tri.rect_extent == pytest.approx(0.5, abs=0.01) and tri.corners == 3
    assert sq.rect_extent == pytest.approx(1.0, abs=0.01) and sq.corners == 4
    assert circ.circularity == pytest.approx(1.0, abs=0.01)
    assert tri.tri_fill == pytest.approx(1.0, abs=0.02) and sq.tri_fill == pytest.approx(0.5, abs=0.01)
    assert circ.tri_fill == pytest.approx(3 * math.sqrt(3) / (4 * math.pi), abs=0.01)


def test_config_round_trip_and_validation(tmp_path):
    path = tmp_path / "cfg.yaml"
    classifier.save_config(CONFIG, path)
    again = load_config(path)
    assert again.robust.threshold == CONFIG.robust.threshold
    assert again.robust.classes["square"].mean == pytest.approx(CONFIG.robust.classes["square"].mean)
    bad = tmp_path / "bad.json"
    bad.write_text('{"version": 1, "robust": {"features": ["nope"]}}')
    with pytest.raises(ValueError, match="unknown feature"):
        load_config(bad)


def test_shipped_config_report_figures_are_recomputed_from_its_record():
    """Redraw the report set from the seed and size the config records; the shipped model must score what it says."""
    cal = CONFIG.calibration
    rec = cal["sets"]["report"]
    assert len({cal["sets"][role]["seed"] for role in calibrate.ROLES}) == 3  # three independent draws
    trials = rec["traces_per_shape"]["circle"]
    assert set(rec["traces_per_shape"].values()) == {trials} == {cal["trials_per_shape"]}
    params = calibrate.CalibrationParams(trials=trials, noise_scales=tuple(cal["noise_scales"]))
    report_set = calibrate.simulate_features(rec["seed"], trials, params, CONFIG.robust.prep)
    got = calibrate.evaluate(report_set, CONFIG.robust)
    one_trace = 1.0 / len(report_set)  # one borderline trace may flip with another platform's floating point
    for key in ("accuracy", "wrong", "unknown"):
        assert got[key] == pytest.approx(cal["report"][key], abs=one_trace + 5e-5), (key, got, cal["report"])
    assert sum(f is None for _, f, *_ in report_set) == rec["rejected_traces"]
    assert got["accuracy"] >= 0.97 and got["accuracy"] > cal["paper_accuracy_report"]


def test_small_calibration_follows_its_data_and_classifies_a_fresh_set():
    prep = CONFIG.robust.prep
    params = calibrate.CalibrationParams(trials=20)
    cfg, report = calibrate.calibrate(seed=11, trials=20, params=params)
    sets = {role: calibrate.simulate_features(report["sets"][role]["seed"], 20, params, prep)
            for role in calibrate.ROLES}
    # the record is true: the models are the calibration set's means, the threshold the selection set's least cost
    for shape in classifier.SHAPES:
        rows = np.array([f.vector(classifier.FEATURES) for s, f, *_ in sets["calibration"]
                         if s == shape and f is not None])
        assert cfg.robust.classes[shape].mean == pytest.approx(rows.mean(axis=0))

    def cost(thr):
        res = calibrate.evaluate(sets["selection"], dataclasses.replace(cfg.robust, threshold=thr))
        return calibrate.WRONG_COST * res["wrong"] + calibrate.UNKNOWN_COST * res["unknown"]

    assert cost(cfg.robust.threshold) == pytest.approx(min(cost(float(t)) for t in params.thresholds))
    assert report["report"] == {k: round(v, 4) for k, v in calibrate.evaluate(sets["report"], cfg.robust).items()}
    # a set none of the three saw
    fresh = calibrate.simulate_features(99, 30, params, prep)
    res = calibrate.evaluate(fresh, cfg.robust)
    assert res["accuracy"] >= 0.9 and res["wrong"] <= 0.03, res  # measured 0.94-0.99 for seeds 0-4
    # the models come from the labels: calibrated with squares called circles, it calls fresh squares circles
    swapped = {"square": "circle", "circle": "square", "triangle": "triangle"}
    relabelled = tuple([(swapped[s], *rest) for s, *rest in sets[role]] for role in calibrate.ROLES)
    liar, _ = calibrate.calibrate(trials=20, params=params, samples=relabelled)
    squares = [row for row in fresh if row[0] == "square"]
    said = [classifier.classify_features(f, liar.robust).shape for _, f, *_ in squares if f is not None]
    assert said.count("circle") >= 0.8 * len(squares), said


def test_calibrate_cli_writes_a_loadable_config(tmp_path, capsys):
    out = tmp_path / "cal.json"
    assert calibrate.main(["--out", str(out), "--seed", "3", "--trials", "12", "--quiet"]) == 0
    cfg = load_config(out)
    assert set(cfg.robust.classes) == {"triangle", "square", "circle"}
    assert cfg.calibration["seed"] == 3 and "single_feature_accuracy" in cfg.calibration
    assert "report-set accuracy" in capsys.readouterr().out
    assert calibrate.main(["--trials", "2", "--quiet"]) == 2


def test_synthetic_noise_off_is_exact():
    tr = synth_trace("triangle", np.random.default_rng(0), noise=NoiseModel.off(), theta_rad=0.7, speed_m_s=0.05)
    assert tr.duration_s == pytest.approx(36.0)
    assert tr.true_theta_rad == pytest.approx(0.7, abs=1e-6)
    assert np.allclose(tr.x, tr.true_x) and np.allclose(tr.y, tr.true_y)



def test_calibrate_from_labelled_trace_files(tmp_path, capsys):
    rng = np.random.default_rng(9)
    for i in range(15):  # 5 per shape in each of the three sets: the fit needs len(FEATURES) + 2
        for shape in ("triangle", "square", "circle"):
            tr = synth_trace(shape, rng, noise=NoiseModel().scaled(0.5), speed_m_s=0.1)
            trace_io.write_trace_csv(tmp_path / f"{shape}_{i:02d}.csv", tr.t, tr.x, tr.y)
    out = tmp_path / "cfg.json"
    assert calibrate.main(["--traces", str(tmp_path), "--out", str(out), "--quiet"]) == 0
    cfg = load_config(out)
    assert cfg.calibration["source"] == "files" and cfg.calibration["report"]["accuracy"] >= 0.9
    (tmp_path / "hexagon_01.csv").write_text("t,x,y\n0,0,0\n")
    assert calibrate.main(["--traces", str(tmp_path), "--out", str(out), "--quiet"]) == 2
    assert "must start with" in capsys.readouterr().err
