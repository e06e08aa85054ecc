"""Odometry's heading drift learnt from scan matches (services/localize/drift.py) and taken off by the service."""

from __future__ import annotations

import math

import numpy as np
import pytest

from services.localize.drift import DriftParams, HeadingDrift
from services.localize.service import LocalizeService
from shared import keys
from shared.maps import load_any_map
from shared.messages import Odometry, encode
from shared.service import InProcessBus


def _matches_along(rate: float, steps: int, ds: float, rng, match_std_deg: float = 0.5, turn_every: int = 0):
    """(map yaw, odom yaw, odom s) of matches on a drive that turns now and then, odometry drifting ``rate``."""
    yaw_true = yaw_odom = s = 0.0
    out = []
    for i in range(steps):
        out.append((yaw_true + math.radians(rng.normal(0.0, match_std_deg)), yaw_odom, s))
        turn = math.radians(30.0) if turn_every and i % turn_every == 0 else 0.0
        yaw_true += turn
        yaw_odom += turn + rate * ds
        s += ds
    return out


@pytest.mark.parametrize("rate_deg", [-1.3, 0.7, 1.0])
def test_the_fit_finds_the_drift_through_match_noise_and_turns(rate_deg):
    rng = np.random.default_rng(5)
    drift = HeadingDrift()
    for m in _matches_along(math.radians(rate_deg), 300, 0.05, rng, turn_every=40):  # 15 m, 0.05 m apart
        drift.add_match(*m)
    assert math.degrees(drift.rate) == pytest.approx(rate_deg, abs=0.15)


def test_nothing_is_taken_off_before_enough_travel_and_never_more_than_the_clamp():
    drift = HeadingDrift(DriftParams(min_travel_m=3.0, max_rate_deg_per_m=3.0))
    for m in _matches_along(math.radians(10.0), 20, 0.1, np.random.default_rng(1), match_std_deg=0.0):
        drift.add_match(*m)
    assert drift.travel_m == pytest.approx(1.9) and drift.rate == 0.0  # 1.9 m: not yet
    for m in _matches_along(math.radians(10.0), 60, 0.1, np.random.default_rng(1), match_std_deg=0.0)[20:]:
        drift.add_match(*m)
    assert drift.rate == pytest.approx(math.radians(3.0))  # clamped


def test_a_pure_turn_says_nothing_and_a_broken_chain_makes_no_pair():
    drift = HeadingDrift(DriftParams(min_travel_m=0.0))
    drift.add_match(0.0, 0.0, 0.0)
    drift.add_match(1.0, 1.05, 0.0)  # turned in place, odometry 3 deg more: a turn error, not a drift
    assert drift.rate == 0.0 and drift.travel_m == 0.0
    drift.break_chain()
    drift.add_match(0.0, 2.0, 5.0)  # after being lost: no pair with the match before
    assert drift.travel_m == 0.0


def test_the_service_drives_a_drifting_robot_straight_between_matches():
    """Odometry that turns 1 deg/m left on a straight drive: after matches along the first metres, the
    published frame keeps the robot's map heading straight where no scan comes (open floor)."""
    robot = "messenger"
    bus = InProcessBus()
    svc = LocalizeService(bus.transport(), robot, load_any_map("testbed"), (2.0, 3.0, 0.0), worker="w0")
    svc.drift = HeadingDrift(DriftParams(min_travel_m=1.0))
    k = math.radians(1.0)
    feed = bus.transport()
    x = y = yaw = 0.0
    t = 0.0
    for i in range(200):  # 0.02 m per sample at 50 Hz: 4 m
        feed.publish(keys.odom(robot), encode(Odometry(x=x, y=y, yaw=yaw, linear=1.0, stamp=t)))
        svc.step()
        if i < 100 and i % 10 == 0:  # a "match" every 0.2 m for the first 2 m: the truth, heading 0
            svc.drift.add_match(0.0, yaw, svc.travel_m)
        x, y = x + 0.02 * math.cos(yaw), y + 0.02 * math.sin(yaw)
        yaw += k * 0.02
        t += 0.02
    assert math.degrees(svc.drift.rate) == pytest.approx(1.0, abs=0.01)
    _, _, map_yaw = svc.frame.to_map(x, y, yaw)
    # odometry turned 4 deg; taken off from 1 m on (3 m of it), so the map heading is about 1 deg, not 4
    assert 0.5 < math.degrees(map_yaw) < 1.5


