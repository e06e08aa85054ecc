"""The simulator's planar scans: what each robot's scanner returns, reproducibly, and that the bridge sends them."""

from __future__ import annotations

import math

import numpy as np

from shared import keys
from shared.messages import LaserScan, decode, encode
from sim_bridge.bridge import CoreParams, SimCore
from sim_bridge.scan import SCANNERS, ScanSpec, raycast_scan
from sim_bridge.world import World

SCENARIO = {"map": "builtin:testbed", "robots": [{"name": "m", "kind": "messenger", "pose": [2.0, 3.0, 0.0]},
                                                 {"name": "p", "kind": "package", "pose": [4.0, 3.0, 180.0]}]}


def test_a_beam_ranges_the_other_robot_and_the_walls_but_not_its_own_body():
    world = World.from_scenario(SCENARIO, seed=1)
    exact = ScanSpec(beams=360, fov_deg=360.0, range_min_m=0.05, range_max_m=10.0, rate_hz=5.0, noise_m=0.0,
                     noise_frac=0.0)
    scan = raycast_scan(world, "m", exact, 1)
    angles = exact.angles()
    ahead = scan.ranges[int(np.argmin(np.abs(angles)))]
    # the package robot's round base (radius 0.177 m) faces it 2 m ahead, centre to centre
    assert math.isclose(ahead, 2.0 - 0.177, abs_tol=0.01)
    assert min(r for r in scan.ranges if r > 0) > 0.1  # its own footprint is never a return
    behind = scan.ranges[int(np.argmin(np.abs(np.abs(angles) - math.pi)))]
    assert behind > 1.0  # the hall's wall behind it, not itself


def test_scans_are_reproduced_by_the_seed_and_survive_the_wire():
    a = raycast_scan(World.from_scenario(SCENARIO, seed=2), "p", SCANNERS["package"], 5)
    b = raycast_scan(World.from_scenario(SCENARIO, seed=2), "p", SCANNERS["package"], 5)
    c = raycast_scan(World.from_scenario(SCENARIO, seed=3), "p", SCANNERS["package"], 5)
    assert a.ranges == b.ranges and a.ranges != c.ranges
    assert decode(encode(a), LaserScan) == a
    assert len(a.ranges) == SCANNERS["package"].beams
    assert abs(a.angle_min_rad + math.radians(SCANNERS["package"].fov_deg) / 2) < 1e-9


def test_the_core_sends_each_robot_its_scan_at_the_scanner_rate():
    core = SimCore(World.from_scenario(SCENARIO, seed=1), CoreParams(cameras=False, truth=False))
    sent = {"m": 0, "p": 0}
    for _ in range(20):  # 1 s of sim time
        for robot, key, _msg in core.advance(0.05):
            if key == keys.scan(robot):
                sent[robot] += 1
    assert all(5 <= n <= 6 for n in sent.values()), sent  # 5 Hz over 1 s (and the one at t = 0)
