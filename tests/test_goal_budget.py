"""sim_bridge.checks.goal_budget: the terms of a decoded goal's error, from the poses each robot believed and had."""

import math

import pytest

from sim_bridge.checks.goal_budget import error_budget, main


def test_a_package_robot_that_believes_itself_moved_moves_the_goal_but_not_the_read():
    # the package robot at the origin facing +x believes it stands 0.2 m to the left: the goal lands 0.2 m left too
    destination = (6.0, 0.0)
    b = error_budget(destination, (2.5, 0.0, math.pi), (2.5, 0.0, math.pi), (0.0, 0.2, 0.0), (0.0, 0.0, 0.0),
                     (6.0, 0.2, 6.0, 0.0))
    assert b["package_pose_error_m"] == pytest.approx(0.2) and b["goal_error_m"] == pytest.approx(0.2)
    assert b["read_error_m"] == pytest.approx(0.0) and b["true_r_m"] == pytest.approx(6.0)


def test_robots_off_the_line_between_them_are_measured_from_the_truth():
    # the messenger 2.5 m ahead of the package robot, which faces 5 deg left of it; the messenger faces it
    b = error_budget((6.0, 0.0), (2.5, 0.0, math.pi), (2.5, 0.0, math.pi), (0.0, 0.0, math.radians(5.0)),
                     (0.0, 0.0, math.radians(5.0)), (6.0, 0.0, 6.0, math.radians(-5.0)))
    assert b["package_off_line_deg"] == pytest.approx(-5.0) and b["messenger_off_line_deg"] == pytest.approx(0.0)
    assert b["true_theta_deg"] == pytest.approx(-5.0) and b["goal_error_m"] == pytest.approx(0.0, abs=1e-3)


def test_cli_rejects_seeds_that_are_not_numbers(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--seeds", "1,x"])
    assert exc.value.code == 2 and "--seeds" in capsys.readouterr().err
