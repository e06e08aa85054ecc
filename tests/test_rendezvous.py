"""The messenger's rendezvous: gesture spots, line of sight, and driving round a wall to the package robot.

The drive is simulated kinematically here (a unicycle following the commands, sightings computed from the
true places with the messenger's 62 deg camera and a wall that blocks the view), so the test runs the very
``Rendezvous.step`` the dance service calls.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from services.dance.rendezvous import (
    MESSENGER_LIMITS,
    Rendezvous,
    RendezvousParams,
    gesture_spots,
    line_is_clear,
    sighting_on_map,
)
from services.plan.costmap import CostmapParams, build_costmap
from services.plan.dwa import DWAState
from shared.bodies import BODIES
from shared.maps import OccupancyMap

RES = 0.05  # [m/cell]


def hall(wall: bool) -> OccupancyMap:
    """A 10 x 6 m hall; with ``wall``, a wall across x = 5 m from y = 0 to 4 m (a gap above it)."""
    grid = np.zeros((120, 200), dtype=np.int8)
    grid[0, :] = grid[-1, :] = 100
    grid[:, 0] = grid[:, -1] = 100
    if wall:
        grid[:80, 99:101] = 100
    return OccupancyMap(grid, resolution=RES)


def costmap(occ: OccupancyMap):
    return build_costmap(occ, CostmapParams(robot_radius_m=MESSENGER_LIMITS.radius_m))


def test_sighting_on_map_composes_pose_and_sighting():
    x, y = sighting_on_map((1.0, 1.0, math.pi / 2), bearing_rad=-math.pi / 2, range_m=2.0)
    assert (round(x, 6), round(y, 6)) == (3.0, 1.0)


def test_line_of_sight_is_cut_by_a_wall():
    cm = costmap(hall(wall=True))
    assert not line_is_clear(cm, (2.0, 2.0), (8.0, 2.0), 0.12)
    assert line_is_clear(cm, (2.0, 5.0), (8.0, 5.0), 0.12)


def test_first_spot_is_on_the_line_towards_the_messenger_when_free():
    cm = costmap(hall(wall=False))
    spot = next(gesture_spots(cm, (7.0, 3.0), (1.0, 3.0), RendezvousParams()))
    assert spot == pytest.approx((4.5, 3.0), abs=1e-6)


def test_blocked_line_gives_the_nearest_spot_with_a_view():
    cm = costmap(hall(wall=True))
    p = RendezvousParams()
    spots = list(gesture_spots(cm, (7.0, 2.0), (2.0, 2.0), p))
    assert spots, "some spot round the package robot has a view"
    first = spots[0]
    assert math.dist(first, (7.0, 2.0)) == pytest.approx(p.standoff_m, abs=1e-6)
    assert line_is_clear(cm, first, (7.0, 2.0), p.sight_clear_m, skip_end_m=p.package_radius_m)
    assert first[0] > 5.0, "the spot the wall hides (x < 5) is skipped"
    # every spot it offers keeps the room to draw
    assert min(float(cm.clearance_at(*s)) for s in spots) >= p.gesture_room_m


def _sighting(m, package, occ_cm, hfov_deg=62.2):
    """Bearing and range of the package robot from the messenger's true pose, if its camera can see it."""
    dx, dy = package[0] - m[0], package[1] - m[1]
    bearing = math.remainder(math.atan2(dy, dx) - m[2], 2 * math.pi)
    if abs(bearing) > math.radians(hfov_deg / 2) or not line_is_clear(occ_cm, m[:2], package, 0.03, 0.2):
        return None, None
    return bearing, math.hypot(dx, dy)


