"""The stop's two latencies, from the robot's own stamps (sim_bridge.mission.stop_timing)."""

from __future__ import annotations

import math

from sim_bridge.mission.stop_timing import stop_timing


def test_a_driven_robot_is_timed_to_its_last_nonzero_command():
    cmds = [(9.0, 0.5, 0.0), (10.6, 0.5, 0.2), (10.65, 0.4, 0.0), (10.7, 0.0, 0.0), (10.8, 0.0, 0.0)]
    t = stop_timing(t_order=10.0, blend_s=0.5, stop_stamps=[10.6], cmd_vels=cmds)
    assert math.isclose(t.command_s, 0.1) and math.isclose(t.zero_s, 0.1) and t.met


def test_a_robot_that_keeps_moving_has_no_zero_time_and_misses():
    t = stop_timing(10.0, 0.5, [10.6], [(10.6, 0.3, 0.0), (10.7, 0.3, 0.0)])
    assert t.heard and math.isnan(t.zero_s) and not t.met


def test_slow_command_misses_the_target():
    t = stop_timing(10.0, 0.5, [11.2], [(11.2, 0.0, 0.0)])
    assert math.isclose(t.command_s, 0.7) and t.zero_s == 0.0 and not t.met


def test_a_stop_from_before_the_order_does_not_count():
    t = stop_timing(10.0, 0.5, [3.0], [(3.0, 0.0, 0.0)])
    assert not t.heard and t.as_dict()["command_s"] is None


def test_a_robot_at_rest_stops_at_once():
    t = stop_timing(10.0, 0.5, [10.7], [])
    assert t.zero_s == 0.0 and t.met


def test_a_driven_robot_that_sends_nothing_after_the_stop_is_not_counted_as_stopped():
    t = stop_timing(10.0, 0.5, [10.6], [(10.5, 0.4, 0.0)])
    assert t.heard and math.isnan(t.zero_s) and not t.met
