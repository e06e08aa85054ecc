"""shared.pose_history: poses by time, for placing late sensor readings."""

from __future__ import annotations

import math

import pytest

from shared.pose_history import PoseHistory


def test_heading_is_interpolated_the_short_way_across_pi():
    h = PoseHistory()
    h.add(0.0, 0.0, 0.0, math.pi - 0.1)
    h.add(1.0, 0.0, 0.0, -math.pi + 0.1)  # 0.2 rad further round, not 6.08 back
    _, _, yaw = h.at(0.5)
    assert math.cos(yaw) == pytest.approx(-1.0) and math.sin(yaw) == pytest.approx(0.0, abs=1e-9)


def test_bad_and_backward_stamps_are_ignored_and_a_restarted_clock_starts_over():
    h = PoseHistory(restart_s=1.0)
    assert h.add(10.0, 1.0, 0.0, 0.0) and h.add(10.5, 2.0, 0.0, 0.0)
    assert not h.add(10.2, 9.0, 9.0, 0.0)  # a little late: dropped, the history stays in order
    assert not h.add(11.0, math.nan, 0.0, 0.0)
    assert h.at(10.25) == pytest.approx((1.5, 0.0, 0.0)) and len(h) == 2
    assert h.add(0.1, 5.0, 5.0, 1.0)  # far before the newest: the clock began again
    assert len(h) == 1 and h.at(10.0) == (5.0, 5.0, 1.0)


def test_an_empty_history_has_no_pose_and_the_ends_are_held():
    h = PoseHistory(maxlen=3)
    assert h.at(1.0) is None
    for k in range(5):
        h.add(float(k), float(k), 0.0, 0.0)
    assert len(h) == 3 and h.at(0.0) == (2.0, 0.0, 0.0) and h.at(9.0) == (4.0, 0.0, 0.0)