def drive(r: Rendezvous, start, package, occ, seconds=240.0, dt=0.1):
    """Run the rendezvous on a unicycle; return the final pose and the statuses seen."""
    sight = costmap(occ)
    x, y, yaw = start
    v = w = 0.0
    statuses = []
    for i in range(int(seconds / dt)):
        now = i * dt
        bearing, rng = _sighting((x, y, yaw), package, sight)
        out = r.step((x, y, yaw, v, w), bearing, rng, now)
        statuses.append(out.status)
        if out.done:
            return (x, y, yaw), statuses
        v = max(-0.22, min(0.22, out.cmd.linear))
        w = max(-2.0, min(2.0, out.cmd.angular))
        x, y, yaw = x + v * math.cos(yaw) * dt, y + v * math.sin(yaw) * dt, yaw + w * dt
        assert float(sight.clearance_at(x, y)) > 0.05, f"drove into a wall at ({x:.2f}, {y:.2f}): {out.status}"
    raise AssertionError(f"no rendezvous in {seconds} s; last status {statuses[-1]!r}")


def test_it_searches_then_drives_round_the_wall_and_faces_the_package_robot():
    occ = hall(wall=True)
    package = (7.0, 2.0)
    r = Rendezvous.on_map(occ)
    # it starts behind the wall, facing away: it must search (turn, then move) before it sees it
    (x, y, yaw), statuses = drive(r, (2.5, 2.0, math.pi), package, occ)
    assert any(s.startswith("searching for the package robot: turning") for s in statuses)
    assert any(s.startswith("searching for the package robot: moving") for s in statuses)
    d = math.dist((x, y), package)
    # where it first sees the package robot within the approach's accepted band, it only turns to face it (the
    # route's shape decides where in the band: 2.31 m on the compiled planner's shortened route, 2.35 m on the grid's)
    ap = r.approach_params
    assert ap.accept_min_m <= d <= ap.accept_max_m
    facing = math.remainder(math.atan2(package[1] - y, package[0] - x) - yaw, 2 * math.pi)
    assert abs(facing) < math.radians(3.0)
    assert x > 5.0, "it gestures from the side where the package robot can see it"


def test_a_far_package_robot_is_driven_to_on_the_map_then_aligned_with():
    occ = hall(wall=False)
    r = Rendezvous.on_map(occ)
    (x, y, _), statuses = drive(r, (1.0, 3.0, 0.3), (8.5, 3.5), occ)
    # it believes a place after three agreeing sightings (0.2 s at this 10 Hz loop), then drives there
    assert all(st.startswith("searching") for st in statuses[:2])
    assert statuses[2].startswith("driving to the gesture spot")
    assert statuses[-1].startswith("in front of the package robot")
    assert math.dist((x, y), (8.5, 3.5)) == pytest.approx(2.5, abs=0.15)


def test_a_package_robot_near_and_in_view_needs_no_detour():
    occ = hall(wall=False)
    r = Rendezvous.on_map(occ)
    (x, y, _), statuses = drive(r, (4.0, 3.0, 0.0), (7.0, 3.0), occ, seconds=60.0)
    assert not any(s.startswith(("searching for the package robot: moving", "driving")) for s in statuses)
    assert sum(s.startswith("searching") for s in statuses) <= 2  # until three sightings agree
    assert math.dist((x, y), (7.0, 3.0)) == pytest.approx(2.5, abs=0.15)


def test_a_person_standing_in_front_of_the_package_robot_moves_the_spot_aside():
    cm = costmap(hall(wall=False))
    p = RendezvousParams()
    package, messenger, her = (3.0, 3.0), (8.0, 3.0), (5.5, 3.0)  # she stands on the line, 2.5 m out
    free = next(gesture_spots(cm, package, messenger, p))
    assert free == pytest.approx((5.5, 3.0), abs=1e-6)  # without her: the spot she stands on
    spot = next(gesture_spots(cm, package, messenger, p, people=[her]))
    assert math.dist(spot, her) >= p.person_clear_m
    bearing = math.degrees(math.atan2(spot[1] - package[1], spot[0] - package[0]))
    assert 10.0 <= abs(bearing) <= 40.0  # just beside her: still in view of a package robot that faces her


