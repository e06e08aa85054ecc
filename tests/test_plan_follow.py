"""P-controllers and box ranging (following without depth, as in the paper)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from services.plan.dwa import RobotLimits
from services.plan.follow import (
    ApproachParams,
    FollowParams,
    approach_command,
    box_range_bearing,
    follow_command,
    range_from_box,
    target_range_m,
)
from shared.camera import intrinsics_from_fov, project
from shared.messages import Box

INFO = intrinsics_from_fov(640, 480, 69.4, mount_height_m=0.9, tilt_down_rad=math.radians(15), mount_x_m=0.1)


def box_of(x: float, y: float, height: float, half: float) -> Box:
    """The box of a square prism standing at (x, y) [robot frame], clipped to the image."""
    corners = np.array([[x + dx, y + dy, z] for dx in (-half, half) for dy in (-half, half) for z in (0.0, height)])
    u, v, _ = project(corners, INFO)
    return Box(label="t", x1=float(max(u.min(), 0)), x2=float(min(u.max(), INFO.width - 1)),
               y1=float(max(v.min(), 0)), y2=float(min(v.max(), INFO.height - 1)))


@pytest.mark.parametrize("x, y, height, half, method", [
    (1.0, 0.0, 0.26, 0.07, "top"),  # a messenger close by: bottom below the image; flat top: off by <= a radius
    (2.0, 0.3, 0.26, 0.07, "floor"),
    (3.5, -0.8, 0.26, 0.07, "floor"),
    (3.0, -0.5, 1.45, 0.177, "height"),  # a package robot (taller than the camera), all in view
    (6.0, 0.0, 1.75, 0.12, "height"),  # a person far away: whole body in view, ranged by box size
    (8.0, 1.0, 1.75, 0.12, "height"),
    (1.6, 0.1, 1.75, 0.12, "floor"),  # a person at following distance: head cut, feet visible
])
def test_box_ranging_recovers_the_position(x, y, height, half, method):
    got = box_range_bearing(box_of(x, y, height, half), INFO, height, near_surface_m=half)
    assert got.method == method
    tolerance = half + 0.01 if method == "top" else 0.03 * math.hypot(x, y)
    assert got.range_m == pytest.approx(math.hypot(x, y), abs=tolerance)
    assert got.bearing_rad == pytest.approx(math.atan2(y, x), abs=0.03)


def test_box_ranging_gives_nan_when_nothing_is_usable():
    box = Box(label="t", x1=0.0, x2=639.0, y1=0.0, y2=479.0)  # fills the image
    assert math.isnan(box_range_bearing(box, INFO, 1.75).range_m)
    assert box_range_bearing(box, INFO, 1.75).method == "none"
    assert math.isnan(box_range_bearing(Box(label="t", x1=1, x2=5, y1=100, y2=100), INFO, 1.75).range_m)


def test_a_box_cut_top_and_bottom_is_never_ranged_beyond_where_the_image_meets_the_floor():
    """A person right in front of the messenger's low camera, partly seen: a narrow box cut by both image edges.
    Its width alone says metres (0.3 m read 3.7 m on development seed depot 451); her feet, below the image,
    are nearer than where its bottom row meets the floor."""
    from shared.camera import camera_origin, floor_intersection

    cam = intrinsics_from_fov(640, 480, 62.2, mount_height_m=0.22)  # the messenger's camera
    narrow = Box(label="person", x1=300.0, y1=0.0, x2=340.0, y2=479.0)
    width_only = cam.fx * 0.45 / 40.0  # [m] what the width of 0.45 m says
    got = box_range_bearing(narrow, cam, 1.75, near_surface_m=0.12, target_width_m=0.45)
    edge = floor_intersection(320.0, cam.height - 1, cam)
    bound = math.hypot(*(edge - camera_origin(cam))[:2]) + 0.12
    assert got.method == "width" and width_only > 3.0
    assert got.range_m == pytest.approx(bound, abs=1e-6) and got.range_m < 0.7
    wide = Box(label="person", x1=40.0, y1=0.0, x2=600.0, y2=479.0)  # a wide one: its width is the nearer bound
    assert box_range_bearing(wide, cam, 1.75, near_surface_m=0.12, target_width_m=0.45).range_m < bound


def test_range_from_box_pinhole():
    assert range_from_box(100.0, 0.5, 400.0) == pytest.approx(2.0)
    assert math.isnan(range_from_box(0.0, 0.5, 400.0))
    assert math.isnan(range_from_box(math.nan, 0.5, 400.0))
    assert target_range_m(1.3, 100.0, 0.5, 400.0) == 1.3  # depth wins
    assert target_range_m(0.0, 100.0, 0.5, 400.0) == pytest.approx(2.0)  # no depth reading: box size
    assert target_range_m(None, 100.0, 0.5, 400.0) == pytest.approx(2.0)


def test_follow_command_laws():
    limits = RobotLimits()
    p = FollowParams(set_distance_m=1.0, k_linear=1.0, k_angular=2.0)
    assert follow_command(1.0, 0.0, p, limits) == (0.0, 0.0)
    v, w = follow_command(1.3, 0.0, p, limits)
    assert v == pytest.approx(0.3) and w == 0.0
    v, _ = follow_command(0.5, 0.0, p, limits)
    assert v == 0.0  # never reverses (min_linear_m_s = 0): too close means stand still
    v, w = follow_command(3.0, 0.3, p, limits)
    assert 0.0 < v < 2.0 and w == pytest.approx(0.6)  # slows while turning towards the target
    v, _ = follow_command(30.0, 0.0, p, limits)
    assert v == limits.max_linear_m_s
    _, w = follow_command(2.0, 3.0, p, limits)
    assert w == limits.max_angular_rad_s
    v, _ = follow_command(1.0, 0.0, p, limits, target_speed_m_s=0.25)
    assert v == pytest.approx(0.25)  # feed-forward keeps pace with a moving target
    assert follow_command(math.nan, 0.0, p, limits) == (0.0, 0.0)
    assert follow_command(2.0, math.inf, p, limits) == (0.0, 0.0)


def test_follow_backs_off_slowly_only_when_allowed():
    limits = RobotLimits()  # DWA itself never reverses (min_linear_m_s = 0)
    backing = FollowParams(set_distance_m=3.0, k_linear=1.0, max_reverse_m_s=0.2)
    v, _ = follow_command(2.9, 0.0, backing, limits)
    assert v == pytest.approx(-0.1)  # proportional when a little too close
    v, _ = follow_command(1.0, 0.0, backing, limits)
    assert v == pytest.approx(-0.2)  # capped: the camera does not see behind
    v, _ = follow_command(1.0, 0.0, FollowParams(set_distance_m=3.0, k_linear=1.0), limits)
    assert v == 0.0
    v, w = follow_command(2.0, 1.2, backing, limits)
    assert v == 0.0 and w > 0  # turns to the target before backing off sideways


def test_approach_command_arrives_and_turns_first():
    p = ApproachParams(tolerance_m=0.1, max_speed_m_s=0.3)
    assert approach_command(0.0, 0.0, 0.0, 0.05, 0.0, p) == (0.0, 0.0, True)
    v, w, arrived = approach_command(0.0, 0.0, 0.0, 2.0, 0.0, p)
    assert not arrived and v == pytest.approx(0.3) and w == 0.0
    v, w, _ = approach_command(0.0, 0.0, 0.0, -1.0, 0.0, p)  # goal behind: turn on the spot
    assert v == 0.0 and abs(w) > 0
    assert approach_command(math.nan, 0.0, 0.0, 1.0, 0.0, p) == (0.0, 0.0, False)
