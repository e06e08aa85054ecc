"""The human's walks and the sight tests of ``waggle demo`` (``sim_bridge.mission.walks``), on small rooms.

Every room is built relative to an origin, and every test runs at several origins (negative ones included, not
aligned to the clearance cells): a map may have any origin, and the walks must not depend on it.
"""

from __future__ import annotations

import math

import pytest

from sim_bridge.mission import walks
from sim_bridge.static import Box3D, StaticWorld

ORIGINS = [(0.0, 0.0), (-12.37, -7.81), (3.3, -4.02)]
ROOM_X_M, ROOM_Y_M = 8.0, 5.0  # [m] the room's size
WALL_M = 0.2  # [m] wall thickness, inside the bounds


def room(origin, boxes=()) -> StaticWorld:
    """An 8 m x 5 m walled room whose lower-left corner is ``origin``; ``boxes`` are (cx, cy, sx, sy[, z0]) in
    room coordinates [m]."""
    ox, oy = origin
    walls = [(ROOM_X_M / 2, WALL_M / 2, ROOM_X_M, WALL_M), (ROOM_X_M / 2, ROOM_Y_M - WALL_M / 2, ROOM_X_M, WALL_M),
             (WALL_M / 2, ROOM_Y_M / 2, WALL_M, ROOM_Y_M), (ROOM_X_M - WALL_M / 2, ROOM_Y_M / 2, WALL_M, ROOM_Y_M)]
    made = [Box3D(ox + cx, oy + cy, sx, sy, name="wall") for cx, cy, sx, sy in walls]
    for cx, cy, sx, sy, *z0 in boxes:
        made.append(Box3D(ox + cx, oy + cy, sx, sy, z0=z0[0] if z0 else 0.0, name="crate"))
    return StaticWorld(made, ox, oy, ox + ROOM_X_M, oy + ROOM_Y_M)


def at(origin, x, y, *rest):
    """Room coordinates -> map coordinates."""
    return (origin[0] + x, origin[1] + y, *rest)


@pytest.fixture(params=ORIGINS, ids=lambda o: f"origin{o}")
def origin(request):
    return request.param


def test_the_clearance_field_is_the_distance_to_the_nearest_solid_box(origin):
    st = room(origin, [(4.0, 2.5, 1.0, 1.0)])
    field = walks.clearance_field(st)
    assert field.at(*at(origin, 2.5, 2.5)) == pytest.approx(1.0, abs=walks.CLEARANCE_CELL_M)  # crate's west face
    assert field.at(*at(origin, 4.0, 1.0)) == pytest.approx(0.8, abs=walks.CLEARANCE_CELL_M)  # the south wall
    assert field.at(*at(origin, 4.0, 2.5)) == 0.0  # inside the crate
    assert field.at(*at(origin, -0.3, 2.5)) == 0.0 and field.at(*at(origin, 4.0, ROOM_Y_M + 0.3)) == 0.0  # outside


def test_a_spot_in_or_beside_a_box_behind_a_wall_or_by_a_robot_is_not_free(origin):
    st = room(origin, [(4.0, 2.5, 1.0, 1.0)])
    field = walks.clearance_field(st)
    assert walks.is_free(*at(origin, 2.0, 2.5), st, field)
    assert not walks.is_free(*at(origin, 4.0, 2.5), st, field)  # in the crate
    assert not walks.is_free(*at(origin, 3.2, 2.5), st, field)  # 0.3 m from its face: she would touch it
    assert not walks.is_free(*at(origin, 2.0, 0.5), st, field)  # 0.3 m from the south wall
    assert not walks.is_free(*at(origin, 2.0, -0.8), st, field)  # behind the south wall, off the map
    robot = at(origin, 2.5, 2.5, 0.0)
    assert not walks.is_free(*at(origin, 2.0, 2.5), st, field, robots=[robot])  # 0.5 m from a robot
    assert walks.is_free(*at(origin, 1.5, 2.5), st, field, robots=[robot])  # 1.0 m from it


def test_a_floating_box_is_no_obstacle(origin):
    st = room(origin, [(4.0, 2.5, 1.0, 1.0, 1.2)])  # a shelf 1.2 m above the floor
    field = walks.clearance_field(st)
    assert walks.is_free(*at(origin, 4.0, 2.5), st, field)
    assert walks.clear_walk(at(origin, 2.0, 2.5), at(origin, 6.0, 2.5), st, field)


