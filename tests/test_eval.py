"""``waggle eval``: the JSON contract on a tiny grid, determinism for a seed, and a real check of the chain.

The tiny runs use the renderer's ground-truth boxes (``--detector truth``) so
that they do not depend on the trained detector weights, a small camera and
15 Hz to stay fast; the pipeline after detection (depth, ground plane,
Kalman, segmentation, classify, decode) and the messenger's closed-loop
controller are the real ones.
"""

from __future__ import annotations

import json
import math

import pytest

from sim_bridge import evaluation as ev

TINY = ["--directions", "30", "--speeds", "0.2", "--shape-trials", "1", "--rate", "15", "--camera", "320x240",
        "--detector", "truth", "--workers", "1", "--no-progress", "--seed", "3"]
TINY_PARAMS = ev.EvalParams(detector="truth", rate_hz=15.0, width=320, height=240)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("eval")
    rc = ev.main(TINY + ["--json", str(out / "r.json"), "--records", str(out / "cases.jsonl")])
    assert rc == 0
    doc = json.loads((out / "r.json").read_text())
    records = [json.loads(line) for line in (out / "cases.jsonl").read_text().splitlines()]
    return doc, records


def _is_num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def test_json_has_every_field_with_sane_types(tiny):
    doc, records = tiny
    assert doc["cases"] == 1 and doc["shape_trials"] == 3 and doc["noise"] == "default"
    assert set(doc["shape_accuracy"]) >= {"robust", "paper"}
    for m in ("robust", "paper"):
        assert 0.0 <= doc["shape_accuracy"][m] <= 1.0
        conf = doc["confusion"][m]
        assert set(conf) == {"triangle", "square", "circle"}
        assert sum(n for row in conf.values() for n in row.values()) == 3
        assert all(isinstance(n, int) for row in conf.values() for n in row.values())
    for block in ("rmse", "paper_form"):
        assert set(doc[block]) >= {"theta_deg", "r_m", "d_m"}
        assert all(_is_num(doc[block][k]) for k in ("theta_deg", "r_m", "d_m"))
    assert list(doc["per_speed"]) == ["0.2"]
    assert all(_is_num(doc["per_speed"]["0.2"][b][k]) for b in ("rmse", "paper_form")
               for k in ("theta_deg", "r_m", "d_m"))
    # one case: the paper's form (1/N)sqrt(sum e^2) equals |e|, as does the RMSE
    e = records[0]["errors_timed"]  # the main fields are the decoder default's: eqs. 8-9, time-average centroid
    assert doc["rmse"]["theta_deg"] == pytest.approx(abs(e["theta_deg"]))
    assert doc["paper_form"]["d_m"] == pytest.approx(e["d_m"])
    assert [r["kind"] for r in records] == ["direction", "shape", "shape", "shape"]


def test_same_seed_same_result_other_seed_differs(tiny):
    _, records = tiny
    first = records[0]
    case = ev.build_cases(3, directions_deg=(30.0,), speeds=(0.2,), shape_trials=0)[0]
    again = ev.json_safe(ev.run_case(case, TINY_PARAMS))
    strip = lambda r: {k: v for k, v in r.items() if k not in ("wall_s", "noise")}  # noqa: E731
    assert strip(again) == strip(first)
    other = ev.build_cases(4, directions_deg=(30.0,), speeds=(0.2,), shape_trials=0)[0]
    assert other.seed != case.seed


def test_noise_off_pipeline_decodes_a_clean_triangle():
    """Noise off, 30 Hz: the messenger draws exactly; what remains is the perception and decoding chain."""
    params = ev.EvalParams(detector="truth", noise="off", rate_hz=30.0, width=424, height=240)
    case = ev.build_cases(0, directions_deg=(-70.0,), speeds=(0.1,), shape_trials=0)[0]
    rec = ev.run_case(case, params)
    assert rec["gestures"] == 1
    assert rec["shape_robust"] == "triangle"
    assert abs(rec["drawn_theta_deg"] - (-70.0)) < 0.3  # the controller drew what was asked
    assert abs(rec["true_T_s"] - 24.0) < 0.2  # eq. 1 at 0.1 m/s
    err = rec["errors_fit"]
    assert abs(err["theta_deg"]) < 2.0
    assert abs(err["r_m"]) < 0.06  # |dT| < 0.2 s at k = 0.278 m/s
    assert err["d_m"] < 0.25


