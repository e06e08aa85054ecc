"""Scenario files and map-derived worlds: bad fields are named, the depot map loads and becomes geometry."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
import yaml

from shared.maps import FREE, OCCUPIED, load_map
from sim_bridge.scenario import ScenarioError, example_path, load_scenario, parse_scenario
from sim_bridge.static import map_world, merged_rectangles
from sim_bridge.world import World

GOOD = {"robots": [{"name": "package", "kind": "package", "pose": [2, 3, 0]},
                   {"name": "messenger", "kind": "messenger", "pose": "messenger_dock"}],
        "humans": [{"name": "alice", "pose": [7, 1.3, 135], "script": [{"t": 1, "body": "point_left"},
                                                                      {"t": 2, "x": 8, "y": 2}]}]}


def with_change(path: list, value):
    import copy

    data = copy.deepcopy(GOOD)
    node = data
    for key in path[:-1]:
        node = node[key]
    if value is KeyError:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return data


@pytest.mark.parametrize("path, value, field", [
    (["robots", 0, "kind"], "forklift", "robots[0].kind"),
    (["robots", 1, "pose"], [1, 2], "robots[1].pose"),
    (["robots", 1, "pose"], "nowhere", "robots[1].pose"),
    (["robots", 0, "pose"], [1, "x", 0], "robots[0].pose[1]"),
    (["robots", 1, "name"], "package", "robots[1].name"),
    (["robots", 0, "name"], "Bad Name", "robots[0].name"),
    (["robots", 0, "name"], KeyError, "robots[0].name"),
    (["robots", 0, "camera"], {"rate_hz": -3}, "robots[0].camera"),
    (["robots", 0, "camera"], {"zoom": 2}, "robots[0].camera.zoom"),
    (["robots", 0, "odometry"], {"slip_std": -1}, "robots[0].odometry"),
    (["robots", 0, "wheels"], 3, "robots[0].wheels"),
    (["robots"], [], "robots"),
    (["humans", 0, "script", 1, "t"], 0.5, "humans[0].script[1].t"),
    (["humans", 0, "script", 0, "body"], "moonwalk", "humans[0].script[0].body"),
    (["humans", 0, "script", 1, "y"], KeyError, "humans[0].script[1].y"),
    (["humans", 0, "pose"], [1, 2, float("nan")], "humans[0].pose[2]"),
    (["humans", 0, "shirt"], [1, 2], "humans[0].shirt"),
    (["map"], "missing/nowhere.yaml", "map"),
    (["map"], "builtin:mars", "map"),
    (["seed"], -1, "seed"),
    (["render"], {"jiter": 0.3}, "render.jiter"),
    (["render"], {"jitter": "lots"}, "render"),
    (["landmark_noise"], {"pixel_std": -1}, "landmark_noise"),
    (["colour"], "red", "colour"),
    (["unknown_is_occupied"], "yes", "unknown_is_occupied"),
])
def test_a_bad_scenario_names_the_field(path, value, field):
    with pytest.raises(ScenarioError) as err:
        parse_scenario(with_change(path, value))
    assert f"field '{field}'" in str(err.value)


def test_a_bad_scenario_file_fails_with_the_file_and_field(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(with_change(["robots", 0, "kind"], "tank")))
    with pytest.raises(ScenarioError, match=r"bad\.yaml: field 'robots\[0\]\.kind'"):
        load_scenario(bad)
    (tmp_path / "broken.yaml").write_text("robots: [\n")
    with pytest.raises(ScenarioError, match="not valid YAML"):
        load_scenario(tmp_path / "broken.yaml")
    from sim_bridge.cli import main

    assert main([str(bad), "--check"]) == 2


def test_a_mission_section_is_kept_for_waggle_demo_and_ignored_by_the_simulator():
    sc = parse_scenario(dict(GOOD, mission={"human": "alice", "walk_to": [10.5, 2.2]}))
    assert sc.mission == {"human": "alice", "walk_to": [10.5, 2.2]}
    with pytest.raises(ScenarioError, match="field 'mission'"):
        parse_scenario(dict(GOOD, mission=[1, 2]))


def test_the_shipped_testbed_scenario_builds():
    sc = load_scenario(example_path("testbed"))
    world = World.from_scenario(sc)
    assert set(world.robot_names) == {"package", "messenger"}
    assert world.robot_kind("messenger") == "messenger"
    x, y, yaw = world.true_pose("messenger")
    assert (x, y) == (5.5, 3.0) and math.cos(yaw) == pytest.approx(-1.0)


def test_depot_map_loader(depot_yaml):
    occ = load_map(depot_yaml)
    assert (occ.cols, occ.rows) == (604, 307)
    assert occ.resolution == 0.05
    # inspected in depot.pgm: image row 153 is grid row 306 - 153 = 153; col 1 is the west wall (pixel 0),
    # col 100 open floor (pixel 254)
    assert occ.grid[153, 1] == OCCUPIED and occ.grid[153, 100] == FREE
    assert not occ.is_free_world(*occ.cell_to_world(153, 1)) and occ.is_free_world(*occ.cell_to_world(153, 100))


def test_depot_map_becomes_merged_static_geometry(depot_yaml):
    occ = load_map(depot_yaml)
    st = map_world(occ)
    occupied = occ.occupied_mask(unknown_is_occupied=False)
    assert len(st.boxes) < occupied.sum() / 3  # merged, not one box per cell
    # the box index grid covers exactly the occupied cells
    assert np.array_equal(st.box_index_grid > 0, occupied)
    area = sum(b.sx * b.sy for b in st.boxes)
    assert area == pytest.approx(occupied.sum() * occ.resolution ** 2)


def test_depot_scenario_robots_stop_at_walls(team_shared, monkeypatch):
    monkeypatch.setenv("WAGGLE_TEAM_SHARED", str(team_shared))  # where the fixture found it, for "team:" maps
    assert World.from_scenario(example_path("depot")).static.occupancy is not None  # the shipped one builds
    world = World.from_scenario({"map": "team:maps/depot.yaml",
                                 "robots": [{"name": "package", "kind": "package", "pose": [4.0, 7.5, 180]}]})
    x0, y0, _ = world.true_pose("package")
    for _ in range(120):  # drive west into the outer wall (x ~ 0.1 m)
        world.set_cmd_vel("package", 0.7, 0.0)
        world.step(0.1)
    x, y, _ = world.true_pose("package")
    assert 0.1 + 0.17 < x < 0.6 and abs(y - y0) < 0.3
    assert any(c.b == "map" for c in world.pop_collisions("package"))


@pytest.mark.parametrize("robots, humans, field, what", [
    ([{"name": "package", "kind": "package", "pose": [14.45, 3.0, 0]}], [], "robots[0].pose", "rack:base"),
    ([{"name": "package", "kind": "package", "pose": [3.0, 3.0, 0]},
      {"name": "messenger", "kind": "messenger", "pose": [3.2, 3.0, 0]}], [], "robots[0].pose", "messenger"),
    ([{"name": "package", "kind": "package", "pose": [3.0, 3.0, 0]}], [{"name": "h", "pose": [1.6, 1.0, 0]}],
     "humans[0].pose", "manipulator:pedestal"),
])
def test_bodies_spawned_inside_something_fail_naming_the_field(robots, humans, field, what):
    with pytest.raises(ScenarioError, match=rf"field '{re.escape(field)}'.*overlaps {what}"):
        World.from_scenario({"robots": robots, "humans": humans})


def test_unknown_map_cells_are_walls_by_default(tmp_path):
    import cv2

    img = np.full((40, 60), 254, np.uint8)  # free 3 m x 2 m room at 0.05 m ...
    img[:, 40:] = 205  # ... whose east third is unknown (trinary with the default ROS thresholds)
    cv2.imwrite(str(tmp_path / "m.pgm"), img)
    (tmp_path / "m.yaml").write_text("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n"
                                     "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    robots = [{"name": "package", "kind": "package", "pose": [1.0, 1.0, 0]}]
    walled = World.from_scenario({"map": str(tmp_path / "m.yaml"), "robots": robots})
    opened = World.from_scenario({"map": str(tmp_path / "m.yaml"), "unknown_is_occupied": False, "robots": robots})
    for w in (walled, opened):
        for _ in range(40):
            w.set_cmd_vel("package", 0.7, 0.0)
            w.step(0.1)
    assert walled.true_pose("package")[0] < 2.0 - 0.17 + 0.02  # stopped at the unknown region (x = 2 m)
    assert 2.5 < opened.true_pose("package")[0] < 3.0  # on to the map's edge, where an invisible fence stops it


def test_merged_rectangles_cover_a_mask_exactly():
    rng = np.random.default_rng(0)
    mask = rng.random((40, 50)) < 0.3
    cover = np.zeros_like(mask, dtype=int)
    for r0, c0, nr, nc in merged_rectangles(mask):
        cover[r0:r0 + nr, c0:c0 + nc] += 1
    assert np.array_equal(cover, mask.astype(int))