def test_one_false_sighting_does_not_move_where_it_believes_the_package_robot_is():
    r = Rendezvous.on_map(hall(wall=False))
    pose = (2.0, 3.0, 0.0, 0.0, 0.0)
    for i in range(5):  # five sightings of the package robot 4 m ahead
        r.step(pose, 0.0, 4.0, 0.1 * i)
    assert r.package_xy == pytest.approx((6.0, 3.0), abs=1e-6)
    r.step(pose, math.radians(-40.0), 3.0, 0.5)  # something else, boxed as a package robot, once
    assert r.package_xy == pytest.approx((6.0, 3.0), abs=1e-6)
    fresh = Rendezvous.on_map(hall(wall=False))
    fresh.step(pose, math.radians(-40.0), 3.0, 0.0)
    assert fresh.package_xy is None  # a single sighting is not believed


def test_after_a_square_the_spot_is_beside_the_person_the_package_robot_follows():
    occ = hall(wall=False)
    package, messenger, her = (3.0, 3.0), (3.0, 5.5), (6.0, 3.0)  # it follows her: it faces +x, she is 3 m ahead
    for follows, near_line in ((False, math.pi / 2), (True, 0.0)):
        r = Rendezvous.on_map(occ)
        r.follows_person = follows
        for i in range(3):
            r.step((*messenger, -math.pi / 2, 0.0, 0.0), 0.0, 2.5, 0.1 * i, people=[her])
        spot = next(r._spots(DWAState(*messenger, -math.pi / 2)))
        bearing = math.atan2(spot[1] - package[1], spot[0] - package[0])
        assert abs(math.remainder(bearing - near_line, 2 * math.pi)) <= math.radians(35.0), (follows, spot)


def test_the_person_it_follows_is_drawn_towards_long_after_she_was_last_in_view():
    """She gave the messenger its command and waits; the messenger, turned to the package robot, no longer sees
    her. Its spot still lies on her side 30 s on (beyond person_memory_s), not behind the package robot."""
    occ = hall(wall=False)
    package, messenger, her = (3.0, 3.0), (1.0, 3.5), (6.0, 3.0)  # it follows her, facing +x; the messenger behind
    r = Rendezvous.on_map(occ)
    r.follows_person = True
    r.step((*messenger, 0.0, 0.0, 0.0), None, None, 0.0, people=[her])  # her command, the package robot not in view
    later = 30.0
    assert later > r.params.person_memory_s and later < r.params.followed_memory_s
    for i in range(3):  # the package robot in view; she is not
        r.step((*messenger, 0.0, 0.0, 0.0), math.radians(-14.0), 2.06, later + 0.1 * i)
    assert r.people() == []  # as an obstacle she is forgotten...
    spot = next(r._spots(DWAState(*messenger, 0.0)))
    bearing = math.atan2(spot[1] - package[1], spot[0] - package[0])
    assert abs(bearing) <= math.radians(35.0), spot  # ...as the one it follows she is not: the spot faces her side


def test_it_first_looks_where_it_sent_the_package_robot():
    occ = hall(wall=True)
    package = (7.0, 2.0)  # behind the wall from where it starts, facing away: it could only find it by searching
    sent = Rendezvous.on_map(occ)
    sent.expected_xy = (7.2, 2.3)  # the triangle's target: the package robot stopped near it
    (x, y, _), statuses = drive(sent, (2.5, 2.0, math.pi), package, occ)
    assert statuses[0].startswith("driving to the gesture spot") and "where it sent the package robot" in statuses[0]
    assert not any(s.startswith("searching") for s in statuses)  # straight there, no turn and look round
    assert math.dist((x, y), package) == pytest.approx(RendezvousParams().standoff_m, abs=0.15)
    searching = Rendezvous.on_map(occ)
    _, without = drive(searching, (2.5, 2.0, math.pi), package, occ)
    assert len(statuses) < len(without)  # sooner than by searching


