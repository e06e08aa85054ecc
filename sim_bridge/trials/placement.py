"""Where a random mission puts everyone: places a real user could choose, drawn per seed on any map.

The rules (not tuned to any seed; see :class:`PlacementParams` for the numbers):

* the **package robot** stands anywhere with room to turn and follow (``package_clearance_m`` from walls),
  facing any way (``package_view_deg``: the robots look for each other);
* the **messenger** stands 3-6 m from it, anywhere with a path to it (it navigates on the map and drives
  round what stands between them), facing the human;
* the **human** stands 2.7-4.5 m from the messenger (where its low camera reads her), facing it, in its view
  and off the line between the robots, and no nearer the package robot than the judge's own walks let her
  stand by a robot (:data:`sim_bridge.mission.walks.SPOT_ROBOT_CLEARANCE_M`);
* the **destination** is one of the map's named stations (on a map without any: a free spot) that the package
  robot can reach (A* on its own costmap), at a distance the gesture code can tell (``r_min`` to ``d_max`` of
  the code) from where the triangle is drawn (the package robot's place), with no other station within
  ``station_clear_deg`` of her aim (she points at places, and the pointing snaps to the station nearest her
  ray), and such that pointing at it
  with one arm (left or right, the one that turns her less) still leaves her facing the messenger within
  ``max_turn_from_messenger_deg``;
* the **order** of her commands: ``go_to`` first (her place and arm are checked for pointing at the start),
  then the other two in a random order; the stop comes last.

A draw that breaks a rule is drawn again (at most ``max_draws`` times); a map with no room raises
:class:`PlacementError` saying which rule could not be met.

Examples
--------
>>> import numpy as np
>>> _angle_deg(np.pi / 2, -np.pi / 2)
180.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim_bridge.mission import walks
from sim_bridge.mission.scenario import MISSION_COMMANDS

POINT_BODIES = ("point_left", "point_right")


class PlacementError(ValueError):
    """No placement met the rules within the allowed draws."""


@dataclass(frozen=True)
class PlacementParams:
    """The placement rules' numbers (chosen from the robots' sizes and the paper's set-up, never per seed)."""

    package_clearance_m: float = 0.8  # [m] from walls: a 0.35 m robot turning and following
    messenger_clearance_m: float = 0.6  # [m]
    human_clearance_m: float = 0.6  # [m]
    messenger_distance_m: tuple[float, float] = (3.0, 6.0)  # [m] from the package robot
    # [m] from the messenger. The issue asks 2-6 m; the messenger's camera, 0.22 m above the floor, sees a
    # person's shoulders only from about 2.6 m on, and reads her arms reliably out to about 4.5 m
    human_distance_m: tuple[float, float] = (2.7, 4.5)
    goal_clearance_m: float = 0.7  # [m] from walls
    goal_margin_m: float = 0.3  # [m] inside the code's range at both ends
    goal_away_from_people_m: float = 1.2  # [m] from the human and the messenger
    station_clear_deg: float = 20.0  # [deg] no other station this near her aim (she points within 15 deg)
    # [deg] her front stays this near the messenger while she points: turned much further, her own torso hides
    # the far shoulder from the messenger's camera and no pose is read. ``python -m sim_bridge.checks.pointing_view``
    # on the demo's scenario (docs/pose/pointing_view.json): read in most frames up to 45 deg either way, in
    # none from 60 deg. How well the ray's direction is read when she is turned is not measured yet, so this
    # stays at the 15 deg the development seeds 1-2 set (the messenger turning to a person, and reading her
    # from any side, is issue work still open)
    max_turn_from_messenger_deg: float = 15.0
    facing_noise_deg: float = 10.0  # [deg] how exactly the messenger and the human face each other
    # [deg] the package robot's heading at the start, this far either side of the messenger's bearing: 180 is
    # any heading (both robots look for each other; the messenger drives round what stands between them)
    package_view_deg: float = 180.0
    max_draws: int = 20000


def _angle_deg(a: float, b: float) -> float:
    """|a - b| wrapped to [0, 180] [deg] (a, b in rad)."""
    return abs(math.degrees(math.remainder(a - b, 2 * math.pi)))