def test_a_wrong_fit_is_not_learnt_as_drift():
    rng = np.random.default_rng(2)
    drift = HeadingDrift()
    matches = _matches_along(math.radians(0.8), 200, 0.05, rng)
    for i, (map_yaw, odom_yaw, s) in enumerate(matches):
        if i == 120:  # one match 9 deg off (a lost robot's wrong fit), 5 cm after the last
            map_yaw += math.radians(9.0)
        drift.add_match(map_yaw, odom_yaw, s)
    assert drift.outliers >= 1
    assert math.degrees(drift.rate) == pytest.approx(0.8, abs=0.15)


def test_the_fit_tells_the_turn_error_from_the_drift():
    """A drive that turns as much as it travels: odometry drifting 1 deg/m and turning 0.7 % short; both found."""
    rng = np.random.default_rng(3)
    k, c = math.radians(1.0), -0.007
    drift = HeadingDrift()
    yaw_true = yaw_odom = s = turned = 0.0
    for i in range(400):
        drift.add_match(yaw_true + math.radians(rng.normal(0.0, 0.5)), yaw_odom, s, turned)
        ds, turn = (0.1, 0.0) if i % 4 else (0.0, math.radians(rng.choice([-120.0, 90.0, 200.0])))
        yaw_true += turn
        odom_turn = turn / (1.0 - c)  # so that c of odometry's turn is its error
        yaw_odom += odom_turn + k * ds
        s, turned = s + ds, turned + odom_turn
    assert math.degrees(drift.rate) == pytest.approx(1.0, abs=0.15)
    assert drift.turn_scale == pytest.approx(c, abs=0.002)


def test_the_service_keeps_a_spinning_robot_s_heading_between_matches():
    """Odometry that turns 1 % too far: after matched turning, two more full turns on the spot without a match
    leave the map heading within half a degree (7 deg on odometry alone)."""
    robot = "messenger"
    bus = InProcessBus()
    svc = LocalizeService(bus.transport(), robot, load_any_map("testbed"), (2.0, 3.0, 0.0), worker="w0")
    feed = bus.transport()
    yaw_true = yaw_odom = t = 0.0
    step = math.radians(2.0)  # [rad] true turn per sample

    def map_error_deg() -> float:  # of the last sample fed
        _, _, map_yaw = svc.frame.to_map(0.0, 0.0, math.remainder(yaw_odom - 1.01 * step, 2 * math.pi))
        return math.degrees(math.remainder(map_yaw - (yaw_true - step), 2 * math.pi))

    for i in range(720):  # two turns with a match every 30 deg (fitted, the frame left alone), then two without
        if i == 360:
            after_matches = map_error_deg()
        feed.publish(keys.odom(robot), encode(Odometry(yaw=math.remainder(yaw_odom, 2 * math.pi), angular=1.0,
                                                       stamp=t)))
        svc.step()
        if i < 360 and i % 15 == 0:
            svc.drift.add_match(math.remainder(yaw_true, 2 * math.pi), math.remainder(yaw_odom, 2 * math.pi),
                                svc.travel_m, svc.turn_rad)
        yaw_true, yaw_odom, t = yaw_true + step, yaw_odom + 1.01 * step, t + 0.02
    assert svc.drift.turn_scale == pytest.approx(0.01 / 1.01, abs=1e-3)
    # over the last two turns the map heading moved less than half a degree; odometry's own moved 7.2 deg
    assert abs(map_error_deg() - after_matches) < 0.5
    assert math.degrees(360 * 0.01 * step) == pytest.approx(7.2)  # what odometry alone gained meanwhile