def test_a_sighting_that_comes_to_nothing_sends_it_back_to_where_it_sent_the_package_robot():
    """Development seed depot 519: on its way to where it had sent the package robot, the messenger believed a
    false box elsewhere, found nothing there and searched the far side of the depot for 180 s. Now it first goes
    back to look where it sent it."""
    occ = hall(wall=False)
    sight = costmap(occ)
    package = (8.0, 3.0)  # it stands where it was sent
    r = Rendezvous.on_map(occ)
    r.expected_xy = package
    x, y, yaw = 2.0, 3.0, math.pi / 2  # facing away from it, across the hall
    v = w = 0.0
    statuses = []
    for i in range(int(120.0 / 0.1)):
        now = 0.1 * i
        # for half a second a false box 2 m ahead and a little left: believed (three agreeing sightings)
        bearing, rng = (0.3, 2.0) if now < 0.5 else _sighting((x, y, yaw), package, sight)
        out = r.step((x, y, yaw, v, w), bearing, rng, now)
        statuses.append(out.status)
        if out.done:
            break
        v, w = max(-0.22, min(0.22, out.cmd.linear)), max(-2.0, min(2.0, out.cmd.angular))
        x, y, yaw = x + v * math.cos(yaw) * 0.1, y + v * math.sin(yaw) * 0.1, yaw + w * 0.1
    back = next(i for i, st in enumerate(statuses) if "looking where it sent it (8.00, 3.00)" in st)
    assert "not where it was seen" in statuses[back]
    assert not any(st.startswith("searching") for st in statuses[back:])  # straight back there, no search
    assert statuses[-1].startswith("in front of the package robot")
    assert math.dist((x, y), package) == pytest.approx(RendezvousParams().standoff_m, abs=0.15)


def test_a_box_where_a_person_stood_lately_is_that_person():
    """The human who gave the messenger its command, boxed as a package robot (development seed 454): her box ranges
    short by their heights' ratio; the lidar ranges her body too. Not believed while it remembers her there."""
    occ = hall(wall=False)
    pose = (2.0, 3.0, 0.0, 0.0, 0.0)
    her = (4.68, 3.0)  # 2.68 m ahead; boxed as a package robot she reads 2.3 m
    for remembered, believed in ((True, False), (False, True)):
        r = Rendezvous.on_map(occ)
        if remembered:
            r.saw_person(*her, 0.0)
        for i in range(5):
            r.step(pose, 0.0, 2.3, 0.1 * (i + 1), lidar_ranged=True)
        assert (r.package_xy is not None) == believed, (remembered, r.package_xy)
    later = Rendezvous.on_map(occ)  # forgotten after person_memory_s: she may have walked off, it may stand there
    later.saw_person(*her, 0.0)
    for i in range(5):
        later.step(pose, 0.0, 2.3, later.params.person_memory_s + 1.0 + 0.1 * i, lidar_ranged=True)
    assert later.package_xy == pytest.approx((4.3, 3.0), abs=1e-6)


def test_where_it_sent_it_is_not_believed_once_it_is_not_there():
    occ = hall(wall=False)
    r = Rendezvous.on_map(occ)
    # it was sent there, but a person stopped it on the way: it stands behind the messenger, out of its view
    r.expected_xy = (8.0, 3.0)
    _, statuses = drive(r, (2.0, 4.0, 0.0), (1.2, 1.5), occ)
    assert any("not where it was sent (8.00, 3.00)" in s for s in statuses)
    assert statuses[-1].startswith("in front of the package robot")


def test_while_aligning_a_box_far_from_the_package_robot_is_not_aligned_on():
    r = Rendezvous.on_map(hall(wall=False))
    pose = (2.0, 3.0, 0.0, 0.0, 0.0)
    for i in range(5):  # the package robot 2.5 m ahead, in view: it aligns
        r.step(pose, 0.0, 2.5, 0.1 * i)
    assert r.mode == "aligning"
    out = r.step(pose, math.radians(-25.0), 2.6, 0.6)  # a box 1.1 m off where it is: something else
    assert "not seen" in out.status and out.cmd.angular == 0.0
    out = r.step(pose, math.radians(-25.0), 2.6, 0.7)
    assert "not seen" in out.status
    out = r.step(pose, 0.02, 2.5, 0.8)
    assert "+1.1 deg" in out.status  # the package robot itself is aligned on


