"""The simulated human's pointing is read from the messenger's camera while she stands turned a little, and her
own torso hides it once she is turned far (sim_bridge.checks.pointing_view)."""

import pytest

from sim_bridge.checks.pointing_view import DEFAULT_SCENARIO, main, read_fractions
from sim_bridge.trials.placement import PlacementParams


def test_a_point_is_read_within_the_placements_turn_and_hidden_far_beyond_it():
    turn = int(PlacementParams().max_turn_from_messenger_deg)
    fractions = read_fractions(DEFAULT_SCENARIO, frames=6, turns_deg=(-turn, 0, turn, 90), bodies=("point_right",))
    row = fractions["point_right"]
    assert min(row[-turn], row[0], row[turn]) >= 0.5, row
    assert row[90] == 0.0, row  # side on: her pointing arm's shoulder is behind her


def test_cli_rejects_no_frames(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--frames", "0"])
    assert exc.value.code == 2 and "--frames" in capsys.readouterr().err