def free_spot(rng, static, clearance, clearance_m: float) -> tuple[float, float] | None:
    """A uniformly random place [m] on the map at least ``clearance_m`` from every wall; None after 200 draws."""
    for _ in range(200):
        x = rng.uniform(static.x_min, static.x_max)
        y = rng.uniform(static.y_min, static.y_max)
        if walks.is_free(x, y, static, clearance, clearance_m=clearance_m):
            return x, y
    return None


def _around(rng, centre, distance_range, static, clearance, clearance_m: float) -> tuple[float, float] | None:
    d = rng.uniform(*distance_range)
    b = rng.uniform(-math.pi, math.pi)
    x, y = centre[0] + d * math.cos(b), centre[1] + d * math.sin(b)
    return (x, y) if walks.is_free(x, y, static, clearance, clearance_m=clearance_m) else None


def place_mission(rng: np.random.Generator, static, clearance: walks.Clearance, reachable, code,
                  arm_offsets: dict[str, float], stations: dict[str, tuple[float, float, float]] | None = None,
                  params: PlacementParams | None = None, aim: tuple[float, float] | None = None) -> dict:
    """One random mission's places (see the module docstring).

    Parameters
    ----------
    rng : numpy.random.Generator
        The mission's own generator (seeded per mission).
    static : sim_bridge.static.StaticWorld
        The map as the simulator builds it (bounds and walls).
    clearance : Clearance
        Its wall-distance field (:func:`sim_bridge.mission.walks.clearance_field`).
    reachable : callable
        ``reachable((x0, y0), (x1, y1)) -> bool``: whether the package robot's planner finds a path.
    code : shared.gesture_code.GestureCode
        The robots' gesture code (the destination's distance range).
    arm_offsets : dict
        Pointing body -> where that arm aims relative to her heading [rad].
    stations : dict, optional
        The map's named stations (the destination must stand clear of them in her aim).
    params : PlacementParams, optional
    aim : (float, float), optional
        (theta [rad], r [m]): the destination at distance r from the package robot, theta from its bearing of the
        messenger at the start (``waggle eval --approach``'s direction cases) instead of a station or a free spot:
        a target to decode, not checked for room or a path; she does not point at it (the command goes to the
        messenger directly) and the messenger faces any way.

    Returns
    -------
    dict
        ``package``, ``messenger``, ``human`` (x [m], y [m], yaw [rad]), ``destination`` (x, y), ``point_body``,
        ``walk_to`` (x, y), ``order`` (list of commands), ``station`` (the destination's station name, or None)
        and ``draws`` (how many draws it took).
    """
    p = params or PlacementParams()
    case_aim = aim  # (``aim`` below is where she points)
    stations = dict(stations or {})
    r_lo, r_hi = code.r_min_m + p.goal_margin_m, code.d_max_m - p.goal_margin_m
    failures: dict[str, int] = {}

    def fail(rule: str) -> None:
        failures[rule] = failures.get(rule, 0) + 1

    def human_rule(pkg, msg, hum) -> str | None:
        """The human's rule she breaks at ``hum``, or None."""
        if (hum is None or not walks.clear_walk(msg, hum, static, clearance)
                or not walks.in_sight(msg, hum, pkg) or not walks.in_sight(pkg, msg, hum)):
            return "human: free, in the messenger's sight and off the robots' line"
        if math.dist(hum[:2], pkg[:2]) < walks.SPOT_ROBOT_CLEARANCE_M:
            return "human: not against the package robot"
        return None

    def pointing_rule(msg, hum, goal, others) -> str | None:
        """The destination's rule broken when she points at ``goal`` from ``hum``, or None."""
        if hum is None:
            return "human: free, in the messenger's sight and off the robots' line"
        if min(math.dist(goal, hum), math.dist(goal, msg)) < p.goal_away_from_people_m:
            return "destination: away from the people"
        aim = math.atan2(goal[1] - hum[1], goal[0] - hum[0])
        if any(_angle_deg(math.atan2(s[1] - hum[1], s[0] - hum[0]), aim) < p.station_clear_deg for s in others):
            return "destination: another station near her aim"
        to_messenger = math.atan2(msg[1] - hum[1], msg[0] - hum[0])
        if min(_angle_deg(aim - arm_offsets[bd], to_messenger) for bd in POINT_BODIES) > p.max_turn_from_messenger_deg:
            return "destination: she cannot point at it and face the messenger"
        return None

    for draw in range(1, p.max_draws + 1):
        pkg = free_spot(rng, static, clearance, p.package_clearance_m)
        if pkg is None:
            fail("package robot: no free spot")
            continue
        msg = _around(rng, pkg, p.messenger_distance_m, static, clearance, p.messenger_clearance_m)
        if msg is None or not reachable(msg, pkg):
            fail("messenger: free, with a path to the package robot")
            continue
        if case_aim is not None:
            # a direction case (``waggle eval --approach``): the destination at (theta, r) from the package robot,
            # a target to decode, not a place to drive to; the command comes to the messenger without her pointing
            phi = math.atan2(msg[1] - pkg[1], msg[0] - pkg[0]) + case_aim[0]
            goal = (pkg[0] + case_aim[1] * math.cos(phi), pkg[1] + case_aim[1] * math.sin(phi))
            hum = _around(rng, msg, p.human_distance_m, static, clearance, p.human_clearance_m)
            broken = human_rule(pkg, msg, hum)
            if broken is not None:
                fail(broken)
                continue
        else:
            hum = _around(rng, msg, p.human_distance_m, static, clearance, p.human_clearance_m)
            broken = human_rule(pkg, msg, hum)
            if broken is not None:
                fail(broken)
                continue
            if stations:  # a map with named places: she sends the package to one of them
                name = str(rng.choice(sorted(stations)))
                goal = tuple(float(v) for v in stations[name][:2])
                others = [s for n, s in stations.items() if n != name]
                if not r_lo <= math.dist(goal, pkg) <= r_hi:
                    fail("destination: a station at a distance the code can tell")
                    continue
            else:
                r = rng.uniform(r_lo, r_hi)
                b = rng.uniform(-math.pi, math.pi)
                goal, others = (pkg[0] + r * math.cos(b), pkg[1] + r * math.sin(b)), []
                if not walks.is_free(goal[0], goal[1], static, clearance, clearance_m=p.goal_clearance_m):
                    fail("destination: free")
                    continue
            broken = pointing_rule(msg, hum, goal, others)
            if broken is not None:
                fail(broken)
                continue
        aim = math.atan2(goal[1] - hum[1], goal[0] - hum[0])
        to_messenger = math.atan2(msg[1] - hum[1], msg[0] - hum[0])
        body = min(POINT_BODIES, key=lambda bd: _angle_deg(aim - arm_offsets[bd], to_messenger))
        if case_aim is None and not reachable(pkg, goal):
            fail("destination: no path for the package robot")
            continue
        walk_to = None
        for _ in range(20):
            spot = _around(rng, hum, (2.5, 3.5), static, clearance, p.human_clearance_m)
            if spot is not None and walks.clear_walk(hum, spot, static, clearance, robots=(pkg, msg)):
                walk_to = spot
                break
        if walk_to is None:
            fail("human: nowhere to walk on to be followed")
            continue
        noise = math.radians(p.facing_noise_deg)
        return {
            "package": (*pkg, math.atan2(msg[1] - pkg[1], msg[0] - pkg[0])
                        + rng.uniform(-1.0, 1.0) * math.radians(p.package_view_deg)),
            "messenger": (*msg, (math.atan2(hum[1] - msg[1], hum[0] - msg[0]) + rng.uniform(-noise, noise))
                          if case_aim is None else rng.uniform(-math.pi, math.pi)),
            "human": (*hum, to_messenger + rng.uniform(-noise, noise)),
            "destination": goal,
            "station": name if stations and case_aim is None else None,
            "point_body": body,
            "walk_to": walk_to,
            # go_to first: her place and arm are checked for pointing here, at the start; later in the mission
            # she would point from wherever she stands then (choosing that place is open work)
            "order": ["go_to"] + [str(c) for c in rng.permutation([c for c in MISSION_COMMANDS if c != "go_to"])],
            "draws": draw,
        }
    counts = ", ".join(f"{rule} {n}" for rule, n in sorted(failures.items(), key=lambda kv: -kv[1]))
    raise PlacementError(f"no mission placed in {p.max_draws} draws; draws that failed each rule: {counts}")
