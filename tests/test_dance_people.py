"""The messenger's person boxes against its lidar and map (services/dance/people.py), on the simulator's testbed.

The poses are a small grid near the manipulator cell, not the trials' seeds."""

from __future__ import annotations

import math

import pytest

from services.dance.people import people_boxes
from services.plan.costmap import CostmapParams, build_costmap
from shared.maps import load_testbed_map
from sim_bridge.scan import SCANNERS, raycast_scan
from sim_bridge.world import World


@pytest.fixture(scope="module")
def detector():
    from services.detect.backends import BuiltinDetector

    return BuiltinDetector(threads=1)


@pytest.fixture(scope="module")
def clearance_at():
    return build_costmap(load_testbed_map(), CostmapParams()).clearance_at


def seen(pose, humans, detector):
    scenario = {"name": "people", "seed": 3, "map": "builtin:testbed",
                "robots": [{"name": "messenger", "kind": "messenger", "pose": list(pose)}], "humans": humans}
    world = World.from_scenario(scenario)
    world.step(0.1)
    frame = world.render_camera("messenger")
    scan = raycast_scan(world, "messenger", SCANNERS["messenger"], 1)
    x, y, yaw = world.true_pose("messenger")
    return detector.detect(frame.rgb), world.camera_info("messenger"), scan, (x, y, yaw)


@pytest.mark.parametrize("pose", [(4.5, 0.9, 175.0), (3.8, 2.2, -150.0)])
def test_the_manipulator_cell_read_as_a_person_is_dropped(pose, detector, clearance_at):
    boxes, camera, scan, at = seen(pose, [], detector)
    assert any(b.label == "person" for b in boxes), "the detector no longer reads the cell as a person"
    assert people_boxes(boxes, camera, scan, at, clearance_at) == []
    # without the lidar (or the map) nothing is dropped
    assert len(people_boxes(boxes, camera, None, at, clearance_at)) == sum(b.label == "person" for b in boxes)
    assert len(people_boxes(boxes, camera, scan, at, None)) == sum(b.label == "person" for b in boxes)


# the last: 0.5 m before the west wall, which the lidar sees
@pytest.mark.parametrize("me, her", [((8.0, 3.0), (5.3, 3.0)), ((8.0, 3.0), (4.9, 3.4)), ((3.3, 3.2), (0.5, 3.2))])
def test_a_person_standing_in_front_of_it_is_kept(me, her, detector, clearance_at):
    humans = [{"name": "alice", "pose": [her[0], her[1], 0.0], "body": "neutral", "shirt": [200, 60, 40]}]
    boxes, camera, scan, at = seen((*me, 180.0), humans, detector)
    kept = people_boxes(boxes, camera, scan, at, clearance_at)
    assert kept, f"she was dropped (boxes {boxes})"
    bearing = math.atan2(her[1] - me[1], her[0] - me[0]) - math.pi
    assert any(abs(math.remainder(math.atan2(*reversed(_ray(b, camera))) - bearing, 2 * math.pi)) < 0.15 for b in kept)


def _ray(box, camera):
    from shared.camera import pixel_ray

    r = pixel_ray(0.5 * (box.x1 + box.x2), 0.5 * (box.y1 + box.y2), camera)
    return r[0], r[1]