def test_a_walk_through_a_box_or_past_a_robot_is_not_clear(origin):
    st = room(origin, [(4.0, 2.5, 1.0, 1.0)])
    field = walks.clearance_field(st)
    assert not walks.clear_walk(at(origin, 2.0, 2.5), at(origin, 6.0, 2.5), st, field)  # through the crate
    assert walks.clear_walk(at(origin, 2.0, 4.0), at(origin, 6.0, 4.0), st, field)  # past it, 1 m off
    robot = at(origin, 4.0, 3.5, 0.0)
    assert not walks.clear_walk(at(origin, 2.0, 4.0), at(origin, 6.0, 4.0), st, field, robots=[robot])  # 0.5 m
    assert walks.clear_walk(at(origin, 2.0, 4.0), at(origin, 6.0, 4.0), st, field, robots=[at(origin, 4.0, 3.2)])


def test_a_robot_on_the_line_blocks_sight(origin):
    viewer, target = at(origin, 1.0, 1.0), at(origin, 5.0, 4.0)
    assert walks.in_sight(viewer, target, blocker=None)
    assert not walks.in_sight(viewer, target, blocker=at(origin, 3.0, 2.5, 1.0))  # on the line
    assert not walks.in_sight(viewer, target, blocker=at(origin, 3.2, 2.3))  # 0.28 m off it
    assert walks.in_sight(viewer, target, blocker=at(origin, 3.4, 2.0))  # 0.52 m off it
    assert walks.in_sight(viewer, target, blocker=at(origin, 7.0, 5.5))  # on the line, but past the target


def _assert_a_good_walk(walk, st, field, robot, other, human, distances, offsets_deg):
    """The walk ends in front of ``robot`` (at one of the distances and offsets), on a free spot it sees, and
    every leg of it can be walked."""
    assert walk is not None
    x, y = walk.route[-1]
    dist = math.hypot(x - robot[0], y - robot[1])
    offset = math.degrees(math.remainder(math.atan2(y - robot[1], x - robot[0]) - robot[2], 2 * math.pi))
    assert min(abs(dist - d) for d in distances) < 1e-9
    assert min(abs(offset - o) for o in offsets_deg) < 1e-6
    assert walks.is_free(x, y, st, field, robots=[robot, other])
    assert walks.in_sight(robot, (x, y), blocker=other)
    legs = [tuple(human[:2])] + list(walk.route)
    assert all(walks.clear_walk(legs[i], legs[i + 1], st, field, robots=[robot, other]) for i in range(len(legs) - 1))


