"""sim_bridge.checks.scan_match: one scan finds the robot's pose near a drifted prior at random free places."""

import pytest

from sim_bridge.checks.scan_match import main, measure


def test_the_messengers_lidar_finds_its_pose_within_centimetres_on_the_testbed():
    out = measure("testbed", "messenger", places=2, seed=3)
    assert out["scans"] == 8 and out["matched"] >= 6
    assert out["pos_rms_m"] < 0.06 and out["yaw_rms_deg"] < 0.6  # the prior's own error: 0.07 m, 1 deg


def test_cli_rejects_no_places(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--places", "0"])
    assert exc.value.code == 2 and "--places" in capsys.readouterr().err
