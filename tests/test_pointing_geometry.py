"""Where the messenger places a pointing person and how far off her combined ray a target lies
(sim_bridge.checks.pointing_geometry): a near target is off in angle by her place's error, which the pointing's
station tolerance allows for."""

import math

import pytest

from services.pose.vocabulary import PointingParams, station_tolerance_deg
from sim_bridge.checks.pointing_geometry import main, measure


def test_at_the_trials_farthest_a_near_target_is_within_its_tolerance_and_off_by_her_place():
    row = measure(frames=4, human_distances_m=(4.5,), target_distances_m=(1.2,), turns_deg=(0.0,),
                  bodies=("point_right",))["4.5"]
    (place,), (off,) = row["position_error_m"], row["targets"]["1.2"]["angle_off_deg"]
    assert 0.0 < place < 1.0
    assert off <= station_tolerance_deg(1.2)
    # what misplacing her turns the ray by at 1.2 m, plus the arm's own few degrees
    assert off <= math.degrees(math.atan2(place, 1.2)) + PointingParams().max_station_angle_deg


def test_cli_rejects_no_frames(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--frames", "0"])
    assert exc.value.code == 2 and "--frames" in capsys.readouterr().err