def test_a_box_on_a_thin_wall_is_the_wall_not_the_package_robot():
    # a wall one cell (5 cm) thick across x = 5.0-5.05 m: a box drawn on it is ranged by the lidar at its face
    grid = np.zeros((120, 200), dtype=np.int8)
    grid[0, :] = grid[-1, :] = grid[:, 0] = grid[:, -1] = 100
    grid[:100, 100] = 100
    face = BODIES["package_robot"].near_surface_m
    pose = (2.0, 2.0, 0.0, 0.0, 0.0)
    on_wall = Rendezvous.on_map(OccupancyMap(grid, resolution=RES))
    for i in range(5):  # the beams hit the wall's face 3.0 m ahead; its centre would be 0.18 m past it
        on_wall.step(pose, 0.0, 3.0 + face, 0.1 * i)
    assert on_wall.package_xy is None
    in_front = Rendezvous.on_map(OccupancyMap(grid, resolution=RES))
    for i in range(5):  # the package robot itself, its face 0.4 m before the wall
        in_front.step(pose, 0.0, 2.6 + face, 0.1 * i)
    assert in_front.package_xy == pytest.approx((4.6 + face, 2.0), abs=1e-6)


def test_a_box_ranged_into_the_furniture_behind_it_is_taken_back_to_where_it_can_stand():
    # a rack from x = 5.2 m (y 1-3 m): the box puts the package robot's centre 5 cm inside it, its face free
    grid = np.zeros((120, 200), dtype=np.int8)
    grid[0, :] = grid[-1, :] = grid[:, 0] = grid[:, -1] = 100
    grid[20:60, 104:140] = 100
    pose = (2.0, 2.0, 0.0, 0.0, 0.0)
    params = RendezvousParams()
    pulled = Rendezvous.on_map(OccupancyMap(grid, resolution=RES), params)
    for i in range(5):
        pulled.step(pose, 0.0, 3.25, 0.1 * i)
    assert pulled.package_xy is not None
    x, y = pulled.package_xy  # its centre as near the rack as it can stand, on the bearing
    assert 5.2 - params.stand_clear_m - 0.06 <= x <= 5.2 - params.stand_clear_m + 1e-6 and y == pytest.approx(2.0)
    assert pulled.free_range(pose[:3], 0.0, 3.25) == pytest.approx(x - 2.0)
    as_ranged = Rendezvous.on_map(OccupancyMap(grid, resolution=RES), dataclasses.replace(params, pull_back_m=0.0))
    for i in range(5):
        as_ranged.step(pose, 0.0, 3.25, 0.1 * i)
    assert as_ranged.package_xy is None  # taken as ranged, it would stand inside the rack: not believed


def test_a_box_behind_a_wall_is_not_seen_in_any_mode():
    # a hall with a wall across x = 5 m (y 0-4 m): a box ranged beyond it is the wall itself, read as a robot
    r = Rendezvous.on_map(hall(wall=True))
    pose = (2.0, 2.0, 0.0, 0.0, 0.0)
    statuses = [r.step(pose, 0.0, 4.5, 0.1 * i).status for i in range(40)]  # "at" (6.5, 2.0): behind the wall
    assert r.package_xy is None and r.mode == "turning"  # never believed: it searches
    assert not any("aligning" in s for s in statuses)


