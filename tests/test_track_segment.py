"""Gesture segmentation: eq. 1's T within 0.1 s at the paper's four speeds, corners kept inside the gesture."""

from __future__ import annotations

import math

import numpy as np
import pytest

from services.track.depth import d435_depth_rms_m
from services.track.kalman import TargetTracker
from services.track.segment import GestureSegmenter, SegmentParams, fit_onset, fit_ramp, fit_stop, segment_track
from services.track.simulate import Phase, sample_motion, triangle_phases
from shared.equations import triangle_duration_s

FOCAL_PX = 466.0
RATE_HZ = 30.0
#: The paper's profile changes speed instantly: no ramp correction (the defaults fit services/dance's ramps).
IDEAL = SegmentParams(accel_m_s2=math.inf, decel_m_s2=math.inf)


def _track(phases, distance_m: float, rng, lateral_m: float = 0.0):
    """Sample the messenger at 30 Hz, add the D435 noise at this range, Kalman-filter it."""
    total = sum(p.duration_s for p in phases)
    t = np.arange(rng.uniform(0, 1 / RATE_HZ), total, 1 / RATE_HZ)
    truth = sample_motion(phases, t, x0=distance_m, y0=lateral_m, yaw0=math.pi)[:, :2]
    sz, sl = float(d435_depth_rms_m(distance_m, FOCAL_PX)), 2.0 * distance_m / FOCAL_PX
    r = np.diag([sz**2, sl**2])
    meas = truth + rng.normal(size=truth.shape) * [sz, sl]
    trk = TargetTracker()
    states = [trk.step(ti, zi, r) for ti, zi in zip(t, meas, strict=True)]
    est = np.array([[s.x, s.y] for s in states])
    return t, truth, meas, est


def _feed_all(seg: GestureSegmenter, t, est, meas) -> list:
    """Feed a whole filtered track (every sample valid) to ``seg``; what each call returned."""
    return [seg.feed(ti, x, y, True, (mx, my)) for ti, (x, y), (mx, my) in zip(t, est, meas, strict=True)]


@pytest.mark.parametrize("v_m_s", [0.05, 0.08, 0.1, 0.2])
def test_duration_within_a_tenth_of_a_second(v_m_s):
    rng = np.random.default_rng(int(v_m_s * 1000))
    for _ in range(3):
        align = math.radians(rng.uniform(-150, 150))
        # the messenger's convention: still >= 7 s before the first side (the alignment turn
        # in place counts) and >= 8 s after the last side (the final corner turn counts)
        lead_s = max(1.0, 7.0 - abs(align) / math.radians(15.0))
        phases, (t0, t1) = triangle_phases(v_m_s, align_rad=align, lead_still_s=lead_s, tail_still_s=4.0)
        t, truth, meas, est = _track(phases, 2.0, rng)
        gestures = segment_track(t, est[:, 0], est[:, 1], measured_x=meas[:, 0], measured_y=meas[:, 1], params=IDEAL)
        assert len(gestures) == 1, [(g.t_start, g.t_end) for g in gestures]
        g = gestures[0]
        assert t1 - t0 == pytest.approx(float(triangle_duration_s(v_m_s)))
        assert abs(g.duration_s - (t1 - t0)) < 0.1, (v_m_s, g.duration_s, t1 - t0)
        assert abs(g.t_start - t0) < 0.1
        assert len(g.motions) == 3  # the two visible corners are pauses inside the gesture
        # the trace covers the triangle and is in time order
        # (it begins with the last still sample before the start: where the shape began)
        assert np.all(np.diff(g.t) > 0) and g.t_start - 1.0 / RATE_HZ <= g.t[0] <= g.t_start
        assert g.path_m == pytest.approx(1.2, rel=0.25)


def test_gesture_message_carries_T_and_points():
    rng = np.random.default_rng(5)
    phases, (t0, t1) = triangle_phases(0.1, lead_still_s=7.0, tail_still_s=4.0)
    t, truth, meas, est = _track(phases, 2.0, rng)
    (g,) = segment_track(t, est[:, 0], est[:, 1], measured_x=meas[:, 0], measured_y=meas[:, 1], params=IDEAL)
    msg = g.to_message(1.0, 2.0, 0.5)
    assert msg.duration_s == pytest.approx(g.duration_s)
    assert msg.t_end - g.t_motion_end == pytest.approx(SegmentParams().final_turn_s)
    assert len(msg.t) == len(msg.x) == len(msg.y) > 500
    assert (msg.observer_x, msg.observer_y, msg.observer_yaw) == (1.0, 2.0, 0.5)
    msg.validate()