def test_table_quotes_the_paper_as_constants():
    summary = {"noise": "default", "estimator": "fit", "cases": 1, "decoded": 1, "shape_trials": 0,
               "per_speed": {"0.05": {"rmse": {"theta_deg": 1.0, "r_m": 0.1, "d_m": 0.2},
                                      "paper_form": {"theta_deg": 1.0, "r_m": 0.1, "d_m": 0.2}}},
               "rmse": {"theta_deg": 1.0, "r_m": 0.1, "d_m": 0.2},
               "paper_form": {"theta_deg": 1.0, "r_m": 0.1, "d_m": 0.2},
               "shape_accuracy": {"robust": 1.0, "paper": 0.5},
               "confusion": {"robust": {"triangle": {}}, "paper": {"triangle": {}}}}
    text = ev.format_table(summary, ev.EvalParams())
    assert "paper, Table 2" in text and "5.295" in text and "0.391" in text and "6.959" in text
    assert "true RMSE" in text and "paper form" in text


def test_grid_matches_the_paper():
    cases = ev.build_cases(0)
    direction = [c for c in cases if c.kind == "direction"]
    assert len(direction) == 64
    assert {c.speed_m_s for c in direction} == {0.05, 0.08, 0.1, 0.2}
    angles = sorted({c.theta_deg for c in direction})
    assert len(angles) == 16 and angles[0] == -150.0 and angles[-1] == 150.0 and 30.0 in angles and -30.0 in angles
    shapes = [c for c in cases if c.kind == "shape"]
    assert all(sum(c.shape == s for c in shapes) >= 30 for s in ev.SHAPES)
    assert all(1.5 <= c.distance_m <= 4.0 for c in shapes)
    assert len({c.seed for c in cases}) == len(cases)


@pytest.mark.parametrize("argv", [["--camera", "big"], ["--speeds", "5"], ["--workers", "0"], ["--directions", "x"]])
def test_bad_cli_input_exits_2(argv, capsys):
    assert ev.main(argv + ["--detector", "truth"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("waggle eval:")


def test_shape_rate_applies_to_shape_trials_only():
    cases = ev.build_cases(0, directions_deg=(30.0,), speeds=(0.1,), shape_trials=1)
    base = ev.EvalParams(rate_hz=30.0)
    rates = [ev.params_for(c, base, 15.0).rate_hz for c in cases]
    assert rates == [30.0, 15.0, 15.0, 15.0]
    assert ev.params_for(cases[1], base, None).rate_hz == 30.0


def test_development_and_report_grids_share_no_direction_and_no_seed():
    # defaults are chosen on the development grid and scored on the report grid: the two must not overlap
    (dev_seed, dev_dirs), (rep_seed, rep_dirs) = ev.SPLITS["development"], ev.SPLITS["report"]
    assert rep_dirs == ev.DIRECTIONS_DEG and len(rep_dirs) == 16
    assert not set(dev_dirs) & set(rep_dirs) and dev_seed != rep_seed
    dev = ev.build_cases(dev_seed, shape_trials=5, directions_deg=dev_dirs)
    rep = ev.build_cases(rep_seed, shape_trials=5, directions_deg=rep_dirs)
    assert not {c.seed for c in dev} & {c.seed for c in rep}
    assert {c.theta_deg for c in rep if c.kind == "shape"} != {c.theta_deg for c in dev if c.kind == "shape"}


def test_json_records_the_split_and_the_machine(tiny):
    doc, _ = tiny
    assert doc["settings"]["split"] == "report" and doc["settings"]["seed"] == 3  # --seed overrides the split's
    assert doc["machine"]["cores"] >= 1 and len(doc["machine"]["load_avg"]) == 3