def test_a_place_it_cannot_align_on_without_a_lidar_body_is_doubted_then_searched_elsewhere():
    """A box that comes back at one place, never ranged by the lidar (the detector's false package robot on a
    depot's wall, development seed 413): after ``align_timeout_s`` of aligning it is doubted and the messenger
    searches; a box there is believed again only when the lidar ranges a body."""
    p = RendezvousParams()
    r = Rendezvous.on_map(hall(wall=False), p)
    pose = (2.0, 3.0, 0.0, 0.0, 0.0)
    t = 0.0
    for _ in range(5):  # 2.5 m ahead, in view: it aligns
        r.step(pose, 0.0, 2.5, t)
        t += 0.1
    assert r.mode == "aligning"
    # it never settles: the box's bearing flickers by 5 deg (a wall's stripes, not a robot)
    statuses = []
    while t < p.align_timeout_s + 1.0:
        statuses.append(r.step(pose, math.radians(5.0 if int(t * 10) % 2 else -5.0), 2.5, t).status)
        t += 0.1
    assert any("the lidar found no body: searching elsewhere" in s for s in statuses)
    assert r.package_xy is None and r.doubted((4.5, 3.0), t)
    for _ in range(20):  # the same box again: not believed, it keeps searching
        out = r.step(pose, 0.0, 2.5, t)
        t += 0.1
    assert r.package_xy is None and "searching" in out.status
    for _ in range(5):  # ranged by the lidar: a body stands there after all
        r.step(pose, 0.0, 2.5, t, lidar_ranged=True)
        t += 0.1
    assert r.package_xy == pytest.approx((4.5, 3.0), abs=1e-6)
    assert not r.doubted((4.5, 3.0), t + p.doubt_s)  # and the doubt lapses


def test_a_box_that_comes_and_goes_is_doubted_once_its_aligning_time_adds_up():
    """A false box seen a second at a time (development seed depot 485: two boxes taken in turn) hands it from
    aligning to facing and back, every stretch shorter than ``align_timeout_s``; the time spent adds up, and the
    place is doubted as one aligned on for the whole timeout would be."""
    p = RendezvousParams()
    r = Rendezvous.on_map(hall(wall=False), p)
    pose = (2.0, 3.0, 0.0, 0.0, 0.0)
    t, statuses, stretch, longest = 0.0, [], 0.0, 0.0
    while t < 6 * p.align_timeout_s and not r.doubted((4.5, 3.0), t):
        seen = int(t) % 6 == 0  # in view one second in six
        out = r.step(pose, 0.0 if seen else None, 2.5 if seen else None, t)
        statuses.append(out.status)
        stretch = stretch + 0.1 if r.mode == "aligning" else 0.0
        longest = max(longest, stretch)
        t += 0.1
    assert longest < p.align_timeout_s  # no single stretch of aligning lasted the timeout
    assert r.doubted((4.5, 3.0), t), statuses[-3:]
    assert any("the lidar found no body: searching elsewhere" in s for s in statuses)


def test_a_place_where_the_lidar_ranged_a_body_is_not_doubted_when_alignment_times_out():
    p = RendezvousParams()
    r = Rendezvous.on_map(hall(wall=False), p)
    pose = (2.0, 3.0, 0.0, 0.0, 0.0)
    t = 0.0
    while t < p.align_timeout_s + 1.0:  # a real robot, ranged by the lidar, that it cannot settle on
        r.step(pose, math.radians(5.0 if int(t * 10) % 2 else -5.0), 2.5, t, lidar_ranged=True)
        t += 0.1
    assert not r.doubted((4.5, 3.0), t) and r.package_xy is not None


def test_a_place_it_failed_to_align_on_twice_is_not_believed_even_with_a_lidar_body():
    """An unmapped shelf or a wall's corner boxed as the package robot, where the lidar does range a body and the
    approach never settles (development seeds depot 461, 474): after ``doubt_failures`` timed-out aligns there it
    searches elsewhere, and a box there is not believed, lidar or not, until ``doubt_s`` has passed."""
    p = RendezvousParams()
    r = Rendezvous.on_map(hall(wall=False), p)
    pose = (2.0, 3.0, 0.0, 0.0, 0.0)
    t, statuses = 0.0, []
    while t < 3 * (p.align_timeout_s + 1.0) and not any("times: not the package robot" in s for s in statuses):
        statuses.append(r.step(pose, math.radians(5.0 if int(t * 10) % 2 else -5.0), 2.5, t, lidar_ranged=True).status)
        t += 0.1
    assert sum("could not align" in s for s in statuses) == p.doubt_failures
    assert r.package_xy is None and r.failed_here((4.5, 3.0), t) == p.doubt_failures
    for _ in range(20):  # the same box, ranged by the lidar: still not believed
        out = r.step(pose, 0.0, 2.5, t, lidar_ranged=True)
        t += 0.1
    assert r.package_xy is None and "searching" in out.status
    assert r.failed_here((4.5, 3.0), t + p.doubt_s) == 0  # the doubt lapses


