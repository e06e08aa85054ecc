"""Key expressions: one module, validated robot ids, wildcards that work."""

import pytest

from shared import keys


@pytest.mark.parametrize("robot", ["package", "messenger", "r1", "tb3_burger-2"])
def test_valid_robot_ids(robot):
    assert keys.rgb(robot) == f"waggle/{robot}/camera/rgb"


@pytest.mark.parametrize("robot", ["", "Package", "1robot", "a/b", "a*", "a b", "x" * 40, None, "a$"])
def test_invalid_robot_ids(robot):
    with pytest.raises(ValueError, match="robot id"):
        keys.rgb(robot)


def test_wildcards_match_as_on_the_wire():
    assert keys.matches("waggle/*/track/**", keys.track_estimate("package"))
    assert keys.matches("waggle/*/track/**", keys.gesture_trace("messenger"))
    assert not keys.matches("waggle/*/track/**", keys.detections("package"))
    assert keys.matches(keys.alive_pattern("package"), keys.alive("package", "detect", "w1"))
    assert not keys.matches(keys.alive_pattern("package"), keys.alive("messenger", "detect", "w1"))
    assert keys.matches(keys.STATUS_ALL, keys.status("package", "track", "w0"))


def test_ground_truth_is_outside_the_robot_namespace():
    assert not keys.matches("waggle/**", keys.sim_truth_poses())
    assert not keys.matches("waggle/**", keys.sim_truth_boxes("package"))


def test_parse_alive():
    assert keys.parse_alive(keys.alive("package", "detect", "w1")) == ("package", "detect", "w1")
    with pytest.raises(ValueError):
        keys.parse_alive("waggle/package/camera/rgb")


def test_worker_and_service_names_are_validated():
    with pytest.raises(ValueError, match="worker"):
        keys.alive("package", "detect", "W/1")