def test_the_human_walks_to_a_spot_in_front_of_the_robot_and_faces_it(origin):
    st = room(origin, [(6.5, 1.0, 1.0, 1.0)])
    field = walks.clearance_field(st)
    robot, other, human = at(origin, 2.0, 2.5, 0.0), at(origin, 2.0, 1.0, math.pi / 2), at(origin, 6.5, 4.0)
    distances, offsets = (2.9, 3.2), (0, 15, -15)
    walk = walks.walk_in_front_of(robot, other, human, st, field, distances, offsets)
    _assert_a_good_walk(walk, st, field, robot, other, human, distances, offsets)
    x, y = walk.route[-1]
    assert walk.route == [walk.route[-1]]  # nothing in the way: straight there
    assert walk.heading_rad == pytest.approx(math.atan2(robot[1] - y, robot[0] - x))  # she faces the robot
    away = walks.walk_in_front_of(robot, other, human, st, field, distances, offsets, face_away=True)
    assert away.route == walk.route
    assert math.remainder(away.heading_rad - walk.heading_rad - math.pi, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


def test_from_behind_the_robot_she_walks_round_it(origin):
    st = room(origin)
    field = walks.clearance_field(st)
    robot, other, human = at(origin, 2.0, 2.5, 0.0), at(origin, 6.5, 4.0, 0.0), at(origin, 0.8, 2.5)
    distances, offsets = (3.0,), (0, 10, -10)
    assert not walks.clear_walk(human, at(origin, 5.0, 2.5), st, field, robots=[robot, other])  # through the robot
    walk = walks.walk_in_front_of(robot, other, human, st, field, distances, offsets)
    _assert_a_good_walk(walk, st, field, robot, other, human, distances, offsets)
    assert len(walk.route) == 2  # via a point beside the robot
    wx, wy = walk.route[0]
    assert math.hypot(wx - robot[0], wy - robot[1]) == pytest.approx(walks.DETOUR_RADIUS_M)


def test_behind_a_partition_she_plans_her_walk_through_the_doorway(origin):
    # a partition at x = 4 m from the south wall to y = 3 m: the doorway is 3.0-4.8 m
    st = room(origin, [(4.0, 1.5, 0.2, 3.0)])
    field = walks.clearance_field(st)
    robot, other, human = at(origin, 1.5, 1.0, math.pi / 2), at(origin, 6.5, 4.0, 0.0), at(origin, 6.5, 1.0)
    distances, offsets = (2.9,), (0, 10, -10)
    walk = walks.walk_in_front_of(robot, other, human, st, field, distances, offsets)
    _assert_a_good_walk(walk, st, field, robot, other, human, distances, offsets)
    # no straight walk or detour gets there: the walk turns through the doorway, above the partition's end
    assert len(walk.route) >= 2
    corners = walk.route[:-1]
    assert any(abs(x - (origin[0] + 4.0)) < 0.8 and y > origin[1] + 3.0 for x, y in corners)


def test_a_planned_walk_is_short_and_none_where_she_is_walled_in(origin):
    st = room(origin, [(4.0, 1.5, 0.2, 3.0)])
    field = walks.clearance_field(st)
    start, end = at(origin, 6.5, 1.0), at(origin, 1.5, 1.0)
    route, length = walks.RouteField(start, st, field).route_to(end)
    legs = [start] + route
    assert route[-1] == end and all(walks.clear_walk(legs[i], legs[i + 1], st, field) for i in range(len(route)))
    assert length == pytest.approx(sum(math.dist(legs[i], legs[i + 1]) for i in range(len(route))))
    # round the partition's end (3 m up and back down, 0.5 m clear of it): no more than the shortest such walk
    # and a few corners, not a staircase of cells
    shortest = 2 * math.hypot(2.5, 2.0 + walks.ROUTE_WALL_CLEARANCE_M)
    assert shortest - 0.05 < length < shortest + 0.5 and len(route) <= 4
    # a box round her: no walk out
    boxed = room(origin, [(6.5, 0.5, 2.0, 0.2), (6.5, 1.9, 2.0, 0.2), (5.6, 1.2, 0.2, 1.6), (7.4, 1.2, 0.2, 1.6)])
    assert walks.RouteField(start, boxed, walks.clearance_field(boxed)).route_to(end) is None


def test_the_other_robot_in_front_pushes_her_off_the_camera_axis(origin):
    st = room(origin)
    field = walks.clearance_field(st)
    robot, other, human = at(origin, 2.0, 2.5, 0.0), at(origin, 5.0, 2.5, math.pi), at(origin, 4.0, 4.3)
    distances, offsets = (2.9, 3.2), (0, 15, -15, 26, -26)  # up to 15 deg off, she would stand by the other
    walk = walks.walk_in_front_of(robot, other, human, st, field, distances, offsets)
    _assert_a_good_walk(walk, st, field, robot, other, human, distances, offsets)
    x, y = walk.route[-1]
    assert abs(y - robot[1]) > 0.5  # not straight ahead, where the other robot stands


def test_no_walk_when_no_spot_in_front_can_be_reached(origin):
    # the robot faces a wall 1.5 m ahead: every spot 2.9 m in front of it is behind the wall
    st = room(origin)
    field = walks.clearance_field(st)
    robot, other, human = at(origin, 6.3, 2.5, 0.0), at(origin, 2.0, 1.0, 0.0), at(origin, 2.0, 4.0)
    assert walks.walk_in_front_of(robot, other, human, st, field, (2.9, 3.2), (0, 15, -15)) is None


def test_to_be_followed_she_walks_on_as_far_as_the_room_lets_her(origin):
    field_of = walks.clearance_field
    open_room = room(origin)
    fallback = at(origin, 1.0, 1.0)
    human = at(origin, 1.5, 2.5, 0.0)
    x, y = walks.follow_human_target(human, open_room, field_of(open_room), [], fallback)
    assert (x, y) == pytest.approx(at(origin, 4.5, 2.5))  # the full 3 m ahead
    crate_ahead = room(origin, [(4.6, 2.5, 0.4, 2.0)])  # its face 2.9 m ahead of her: 3.0 and 2.5 m reach it
    x, y = walks.follow_human_target(human, crate_ahead, field_of(crate_ahead), [], fallback)
    assert (x, y) == pytest.approx(at(origin, 3.5, 2.5))
    robot_ahead = [at(origin, 3.5, 2.5, 0.0)]  # a robot 2 m ahead: no walk straight ahead is clear...
    x, y = walks.follow_human_target(human, open_room, field_of(open_room), robot_ahead, fallback)
    turned = math.degrees(math.atan2(y - human[1], x - human[0]))
    assert abs(turned) == pytest.approx(30.0, abs=1e-6)  # ...so she walks on 30 deg to one side
    hemmed_in = [at(origin, 1.5 + 1.2 * math.cos(math.radians(a)), 2.5 + 1.2 * math.sin(math.radians(a)), 0.0)
                 for a in range(-90, 91, 30)]  # robots all round her front: nowhere to walk on
    assert walks.follow_human_target(human, open_room, field_of(open_room), hemmed_in, fallback) == fallback
    # the package robot 3 m behind her keeps 4.5 m: 2 m straight on to the crate would barely move it, so she
    # takes the first way whose walk ends 5.5 m from it
    follower = at(origin, -1.5, 2.5, 0.0)
    x, y = walks.follow_human_target(human, crate_ahead, field_of(crate_ahead), [], fallback, follower=follower,
                                     far_m=5.5)
    assert math.hypot(x - follower[0], y - follower[1]) >= 5.5
    assert (x, y) != pytest.approx(at(origin, 3.5, 2.5))
    # out of reach everywhere: the walk that ends farthest from it
    x2, y2 = walks.follow_human_target(human, crate_ahead, field_of(crate_ahead), [], fallback, follower=follower,
                                       far_m=50.0)
    assert math.hypot(x2 - follower[0], y2 - follower[1]) >= math.hypot(x - follower[0], y - follower[1]) - 1e-9


def test_the_pointing_arm_offset_is_measured_on_the_person():
    from sim_bridge.mission.scenario import DEFAULT_SCENARIO
    from sim_bridge.world import World

    right = walks.pointing_arm_offset(World.from_scenario(str(DEFAULT_SCENARIO)), "alice", "point_right")
    left = walks.pointing_arm_offset(World.from_scenario(str(DEFAULT_SCENARIO)), "alice", "point_left")
    assert -math.pi / 2 < right < -math.radians(20)  # to her right, ahead of her shoulder line
    assert left == pytest.approx(-right, abs=math.radians(1))  # the left arm mirrors the right
    # wrapped into [-pi, pi]: an arm pointing just behind her, whichever way she faces
    assert walks.arm_offset_rad((0.0, 0.0), (-1.0, -0.01), 0.0) == pytest.approx(-math.pi + 0.01, abs=1e-4)
    assert abs(walks.arm_offset_rad((0.0, 0.0), (1.0, 0.0), 3 * math.pi)) == pytest.approx(math.pi, abs=1e-9)
    assert walks.arm_offset_rad((0.0, 0.0), (0.0, 1.0), 4 * math.pi) == pytest.approx(math.pi / 2, abs=1e-9)


def test_the_walks_do_not_depend_on_the_map_origin():
    """The same room and poses at another origin give the same walk, moved with it."""
    base, shifted = ORIGINS[0], ORIGINS[1]
    dx, dy = shifted[0] - base[0], shifted[1] - base[1]
    found = []
    for o in (base, shifted):
        st = room(o, [(6.5, 1.0, 1.0, 1.0)])
        found.append(walks.walk_in_front_of(at(o, 2.0, 2.5, 0.0), at(o, 2.0, 1.0, 0.0), at(o, 0.8, 2.5), st,
                                            walks.clearance_field(st), (2.9, 3.2), (0, 15, -15, 26, -26)))
    assert found[0] is not None and len(found[0].route) == len(found[1].route)
    for (x0, y0), (x1, y1) in zip(found[0].route, found[1].route, strict=True):
        assert (x1 - x0, y1 - y0) == pytest.approx((dx, dy), abs=1e-9)
    assert found[1].heading_rad == pytest.approx(found[0].heading_rad, abs=1e-9)


def test_she_gives_the_stop_where_the_package_robots_camera_has_her_face():
    from sim_bridge.mission.human_walks import FACE_MARGIN_M, nearest_read_m, stop_distances
    from sim_bridge.mission.scenario import load_mission

    near = {h: nearest_read_m("package", h) for h in (1.5, 1.75, 1.9)}
    assert near[1.5] < near[1.75] < near[1.9] < 4.5  # taller: farther, and all read at its follow distance
    for h, d in near.items():
        ds = stop_distances(h)
        assert ds[0] == 4.5 and min(ds) >= d + FACE_MARGIN_M - 1e-6
    assert 3.8 in stop_distances(1.75) and 3.8 not in stop_distances(1.9)
    # her height is the scenario's, not a mission field
    m = load_mission({"humans": [{"name": "alice", "height_m": 1.9}, {"name": "bob", "height_m": 1.5}]}, {})
    assert m.human_height_m == 1.9
    with pytest.raises(ValueError, match="mission.human_height_m"):
        load_mission({"mission": {"human_height_m": 1.6}}, {})
