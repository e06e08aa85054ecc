"""Decoding triangles: the gesture codes against the paper, θ and T estimators, the decode service."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from services.classify.synthetic import NoiseModel, synth_trace
from services.decode import decoder
from services.decode import service as decode_service
from services.decode.decoder import DecodeError, DecodeParams, decode_arrays
from services.track.segment import SegmentParams, segment_track
from shared import equations, gesture_code, keys
from shared.gesture_code import CodeRangeError, GestureCode, load_gesture_code, triangle_plan, vertex_direction
from shared.messages import Classification, GestureTrace, Goal, encode
from shared.service import InProcessBus, Service

PAPER = GestureCode()
FULL = GestureCode(name="full_range")
SPEEDS_T = [(0.05, 36.0), (0.08, 27.0), (0.1, 24.0), (0.2, 18.0)]


# --------------------------------------------------------------------------
# the codes
# --------------------------------------------------------------------------


def test_k_is_the_papers_0_278():
    assert round(PAPER.k_m_s, 3) == 0.278
    assert PAPER.k_m_s == pytest.approx(equations.distance_gain_k(10.0, 0.05))


@pytest.mark.parametrize("v, T", SPEEDS_T)
def test_paper_code_r_is_k_times_T(v, T):
    assert PAPER.decode(T) == pytest.approx(PAPER.k_m_s * T)
    assert PAPER.encode(PAPER.k_m_s * T) == pytest.approx(T)
    assert PAPER.speed_for_distance(PAPER.k_m_s * T) == pytest.approx(v)


def test_paper_code_cannot_express_short_distances():
    # T > 12 s always, and the Burger's 0.22 m/s caps T below at 12 + 1.2/0.22 s
    assert PAPER.r_min_m == pytest.approx(PAPER.k_m_s * (12 + 1.2 / 0.22))
    assert PAPER.r_min_m > 12 * PAPER.k_m_s > 3.3
    with pytest.raises(CodeRangeError, match="cannot express"):
        PAPER.encode(2.0)


def test_full_range_code_covers_zero_to_d_max_within_speed_limits():
    assert FULL.t0_s == pytest.approx(18.0) and FULL.c_m_s == pytest.approx(10.0 / 18.0)
    r = np.linspace(0.0, 10.0, 101)
    v = np.array([FULL.speed_for_distance(x) for x in r])
    assert v.max() == pytest.approx(0.2) and v.min() == pytest.approx(0.05)
    assert np.all(v <= gesture_code.BURGER_MAX_SPEED_M_S) and np.all(np.diff(v) < 0)
    assert np.allclose([FULL.decode(FULL.encode(x)) for x in r], r)
    assert FULL.decode(10.0) == 0.0 and FULL.decode(100.0) == 10.0  # clipped to the code's range
    with pytest.raises(CodeRangeError):
        FULL.encode(10.5)


def test_code_settings_are_validated_and_shared_through_the_robot_config(tmp_path):
    with pytest.raises(ValueError, match="exceeds the robot limit"):
        GestureCode(name="full_range", v_max_m_s=0.3)
    with pytest.raises(ValueError):
        GestureCode(name="morse")
    messenger = tmp_path / "messenger.yaml"
    package = tmp_path / "package.yaml"
    section = "gesture_code:\n  name: full_range\n  d_max_m: 8.0\n"
    messenger.write_text("robot: messenger\n" + section)
    package.write_text("robot: package\n" + section)
    a, b = load_gesture_code(messenger), load_gesture_code(package)
    assert a == b and a.d_max_m == 8.0
    assert b.decode(a.encode(5.0)) == pytest.approx(5.0)
    assert load_gesture_code(None) == PAPER
    (tmp_path / "bad.yaml").write_text("gesture_code:\n  nmae: paper\n")
    with pytest.raises(ValueError, match="unknown setting"):
        load_gesture_code(tmp_path / "bad.yaml")


@pytest.mark.parametrize("theta_deg", range(-180, 180, 15))
def test_triangle_plan_tells_theta_and_turns_the_short_way(theta_deg):
    theta = math.radians(theta_deg)
    for heading in (math.pi, 0.3, -2.0):
        alpha, ccw = triangle_plan(theta, heading)
        assert abs(alpha) <= math.radians(150) + 1e-9
        assert float(equations.wrap_angle(vertex_direction(heading + alpha, ccw) - theta)) == pytest.approx(0, abs=1e-9)


def test_plus_minus_30_need_no_initial_turn():
    for deg, sense in ((30, True), (-30, False)):
        alpha, ccw = triangle_plan(math.radians(deg), math.pi)
        assert alpha == pytest.approx(0.0, abs=1e-12) and ccw is sense


# --------------------------------------------------------------------------
# the decoder
# --------------------------------------------------------------------------

THETAS = np.radians(np.linspace(-150, 150, 16))


def _grid(noise, seed=0, thetas=THETAS):
    rng = np.random.default_rng(seed)
    for v, _ in SPEEDS_T:
        for th in thetas:
            yield v, th, synth_trace("triangle", rng, noise=noise, theta_rad=th, speed_m_s=v)


FIT = DecodeParams(theta_method="fit", duration_method="motion")


def test_the_default_is_the_papers_estimator_with_a_time_average_centroid_and_segment_timing():
    assert (DecodeParams().theta_method, DecodeParams().duration_method) == ("timed", "segment")


def test_the_time_average_centroid_is_the_papers_on_even_frames_and_holds_when_frames_are_lost_unevenly():
    tr = synth_trace("triangle", np.random.default_rng(7), noise=NoiseModel.off(), theta_rad=0.3, speed_m_s=0.1)
    args = (tr.t_gesture_start, tr.t_gesture_end)
    paper, timed = DecodeParams(theta_method="paper"), DecodeParams(theta_method="timed")
    even = [decode_arrays(tr.t, tr.x, tr.y, *args, params=p).theta_rad for p in (paper, timed)]
    assert math.degrees(abs(even[0] - even[1])) < 0.05
    # nine frames in ten lost while it turns at the first corner (a starved detector): the points' mean leaves
    # that corner's dwell out (9.5 deg off), the time average does not
    corner_1 = (tr.t > args[0] + 4.0) & (tr.t < args[0] + 8.0)
    keep = ~corner_1 | (np.arange(tr.t.size) % 10 == 0)
    lossy = [decode_arrays(tr.t[keep], tr.x[keep], tr.y[keep], *args, params=p).theta_rad for p in (paper, timed)]
    errors = [abs(float(equations.angle_errors_deg(th, 0.3))) for th in lossy]
    assert errors[1] < 0.1 and errors[0] > 5.0, errors


def test_noise_free_decoding_is_exact_for_both_estimators():
    for v, th, tr in _grid(NoiseModel.off(), thetas=THETAS[::2]):
        d = decode_arrays(tr.t, tr.x, tr.y, tr.t_gesture_start, tr.t_gesture_end, PAPER, FIT)
        assert float(equations.angle_errors_deg(d.theta_rad, th)) == pytest.approx(0.0, abs=0.2)
        assert float(equations.angle_errors_deg(decoder.theta_paper(tr.x, tr.y), th)) == pytest.approx(0.0, abs=0.2)
        assert d.duration_method == "motion"
        assert d.duration_s == pytest.approx(float(equations.triangle_duration_s(v)), abs=0.02)
        assert d.r_m == pytest.approx(PAPER.k_m_s * d.duration_s)
    paper = decode_arrays(tr.t, tr.x, tr.y, tr.t_gesture_start, tr.t_gesture_end, PAPER,
                          DecodeParams(theta_method="paper"))
    assert paper.theta_method == "paper" and paper.theta_rad == pytest.approx(decoder.theta_paper(tr.x, tr.y))


def test_with_noise_the_fit_beats_the_papers_estimator():
    noise = NoiseModel().scaled(0.7)
    e_fit, e_corner, e_paper, e_r, e_seg = [], [], [], [], []
    for _v, th, tr in _grid(noise, seed=11, thetas=THETAS[::2]):
        d = decode_arrays(tr.t, tr.x, tr.y, tr.t[0], tr.t[-1], PAPER, FIT)
        c = decode_arrays(tr.t, tr.x, tr.y, tr.t[0], tr.t[-1], PAPER, replace(FIT, vertex_from="fit"))
        e_fit.append(float(equations.angle_errors_deg(d.theta_rad, th)))
        e_corner.append(float(equations.angle_errors_deg(c.theta_rad, th)))
        e_paper.append(float(equations.angle_errors_deg(decoder.theta_paper(tr.x, tr.y), th)))
        e_r.append(d.r_m - PAPER.decode(tr.duration_s))
        # the segment duration of a trace cut anywhere is wrong; the motion fit does not care
        e_seg.append(PAPER.decode(tr.t[-1] - tr.t[0]) - PAPER.decode(tr.duration_s))
    # synthetic traces (no track lag): both fit variants beat eqs. 8-9, the fitted corner most
    assert equations.rmse(e_fit) < 0.9 * equations.rmse(e_paper)
    assert equations.rmse(e_corner) < 0.7 * equations.rmse(e_paper)
    assert equations.rmse(e_fit) < 3.5
    assert equations.rmse(e_r) < 0.15 < equations.rmse(e_seg)


def test_goal_from_the_observer_pose():
    tr = synth_trace("triangle", np.random.default_rng(2), noise=NoiseModel.off(), theta_rad=math.radians(90),
                     speed_m_s=0.1)
    d = decode_arrays(tr.t, tr.x, tr.y, tr.t_gesture_start, tr.t_gesture_end, FULL, observer_x=1.0, observer_y=2.0,
                      observer_yaw=math.pi / 2)
    # 24 s with the full-range code is 10/18*(24-18) = 3.33 m, at yaw + theta = 180 degrees
    assert d.r_m == pytest.approx(10.0 / 3.0, abs=0.01)
    assert (d.goal_x, d.goal_y) == pytest.approx((1.0 - d.r_m, 2.0), abs=0.01)
    assert d.code == "full_range"


#: The synthetic messenger changes speed instantly (the paper's profile): no ramp correction in the segmenter.
INSTANT_SPEED = SegmentParams(accel_m_s2=math.inf, decel_m_s2=math.inf)
#: Sensing jitter only (no drift, dropouts, outliers or bias), at 30 Hz: the D435-like depth noise at 2 m.
JITTER = replace(NoiseModel(), scale_sigma=0.0, heading_walk_rad_sqrt_m=0.0, dropout_per_s=0.0, outlier_prob=0.0,
                 bias_sigma_m=0.0, rate_hz=30.0)


@pytest.mark.parametrize("v, T", SPEEDS_T)
@pytest.mark.parametrize("noise, tol_s", [(NoiseModel.off(), 0.02), (JITTER, 0.25)], ids=["noise-free", "jitter"])
def test_segment_duration_of_a_whole_trace(v, T, noise, tol_s):
    """The segmenter finds start and end in a whole trace, still before and after; T is eq. 1's.

    Tolerances: noise-free, the hinge fit lands within its 2 ms search step (a 15 Hz frame is 67 ms);
    with 2.4 cm depth jitter at 2 m, unfiltered, within 0.25 s (0.07 m of the paper's code; measured at most
    0.15 s over 24 traces).
    """
    tr = synth_trace("triangle", np.random.default_rng(int(v * 100)), noise=noise, theta_rad=0.2, speed_m_s=v,
                     range_m=2.0, bearing_rad=0.0, pad_s=(8.0, 6.0))  # 8 s still, alignment turn ... 6 s still
    assert tr.t_gesture_end - tr.t_gesture_start == pytest.approx(T)  # the truth, from the generator
    (g,) = segment_track(tr.t, tr.x, tr.y, measured_x=tr.x, measured_y=tr.y, params=INSTANT_SPEED)
    assert tr.t[0] < g.t_start - 8.0 and g.t_end < tr.t[-1]  # it was given more than the gesture
    d = decode_arrays(g.t, g.x, g.y, g.t_start, g.t_end, PAPER)
    assert d.duration_method == "segment"
    assert d.duration_s == pytest.approx(T, abs=tol_s)
    assert g.t_start == pytest.approx(tr.t_gesture_start, abs=tol_s)
    assert d.r_m == pytest.approx(PAPER.decode(T), abs=PAPER.k_m_s * tol_s)


def test_too_short_traces_cannot_be_decoded():
    with pytest.raises(DecodeError, match="too few"):
        decode_arrays([0, 1, 2], [2, 2.1, 2.0], [0, 0.1, 0.0], 0, 2)
    for params in (DecodeParams(), FIT):
        with pytest.raises(DecodeError):  # never moved
            decode_arrays(np.linspace(0, 20, 100), np.full(100, 2.0), np.zeros(100), 0, 20, params=params)
        with pytest.raises(DecodeError, match="barely moved"):  # a robot that only jittered in place
            decode_arrays(np.linspace(0, 20, 100), 2.0 + 0.02 * np.sin(np.arange(100)), np.zeros(100), 0, 20,
                          params=params)



# --------------------------------------------------------------------------
# the service
# --------------------------------------------------------------------------


def _classification(shape, confidence=0.95, n=None, observer=(1.0, 2.0, 0.0), seed=3):
    tr = synth_trace("triangle", np.random.default_rng(seed), noise=NoiseModel.off(), theta_rad=0.5, speed_m_s=0.1)
    t, x, y = tr.t, tr.x, tr.y
    if n is not None:
        t, x, y = t[:n], x[:n], y[:n]
    t_end = float(min(t[-1], tr.t_gesture_end))
    trace = GestureTrace(t=t.tolist(), x=x.tolist(), y=y.tolist(), t_start=min(float(tr.t_gesture_start), t_end),
                         t_end=t_end,
                         observer_x=observer[0], observer_y=observer[1], observer_yaw=observer[2], stamp=float(t[-1]))
    return Classification(shape=shape, confidence=confidence, extent=0.5, trace=trace, stamp=float(t[-1]))


@pytest.fixture
def bus_service():
    bus = InProcessBus()
    svc = decode_service.DecodeService(bus.transport(), "package", PAPER, DecodeParams(), 0.7, worker="w0")
    probe = Service(bus.transport(), "package", "probe", worker="p0")
    goals = probe.queue(keys.goal("package"), Goal)
    yield bus, svc, goals
    svc.close()
    probe.close()


def test_service_publishes_goals_only_for_confident_triangles(bus_service):
    bus, svc, goals = bus_service
    feed = bus.transport()
    for msg in (_classification("square"), _classification("unknown", 0.0), _classification("circle"),
                _classification("triangle", 0.5), _classification("triangle", n=5),
                _classification("triangle", observer=(math.nan, math.nan, math.nan))):
        feed.publish(keys.shape("package"), encode(msg))
    feed.publish(keys.shape("package"), b"rubbish")
    svc.step()
    assert goals.drain() == []
    assert svc.rejects["bad Classification"] == 1
    assert svc.rejects["undecodable triangle"] == 1 and svc.rejects["no observer pose"] == 1
    feed.publish(keys.shape("package"), encode(_classification("triangle")))
    svc.step()
    (goal,) = goals.drain()
    assert goal.theta_rad == pytest.approx(0.5, abs=0.01)
    assert goal.r_m == pytest.approx(PAPER.k_m_s * 24.0, abs=0.01)
    assert (goal.x, goal.y) == pytest.approx((1.0 + goal.r_m * math.cos(0.5), 2.0 + goal.r_m * math.sin(0.5)), abs=0.01)


def test_decode_cli_rejects_bad_flags(capsys):
    with pytest.raises(SystemExit) as exc:
        decode_service.main(["--robot", "package", "--theta-method", "magic"])
    assert exc.value.code == 2


@pytest.mark.parametrize("where", ["start", "end"])
def test_a_triangle_whose_start_or_end_fell_in_a_hole_in_the_frames_gives_no_goal(where):
    """Frames lost where the motion began or ended leave T, and so r, unknown: no goal, and why."""
    tr = synth_trace("triangle", np.random.default_rng(3), noise=NoiseModel.off(), theta_rad=0.4, speed_m_s=0.1)
    t0, t1 = tr.t_gesture_start, tr.t_gesture_end
    instant = t0 if where == "start" else t1 - 4.0  # the motion's end: T less the unseen last corner turn
    for hole, refused in ((0.5, False), (3.0, True)):  # 0.28 m of r per second of T: 0.14 m, 0.83 m
        keep = ~((tr.t > instant - hole / 2) & (tr.t < instant + hole / 2))
        args = (tr.t[keep], tr.x[keep], tr.y[keep], t0, t1)
        if refused:
            with pytest.raises(DecodeError, match=f"the {where}.* gap in the observations: r uncertain"):
                decode_arrays(*args)
        else:
            assert decode_arrays(*args).r_m == pytest.approx(decode_arrays(tr.t, tr.x, tr.y, t0, t1).r_m)


@pytest.mark.parametrize("name", ["paper", "full_range"])
def test_the_codes_metres_per_second_is_the_slope_of_its_decoding(name):
    code = GestureCode(name=name)
    t = code.encode(0.8 * code.d_max_m)
    assert code.metres_per_second == pytest.approx((code.decode(t + 0.5) - code.decode(t - 0.5)) / 1.0)