def test_two_gestures_in_a_row_are_separated():
    rng = np.random.default_rng(2)
    first, (a0, a1) = triangle_phases(0.2, lead_still_s=7.0, tail_still_s=4.0)
    second, (b0, b1) = triangle_phases(0.1, lead_still_s=3.0, tail_still_s=6.0)
    offset = sum(p.duration_s for p in first)
    t, truth, meas, est = _track(first + second, 2.0, rng)
    gestures = segment_track(t, est[:, 0], est[:, 1], measured_x=meas[:, 0], measured_y=meas[:, 1], params=IDEAL)
    assert len(gestures) == 2
    assert abs(gestures[0].duration_s - (a1 - a0)) < 0.1
    assert abs(gestures[1].duration_s - (b1 - b0)) < 0.1
    assert abs(gestures[1].t_start - (offset + b0)) < 0.1


def test_a_still_target_makes_no_gesture():
    rng = np.random.default_rng(3)
    t, truth, meas, est = _track([Phase(60.0, 0.0, 0.0)], 3.0, rng)
    assert segment_track(t, est[:, 0], est[:, 1], measured_x=meas[:, 0], measured_y=meas[:, 1], params=IDEAL) == []


def test_a_short_nudge_is_not_a_gesture():
    rng = np.random.default_rng(4)
    phases = [Phase(6.0, 0.0, 0.0), Phase(1.0, 0.1, 0.0), Phase(8.0, 0.0, 0.0)]
    t, truth, meas, est = _track(phases, 2.0, rng)
    seg = GestureSegmenter()
    out = _feed_all(seg, t, est, meas)
    assert not any(out)
    assert seg.dropped["path too short"] == 1


def test_losing_the_target_abandons_the_gesture():
    rng = np.random.default_rng(6)
    phases, _ = triangle_phases(0.1, lead_still_s=7.0, tail_still_s=8.0)
    t, truth, meas, est = _track(phases, 2.0, rng)
    valid = ~((t > 15.0) & (t < 20.0))  # 5 s without the target, mid-gesture
    seg = GestureSegmenter()
    out = [seg.feed(ti, x, y, bool(ok), (mx, my)) for ti, (x, y), (mx, my), ok in zip(t, est, meas, valid, strict=True)]
    assert not any(out)  # neither the gesture nor its remainder after the loss
    assert seg.dropped["target lost"] == 1
    assert seg.dropped["no still lead-in"] >= 1


def test_bad_samples_are_counted_not_fatal():
    seg = GestureSegmenter()
    assert seg.feed(1.0, float("nan"), 0.0) is None
    seg.feed(2.0, 1.0, 0.0)
    assert seg.feed(1.5, 1.0, 0.0) is None
    assert seg.dropped["bad sample"] == 2


def test_hinge_and_ramp_fits_are_exact_on_clean_data():
    t = np.arange(0.0, 12.0, 1 / 30)
    x = np.clip(t - 3.0, 0.0, 5.0) * 0.08
    y = -0.5 * x
    assert fit_onset(t, x, y, 0.0, 6.0) == pytest.approx(3.0, abs=0.003)
    assert fit_stop(t, x, y, 5.0, 12.0) == pytest.approx(8.0, abs=0.003)
    a, b = fit_ramp(t, x, y, (2.0, 4.0), (7.0, 9.0))
    assert (a, b) == pytest.approx((3.0, 8.0), abs=0.003)
    assert math.isnan(fit_onset(t[:4], x[:4], y[:4], 0.0, 1.0))


def test_picking_up_the_track_mid_gesture_gives_no_partial_gesture():
    rng = np.random.default_rng(8)
    phases, (t0, t1) = triangle_phases(0.1, lead_still_s=7.0, tail_still_s=8.0)
    t, truth, meas, est = _track(phases, 2.0, rng)
    late = t > t0 + 6.0  # first seen during the second side
    gestures = segment_track(t[late], est[late, 0], est[late, 1], measured_x=meas[late, 0], measured_y=meas[late, 1])
    assert gestures == []


def test_acceleration_ramps_are_corrected_when_known():
    """A messenger that accelerates at 1 m/s² and brakes at 0.8 m/s² (the simulator's TurtleBot3)."""
    v, acc, dec = 0.2, 1.0, 0.8
    t = np.arange(0.0, 40.0, 1 / 30)
    # one straight side of 0.4 m with trapezoidal speed, still before and after; starts at 8 s
    t_acc, t_dec = v / acc, v / dec
    cruise = (0.4 - v * t_acc / 2 - v * t_dec / 2) / v
    t0, t1 = 8.0, 8.0 + t_acc + cruise + t_dec
    tau = t - t0
    s = np.where(tau < 0, 0.0, np.where(tau < t_acc, 0.5 * acc * tau**2, 0.5 * v * t_acc + v * (tau - t_acc)))
    after = t - (t0 + t_acc + cruise)
    s = np.where(after > 0, 0.5 * v * t_acc + v * cruise + v * np.minimum(after, t_dec)
                 - 0.5 * dec * np.minimum(after, t_dec) ** 2, s)
    x, y = 2.0 - s, np.zeros_like(s)
    open_side = {"min_path_m": 0.2, "min_motion_s": 1.0, "max_closure_m": math.inf}
    plain = segment_track(t, x, y, params=SegmentParams(**open_side, accel_m_s2=math.inf, decel_m_s2=math.inf))
    fixed = segment_track(t, x, y, params=SegmentParams(**open_side, accel_m_s2=acc, decel_m_s2=dec))
    assert len(plain) == len(fixed) == 1
    assert plain[0].t_start - t0 == pytest.approx(v / (2 * acc), abs=0.02)  # the hinge sits mid-ramp
    assert fixed[0].t_start == pytest.approx(t0, abs=0.02)
    assert fixed[0].t_motion_end == pytest.approx(t1, abs=0.02)


