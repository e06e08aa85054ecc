"""Constant-velocity Kalman tracking: smoothing, gating, coasting through missed frames, reset."""

from __future__ import annotations

import math

import numpy as np
import pytest

from services.track.depth import d435_depth_rms_m
from services.track.kalman import KalmanParams, TargetTracker, process_noise
from services.track.simulate import sample_motion, triangle_phases

FOCAL_PX = 466.0


def _noisy_triangle(v_m_s: float, distance_m: float, seed: int):
    phases, _ = triangle_phases(v_m_s, lead_still_s=2.0, tail_still_s=2.0)
    t = np.arange(0.0, sum(p.duration_s for p in phases), 1 / 30)
    truth = sample_motion(phases, t, x0=distance_m, y0=0.0, yaw0=math.pi)[:, :2]
    sz, sl = float(d435_depth_rms_m(distance_m, FOCAL_PX)), 2.0 * distance_m / FOCAL_PX
    r = np.diag([sz**2, sl**2])
    rng = np.random.default_rng(seed)
    meas = truth + rng.normal(size=truth.shape) * [sz, sl]
    return t, truth, meas, r


@pytest.mark.parametrize("v_m_s,distance_m", [(0.05, 2.0), (0.2, 2.0), (0.1, 3.5)])
def test_smoothing_lowers_the_position_error(v_m_s, distance_m):
    t, truth, meas, r = _noisy_triangle(v_m_s, distance_m, seed=1)
    trk = TargetTracker()
    est = np.array([[s.x, s.y] for s in (trk.step(ti, zi, r) for ti, zi in zip(t, meas, strict=True))])
    raw_err = np.sqrt(np.mean(np.sum((meas - truth) ** 2, axis=1)))
    kf_err = np.sqrt(np.mean(np.sum((est - truth) ** 2, axis=1)))
    assert kf_err < 0.7 * raw_err, (kf_err, raw_err)


def test_velocity_is_estimated():
    t = np.arange(0, 5, 1 / 30)
    trk = TargetTracker()
    r = np.eye(2) * 0.005**2
    rng = np.random.default_rng(0)
    for ti in t:
        s = trk.step(ti, np.array([1.0 + 0.1 * ti, 0.5 - 0.05 * ti]) + rng.normal(size=2) * 0.005, r)
    assert (s.vx, s.vy) == pytest.approx((0.1, -0.05), abs=0.02)
    assert s.covariance.shape == (4, 4)


def test_outlier_is_gated_and_the_track_rides_through_misses():
    params = KalmanParams(max_misses=5, reset_after_s=2.0)
    trk = TargetTracker(params)
    r = np.eye(2) * 0.01**2
    for k in range(30):
        trk.step(k / 30, np.array([2.0, 0.0]), r)
    s = trk.step(30 / 30, np.array([4.0, 1.0]), r)  # a wrong detection: 2 m away
    assert s.gated and not s.updated
    assert (s.x, s.y) == pytest.approx((2.0, 0.0), abs=0.01)
    valid = [trk.step((31 + k) / 30).valid for k in range(8)]  # frames without measurement
    # 1 gated + 8 empty frames: valid while fewer than max_misses in a row
    assert valid[:3] == [True] * 3 and valid[-1] is False
    s = trk.step(40 / 30, np.array([2.01, 0.0]), r)
    assert s.updated and s.valid


def test_reset_after_a_long_loss_and_reinitialise():
    trk = TargetTracker(KalmanParams(reset_after_s=1.0))
    r = np.eye(2) * 0.01**2
    trk.step(0.0, np.array([2.0, 0.0]), r)
    trk.step(0.5)
    assert trk.active
    assert trk.step(1.6) is None  # lost too long: forgotten
    assert not trk.active
    s = trk.step(1.7, np.array([5.0, 1.0]), r)
    assert s.reinitialised and (s.x, s.y) == (5.0, 1.0)


def test_persistent_jump_reinitialises():
    params = KalmanParams(max_gate_rejects=4)
    trk = TargetTracker(params)
    r = np.eye(2) * 0.01**2
    for k in range(10):
        trk.step(k / 30, np.array([2.0, 0.0]), r)
    states = [trk.step((10 + k) / 30, np.array([3.0, 0.0]), r) for k in range(4)]
    assert [s.gated for s in states[:3]] == [True] * 3
    assert states[3].reinitialised and states[3].x == 3.0


def test_stale_and_non_finite_inputs():
    trk = TargetTracker()
    r = np.eye(2) * 0.01**2
    assert trk.step(1.0) is None  # nothing to track yet
    trk.step(1.0, np.array([2.0, 0.0]), r)
    assert trk.step(0.5, np.array([2.0, 0.0]), r) is None  # older stamp
    s = trk.step(1.1, np.array([np.nan, 0.0]), r)  # treated as no measurement
    assert not s.updated
    assert trk.step(float("nan")) is None


def test_process_noise_is_white_acceleration():
    q = process_noise(0.1, KalmanParams(accel_sigma_m_s2=2.0))
    # x-vx block of the discrete white-noise model: var * [[dt^4/4, dt^3/2], [dt^3/2, dt^2]]
    assert q[0, 0] == pytest.approx(4.0 * 0.1**4 / 4)
    assert q[0, 2] == pytest.approx(4.0 * 0.1**3 / 2)
    assert q[2, 2] == pytest.approx(4.0 * 0.1**2)
    assert q[0, 1] == 0.0
