"""The messenger places the people it sees by their box, and by its lidar where the beams hit them."""

import math

import pytest

from services.dance.people import people_on_map, person_range
from shared.bodies import BODIES
from shared.box_ranging import box_range_bearing
from shared.camera import intrinsics_from_fov
from shared.messages import Box, Detections, LaserScan

CAM = intrinsics_from_fov(640, 480, 62.2, mount_height_m=0.22)  # the messenger's camera
N = 360
PERSON = BODIES["person"]
R = PERSON.near_surface_m  # [m] her radius
INC = 2 * math.pi / N


def scan_with(hits: dict[int, float]) -> LaserScan:
    """A scan from -pi with the given beams returning (index -> range [m]), every other beam nothing."""
    ranges = [0.0] * N
    for i, r in hits.items():
        ranges[i] = r
    return LaserScan(angle_min_rad=-math.pi, angle_increment_rad=INC, range_min_m=0.1, range_max_m=8.0,
                     ranges=ranges)


def legs(range_m: float) -> dict[int, float]:
    """Her legs straight ahead: beams 177-183 (3 deg either side)."""
    return {i: range_m for i in range(177, 184)}


# a close person cut by the image's top and bottom edges, a narrow box (part of her hidden): its width says 6 m
CUT = Box(label="person", score=0.9, x1=300.0, y1=0.0, x2=340.0, y2=479.0)
# a whole person, ranged by the box's height
WHOLE = Box(label="person", score=0.9, x1=300.0, y1=120.0, x2=340.0, y2=330.0)


def det(box: Box) -> Detections:
    return Detections(frame_seq=1, frame_stamp=1.0, width=640, height=480, boxes=[box])


def test_a_cut_box_is_placed_where_the_lidar_hits_her():
    box_only = box_range_bearing(CUT, CAM, PERSON.height_m, R, PERSON.box_width_m)
    assert box_only.method != "height" and box_only.range_m > 3.0  # the box alone puts her metres off
    (x, y), = people_on_map(det(CUT), CAM, (2.0, 1.0, 0.0), scan_with(legs(0.85)))
    assert x == pytest.approx(2.0 + 0.85 + R, abs=0.02) and y == pytest.approx(1.0, abs=0.05)


def test_a_whole_box_keeps_its_range_unless_the_lidar_agrees():
    whole = box_range_bearing(WHOLE, CAM, PERSON.height_m, R, PERSON.box_width_m)
    assert whole.method == "height"
    # a low obstacle 1 m ahead: the lidar hits it, the camera sees her whole behind it
    (x, _), = people_on_map(det(WHOLE), CAM, (0.0, 0.0, 0.0), scan_with(legs(1.0)))
    assert x == pytest.approx(whole.range_m * math.cos(whole.bearing_rad), abs=1e-6)
    # her legs 0.2 m nearer than the box says: the lidar's range (a centimetre where the box gives ten)
    face = whole.range_m - R - 0.2
    (x, _), = people_on_map(det(WHOLE), CAM, (0.0, 0.0, 0.0), scan_with(legs(face)))
    assert x == pytest.approx(face + R, abs=0.02)


def test_without_lidar_returns_the_box_range_stands():
    box_only = box_range_bearing(CUT, CAM, PERSON.height_m, R, PERSON.box_width_m)
    for scan in (None, scan_with({})):
        (x, y), = people_on_map(det(CUT), CAM, (0.0, 0.0, 0.0), scan)
        assert math.hypot(x, y) == pytest.approx(box_only.range_m, abs=1e-6)
    assert math.isnan(person_range(0.0, math.nan, "none", -math.pi, INC, [0.85] * N, R))


def test_boxes_of_other_things_and_absurd_ranges_are_no_people():
    robot = Box(label="package_robot", score=0.9, x1=300.0, y1=200.0, x2=340.0, y2=260.0)
    tiny = Box(label="person", score=0.9, x1=319.0, y1=239.0, x2=320.0, y2=240.0)  # a person 'ranged' 100 m away
    assert people_on_map(Detections(frame_stamp=1.0, width=640, height=480, boxes=[robot, tiny]), CAM,
                         (0.0, 0.0, 0.0), None) == []