def test_driving_somewhere_and_stopping_is_not_a_gesture():
    """An approach (or a departure): still, 1.5 m straight, still. It is not closed, so not a gesture (said once
    it has been still end_still_s + open_grace_s: 8.5 s, and the stop is seen about 2 s late)."""
    rng = np.random.default_rng(9)
    phases = [Phase(7.0, 0.0, 0.0), Phase(10.0, 0.15, 0.0), Phase(12.0, 0.0, 0.0)]
    t, truth, meas, est = _track(phases, 3.0, rng)
    seg = GestureSegmenter()
    out = _feed_all(seg, t, est, meas)
    assert not any(out)
    assert seg.dropped["not a closed shape"] == 1


def _slow_corner_triangle(v_m_s: float, corner_2_s: float) -> list[Phase]:
    """A triangle whose second corner pause lasts ``corner_2_s`` (how a slow side seen late makes it look)."""
    side = Phase(0.4 / v_m_s, v_m_s, 0.0)
    corner = Phase(4.0, 0.0, (2 * math.pi / 3) / 4.0)
    slow = Phase(corner_2_s, 0.0, (2 * math.pi / 3) / corner_2_s)
    return [Phase(7.0, 0.0, 0.0), side, corner, side, slow, side, corner, Phase(9.0, 0.0, 0.0)]


def test_a_corner_that_looks_longer_than_end_still_keeps_the_triangle_whole():
    # a 7 s pause (end_still_s is 5 s): the run is not back where it began, so it waits open_grace_s more
    rng = np.random.default_rng(21)
    t, truth, meas, est = _track(_slow_corner_triangle(0.06, 7.0), 2.5, rng)
    got = [g for g in _feed_all(GestureSegmenter(IDEAL), t, est, meas) if g is not None]
    assert len(got) == 1 and len(got[0].motions) == 3
    without = GestureSegmenter(SegmentParams(accel_m_s2=math.inf, decel_m_s2=math.inf, open_grace_s=0.0))
    assert not any(_feed_all(without, t, est, meas))  # cut after two sides: neither part is a closed shape
    assert without.dropped["not a closed shape"] >= 1


def test_an_approach_taken_in_with_the_shape_is_split_off():
    # it drives up (1.5 m), holds still 6.5 s (the messenger's lead-in, no alignment turn), then draws
    rng = np.random.default_rng(22)
    approach = [Phase(3.0, 0.0, 0.0), Phase(7.5, 0.2, 0.0), Phase(6.5, 0.0, 0.0)]
    triangle = _slow_corner_triangle(0.2, 4.0)[1:]
    t, truth, meas, est = _track(approach + triangle, 2.5, rng)
    # a long grace: the approach's run is still open when the first side starts, so the two are one run
    seg = GestureSegmenter(SegmentParams(accel_m_s2=math.inf, decel_m_s2=math.inf, open_grace_s=6.0))
    got = [g for g in _feed_all(seg, t, est, meas) if g is not None]
    assert len(got) == 1 and len(got[0].motions) == 3
    first_side = sum(p.duration_s for p in approach)
    assert got[0].t_start == pytest.approx(first_side, abs=0.1)


@pytest.mark.parametrize("gap_s", [1.0, 2.0])
def test_frames_lost_as_the_shape_sets_off_leave_its_start_in_the_trace(gap_s):
    """A starved detector loses frames just as the first side begins: the trace still starts where the
    shape began (the last still sample), so it is closed and reads as a triangle."""
    from services.classify.classifier import classify

    rng = np.random.default_rng(11)
    phases, (t0, t1) = triangle_phases(0.1, lead_still_s=7.0, tail_still_s=4.0)
    t, truth, meas, est = _track(phases, 2.5, rng)
    kept = ~((t > t0 - 0.2) & (t < t0 - 0.2 + gap_s))
    (g,) = segment_track(t[kept], est[kept, 0], est[kept, 1], measured_x=meas[kept, 0], measured_y=meas[kept, 1])
    assert g.t[0] <= t0 - 0.2 and math.dist((g.x[0], g.y[0]), truth[np.searchsorted(t, t0)]) < 0.03
    assert classify(g.t, g.x, g.y).shape == "triangle"
