"""waggle localize: scan-to-map matching (pure) and the service that corrects the odometry frame on the map.

The scans here come from the simulator's own raycast (:mod:`sim_bridge.scan`) on the testbed, with odometry
drawn off the truth by a known error, so the test measures how much of that error the match removes.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from services.localize.matcher import MatchParams, distance_field, match_scan, scan_points, simulated_points
from services.localize.service import LocalizeService
from shared import keys
from shared.localization import OdomOnMap, odom_frame_from
from shared.maps import load_any_map
from shared.messages import Odometry, Pose2D, encode
from shared.service import InProcessBus, Service


@pytest.fixture(scope="module")
def field():
    return distance_field(load_any_map("testbed"))


@pytest.mark.parametrize("error", [(0.12, -0.08, 2.5), (-0.15, 0.1, -3.0), (0.0, 0.0, 0.0)])
def test_a_scan_pulls_a_drifted_prior_back_to_the_truth(field, error):
    true = (2.0, 1.5, 0.4)  # walls within reach in every direction
    pts = simulated_points(field, true)
    prior = (true[0] + error[0], true[1] + error[1], true[2] + math.radians(error[2]))
    m = match_scan(field, pts, prior)
    assert m.ok
    assert math.dist(m.pose[:2], true[:2]) < 0.03
    assert abs(math.degrees(math.remainder(m.pose[2] - true[2], 2 * math.pi))) < 0.6  # a few fine steps


def test_along_a_bare_corridor_the_prior_wins_where_the_scan_cannot_tell():
    from shared.maps import OccupancyMap

    grid = np.zeros((40, 400), dtype=np.int8)  # 20 m long, 2 m wide: nothing marks where along it one is
    grid[0, :] = grid[-1, :] = 100
    corridor = distance_field(OccupancyMap(grid, resolution=0.05))
    true = (10.0, 1.0, 0.0)
    pts = simulated_points(corridor, true, range_max_m=4.0)
    m = match_scan(corridor, pts, prior=(10.12, 1.08, 0.0))
    assert m.ok and m.pose[0] == pytest.approx(10.12, abs=0.02)  # along: the prior
    assert m.pose[1] == pytest.approx(1.0, abs=0.02)  # across: the walls


def test_a_narrow_scan_of_a_thick_wall_does_not_slide_into_it():
    """The package robot's 69 deg scan, where it sees one thick wall only (a map drawn from a plan, walls a metre
    thick), matched from the true pose: points inside a wall are as far from its surface as points in front of it,
    so the fit stays on the wall's face (with zero distance inside, 10 noisy scans leant 6 cm into it and turned
    1.5 deg on average). Along the wall the scan cannot tell: not asserted."""
    from shared.maps import OccupancyMap

    grid = np.zeros((160, 160), dtype=np.int8)  # 8 x 8 m at 0.05 m
    grid[:, 110:130] = 100  # a wall 1 m thick, its face at x = 5.5 m
    field = distance_field(OccupancyMap(grid, resolution=0.05))
    assert float(field.at(np.array(6.0), np.array(4.0))) == pytest.approx(0.5, abs=0.03)  # mid-wall: 0.5 m in
    true = (3.0, 4.0, math.radians(25.0))
    rng = np.random.default_rng(0)
    a = np.radians(np.linspace(-34.7, 34.7, 140))  # its beams [rad]
    errors = []
    for _ in range(10):
        r = (5.5 - true[0]) / np.cos(true[2] + a)  # where each beam meets the face [m]
        r = r + (0.005 + 0.01 * r) * rng.standard_normal(r.size)  # the simulator's range noise
        pts = np.column_stack([r * np.cos(a), r * np.sin(a)])[(r > 0) & (r < 8.0)]
        m = match_scan(field, pts, true)
        assert m.ok
        errors.append((m.pose[0] - true[0], math.degrees(math.remainder(m.pose[2] - true[2], 2 * math.pi))))
    dx, dyaw = np.array(errors).T
    assert abs(dx.mean()) < 0.02 and abs(dyaw.mean()) < 0.3 and np.abs(dyaw).max() < 1.0


def test_too_few_returns_or_a_scan_that_fits_nowhere_changes_nothing(field):
    true = (5.0, 3.0, 0.4)
    few = simulated_points(field, true)[:10]
    assert not match_scan(field, few, true).ok
    rng = np.random.default_rng(0)
    junk = rng.uniform(-3, 3, size=(120, 2))  # returns that no wall explains
    m = match_scan(field, junk, true, MatchParams())
    assert not m.ok and ("score" in m.why or "edge" in m.why)


def test_scan_points_skip_beams_without_a_return():
    pts = scan_points(-math.pi / 2, math.pi / 2, [1.0, 0.0, 2.0])
    assert pts.shape == (2, 2) and pts[0] == pytest.approx((0.0, -1.0)) and pts[1] == pytest.approx((0.0, 2.0))


def test_the_service_corrects_the_odometry_frame_from_a_real_raycast_scan():
    from sim_bridge.scan import SCANNERS, raycast_scan
    from sim_bridge.world import World

    world = World.from_scenario("sim_bridge/scenarios/mission.yaml", seed=3)
    robot = "messenger"
    true = world.true_pose(robot)
    scan = raycast_scan(world, robot, SCANNERS["messenger"], 1)
    # the service believes the start pose 0.1 m and 2 deg off (odometry that drifted before this scan)
    believed = (true[0] + 0.1, true[1] - 0.06, true[2] + math.radians(2.0))
    bus = InProcessBus()
    svc = LocalizeService(bus.transport(), robot, load_any_map("testbed"), believed, rate_hz=2.0, worker="w0")
    probe = Service(bus.transport(), robot, "probe", worker="p0")
    out = probe.queue(keys.map_to_odom(robot), Pose2D, maxlen=100)
    feed = bus.transport()
    feed.publish(keys.odom(robot), b"not msgpack")  # rejected, never acted on
    feed.publish(keys.odom(robot), encode(Odometry(stamp=world.time)))
    feed.publish(keys.scan(robot), encode(scan))
    svc.step()
    sent = out.drain()
    assert sent, "it publishes the corrected frame"
    frame = OdomOnMap((sent[-1].x, sent[-1].y, sent[-1].yaw))
    x, y, yaw = frame.to_map(0.0, 0.0, 0.0)  # odometry at the origin: the robot is at the frame's origin
    assert math.dist((x, y), true[:2]) < 0.04
    assert abs(math.degrees(math.remainder(yaw - true[2], 2 * math.pi))) < 1.0  # one scan; matches are averaged
    assert svc.counts["matched"] == 1 and sum(svc.rejects.values()) >= 1


def test_odom_frame_from_inverts_the_composition():
    frame = odom_frame_from((3.0, -2.0, 1.0), (0.5, 0.25, 0.3))
    assert OdomOnMap(frame).to_map(0.5, 0.25, 0.3) == pytest.approx((3.0, -2.0, 1.0))


def _lost_messenger_stands_still(error: tuple[float, float, float], scans: int):
    """The demo's messenger standing still, believed ``error`` (dx, dy [m], dyaw [rad]) off its true pose, fed
    ``scans`` raycast scans at 5 Hz: (its true pose, the localize service)."""
    from sim_bridge.scan import SCANNERS, raycast_scan
    from sim_bridge.world import World

    world = World.from_scenario("sim_bridge/scenarios/mission.yaml", seed=4)
    robot = "messenger"
    true = world.true_pose(robot)
    believed = (true[0] + error[0], true[1] + error[1], true[2] + error[2])
    bus = InProcessBus()
    svc = LocalizeService(bus.transport(), robot, load_any_map("testbed"), believed, worker="w0")
    feed = bus.transport()
    for k in range(scans):
        stamp = 0.2 * k
        feed.publish(keys.odom(robot), encode(Odometry(stamp=stamp)))
        scan = raycast_scan(world, robot, SCANNERS["messenger"], k + 1)
        scan.stamp = stamp
        feed.publish(keys.scan(robot), encode(scan))
        svc.step()
    return true, svc


def test_a_robot_pushed_half_a_metre_is_found_again_by_the_widening_search():
    # far outside the usual window; 4 s of scans
    true, svc = _lost_messenger_stands_still((-0.5, 0.3, -math.radians(9.0)), 20)
    x, y, yaw = svc.frame.origin
    assert svc.counts["no fit"] >= 5  # lost at first...
    assert math.dist((x, y), true[:2]) < 0.05  # ...then found
    assert abs(math.degrees(math.remainder(yaw - true[2], 2 * math.pi))) < 1.0


def test_a_robot_spun_by_a_collision_is_found_again_by_searching_every_heading():
    """Spun 64 deg and shoved 0.2 m (the package robot drove into the messenger: development seed 313): far
    beyond the widening search; after RELOCATE_AFTER misses the search all round in heading finds it."""
    from services.localize.service import RELOCATE_AFTER

    true, svc = _lost_messenger_stands_still((-0.15, 0.12, -math.radians(64.0)), RELOCATE_AFTER + 10)
    x, y, yaw = svc.frame.origin
    assert svc.counts.get("relocated", 0) >= 1
    assert math.dist((x, y), true[:2]) < 0.05
    assert abs(math.degrees(math.remainder(yaw - true[2], 2 * math.pi))) < 1.0


def test_a_standing_robot_is_matched_once_and_again_only_after_it_moves():
    """Standing still, repeated fits of one view are not averaged into its pose (they pulled a standing messenger
    1.4 m off on development seed 443): after the first match a scan counts only once odometry has moved
    UPDATE_MIN_D or turned UPDATE_MIN_A."""
    import yaml

    from services.localize.service import UPDATE_MIN_D
    from sim_bridge.scan import SCANNERS, raycast_scan
    from sim_bridge.world import World

    with open("sim_bridge/scenarios/mission.yaml", encoding="utf-8") as fh:
        data = yaml.safe_load(fh)

    def scan_from(dx: float, dy: float, k: int, stamp: float):
        """A scan of the messenger standing (dx, dy) [m] from its scenario pose."""
        moved = dict(data, robots=[dict(r, pose=[r["pose"][0] + dx, r["pose"][1] + dy, r["pose"][2]])
                                   if r["name"] == "messenger" else r for r in data["robots"]])
        world = World.from_scenario(moved, seed=3)
        scan = raycast_scan(world, "messenger", SCANNERS["messenger"], k)
        scan.stamp = stamp
        return world.true_pose("messenger"), scan

    true, scan = scan_from(0.0, 0.0, 1, 0.0)
    bus = InProcessBus()
    svc = LocalizeService(bus.transport(), "messenger", load_any_map("testbed"),
                          (true[0] + 0.1, true[1] - 0.06, true[2] + math.radians(2.0)), rate_hz=100.0, worker="w0")
    feed = bus.transport()

    def feed_one(odom_x: float, stamp: float, scan) -> None:
        feed.publish(keys.odom("messenger"), encode(Odometry(x=odom_x, stamp=stamp)))
        feed.publish(keys.scan("messenger"), encode(scan))
        svc.step()

    feed_one(0.0, 0.0, scan)
    assert svc.counts["matched"] == 1
    after_first = svc.frame.origin
    for k in range(8):  # odometry stands still; the view says 0.1 m aside (what a wrong fit would pull it to)
        feed_one(0.0, 0.2 * (k + 1), scan_from(0.0, 0.1, k + 2, 0.2 * (k + 1))[1])
    assert svc.frame.origin == after_first and svc.counts["not moved"] == 8
    # it drives on 0.3 m (more than UPDATE_MIN_D): the next scan counts
    ahead = 0.3
    assert ahead > UPDATE_MIN_D
    true_ahead, scan = scan_from(ahead * math.cos(true[2]), ahead * math.sin(true[2]), 20, 2.0)
    feed_one(ahead, 2.0, scan)
    assert svc.counts["matched"] == 2
    x, y, _ = svc.frame.to_map(ahead, 0.0, 0.0)
    assert math.dist((x, y), true_ahead[:2]) < 0.05


def test_a_scan_of_a_few_returns_is_no_sign_of_being_lost():
    """Open floor: 20 returns (a rack end in reach) that do not fit near the prior say nothing of where the robot
    is; only misses of scans with LOST_MIN_POINTS returns or more lead to the wide searches (a wide search of 12
    returns jumped a messenger 0.8 m onto a wrong fit on development seed 443)."""
    from services.localize.service import LOST_AFTER, LOST_MIN_POINTS
    from sim_bridge.scan import SCANNERS, raycast_scan
    from sim_bridge.world import World

    world = World.from_scenario("sim_bridge/scenarios/mission.yaml", seed=4)
    true = world.true_pose("messenger")
    bus = InProcessBus()
    believed = (true[0] - 0.5, true[1] + 0.3, true[2])
    svc = LocalizeService(bus.transport(), "messenger", load_any_map("testbed"), believed, rate_hz=100.0, worker="w0")
    feed = bus.transport()
    for k in range(2 * LOST_AFTER):
        scan = raycast_scan(world, "messenger", SCANNERS["messenger"], k + 1)
        few = np.zeros(len(scan.ranges))
        keep = np.flatnonzero(np.asarray(scan.ranges) > 0)[:20]
        few[keep] = np.asarray(scan.ranges)[keep]
        scan.ranges, scan.stamp = few.tolist(), 0.2 * k
        feed.publish(keys.odom("messenger"), encode(Odometry(stamp=0.2 * k)))
        feed.publish(keys.scan("messenger"), encode(scan))
        svc.step()
    assert 20 < LOST_MIN_POINTS and svc.counts["no fit"] == 2 * LOST_AFTER and svc.misses == 0
    for k in range(2 * LOST_AFTER, 3 * LOST_AFTER):  # the whole scan: it fits nowhere near, and counts
        scan = raycast_scan(world, "messenger", SCANNERS["messenger"], k + 1)
        scan.stamp = 0.2 * k
        feed.publish(keys.odom("messenger"), encode(Odometry(stamp=0.2 * k)))
        feed.publish(keys.scan("messenger"), encode(scan))
        svc.step()
    assert svc.misses == LOST_AFTER


def _one_scan_off_by(dx: float, dy: float, dyaw_deg: float):
    """The messenger's first raycast scan on the testbed (seed 3), matched by a service that believes the start
    pose (dx, dy) [m] and dyaw_deg off: (true pose, believed pose, the service after that one scan)."""
    from sim_bridge.scan import SCANNERS, raycast_scan
    from sim_bridge.world import World

    world = World.from_scenario("sim_bridge/scenarios/mission.yaml", seed=3)
    true = world.true_pose("messenger")
    scan = raycast_scan(world, "messenger", SCANNERS["messenger"], 1)
    believed = (true[0] + dx, true[1] + dy, true[2] + math.radians(dyaw_deg))
    bus = InProcessBus()
    svc = LocalizeService(bus.transport(), "messenger", load_any_map("testbed"), believed, rate_hz=2.0, worker="w0")
    feed = bus.transport()
    feed.publish(keys.odom("messenger"), encode(Odometry(stamp=world.time)))
    feed.publish(keys.scan("messenger"), encode(scan))
    svc.step()
    return true, believed, scan, svc


def test_a_fit_on_the_window_edge_is_sought_once_more_just_past_it():
    """Odometry that drifted 6 deg since the last match (a robot driving metres with too little in view to
    match on the way: development seed 456) lies outside the +-4 deg window: the best fit sits on its edge and
    does not count; the service searches the same window once more round that fit, and the fit inside counts."""
    true, believed, scan, svc = _one_scan_off_by(0.0, 0.0, 6.0)
    pts = scan_points(scan.angle_min_rad, scan.angle_increment_rad, scan.ranges, MatchParams().max_points)
    first = match_scan(distance_field(load_any_map("testbed")), pts, believed)
    assert not first.ok and first.on_edge and first.score >= MatchParams().min_score
    assert svc.counts["matched"] == 1 and svc.counts["window slid"] == 1
    x, y, yaw = svc.frame.to_map(0.0, 0.0, 0.0)
    assert math.dist((x, y), true[:2]) < 0.05
    assert abs(math.degrees(math.remainder(yaw - true[2], 2 * math.pi))) < 1.0


def test_a_wrong_place_is_not_slid_onto():
    """The slide is for a good fit on the border only: a prior a metre off, whose best fit in the window scores
    too low, is not searched past (that is the lost search's work, from many returns only)."""
    _, believed, _, svc = _one_scan_off_by(1.0, -0.8, 20.0)
    assert svc.counts["matched"] == 0 and "window slid" not in svc.counts
    assert svc.frame.to_map(0.0, 0.0, 0.0) == pytest.approx(believed)