def test_the_people_it_saw_are_remembered_latest_first_and_forgotten_after_the_memory():
    r = Rendezvous.on_map(hall(wall=False))
    r.saw_person(1.0, 1.0, 0.0)  # the human whose command it carries out
    r.saw_person(3.0, 2.0, 5.0)
    assert r.remembered_people() == [(3.0, 2.0), (1.0, 1.0)]
    pose = (2.0, 2.5, 0.0, 0.0, 0.0)
    r.step(pose, None, None, r.params.followed_memory_s + 1.0)
    assert r.remembered_people() == [(3.0, 2.0)]


def test_a_box_ranged_far_beyond_a_person_on_its_line_of_sight_is_not_believed():
    """A person 1.4 m off boxed as a package robot ranges metres beyond her (development seed depot 471): a box
    whose sighting lies behind a person it saw on the same line of sight is hers, or hidden by her."""
    r = Rendezvous.on_map(hall(wall=False))
    pose = (2.0, 3.0, 0.0, 0.0, 0.0)
    r.saw_person(3.4, 3.0, 0.0)
    for i in range(10):  # "at" (6.8, 3.0), straight behind her
        r.step(pose, 0.0, 4.8, 0.1 * i)
    assert r.package_xy is None
    assert r.behind_person((2.0, 3.0), (6.8, 3.0)) and not r.behind_person((2.0, 3.0), (6.8, 4.5))
    for i in range(10):  # the same range off her line of sight: believed
        r.step(pose, math.atan2(1.5, 4.8), math.hypot(4.8, 1.5), 1.0 + 0.1 * i)
    assert r.package_xy == pytest.approx((6.8, 4.5), abs=1e-6)


@pytest.mark.parametrize("with_scan", [False, True])
def test_driving_it_keeps_clear_of_what_only_its_lidar_sees(with_scan):
    """A low cart, on no map and in no detection, stands on the straight line to the gesture spot: only the lidar
    shows it. With its scan's returns it drives round it; without them it would run into it."""
    occ = hall(wall=False)
    package, cart, cart_r = (8.0, 3.0), (3.6, 3.0), 0.2
    sight = costmap(occ)
    r = Rendezvous.on_map(occ)
    x, y, yaw, v, w, dt = 1.2, 3.0, 0.0, 0.0, 0.0, 0.1
    nearest = math.inf
    for i in range(int(60.0 / dt)):
        bearing, rng = _sighting((x, y, yaw), package, sight)
        points = None
        if with_scan:  # the cart's near face, as the beams within 2.5 m would end on it
            a = np.linspace(0.0, 2 * math.pi, 24, endpoint=False)
            face = np.column_stack([cart[0] + cart_r * np.cos(a), cart[1] + cart_r * np.sin(a)])
            points = face[np.hypot(face[:, 0] - x, face[:, 1] - y) <= 2.5]
        out = r.step((x, y, yaw, v, w), bearing, rng, i * dt, obstacles=points)
        if out.done or r.mode == "aligning":
            break
        v = max(-0.22, min(0.22, out.cmd.linear))
        w = max(-2.0, min(2.0, out.cmd.angular))
        x, y, yaw = x + v * math.cos(yaw) * dt, y + v * math.sin(yaw) * dt, yaw + w * dt
        nearest = min(nearest, math.dist((x, y), cart))
    touching = MESSENGER_LIMITS.radius_m + cart_r
    if with_scan:
        assert nearest > touching, f"came within {nearest:.2f} m of the cart's centre"
        assert x > cart[0], "it got past the cart"
    else:
        assert nearest < touching  # the test's cart stands in the way
