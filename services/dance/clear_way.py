"""After a square the messenger steps out of the package robot's way to the person it is to follow.

The messenger draws its shapes 2.5 m in front of the package robot, on its camera axis; the person who asked to
be followed stands a little to one side, further out. Following her, the package robot would drive straight at
the messenger, and its safety check stops it there. So once the square is drawn the messenger drives
``step_m`` to one side, across the package robot's line of sight, to the side away from her, with the same
Navigator it approached with (:class:`services.plan.navigate.Navigator`), then turns back to the heading it drew
with (a person who comes to command it next stands in front of it, beside the package robot) and stands still.
If neither side is free, or it is not done within ``timeout_s``, it stops where it is and says so.

Examples
--------
>>> import numpy as np
>>> from shared.maps import OccupancyMap
>>> from services.plan.costmap import build_costmap, CostmapParams
>>> grid = np.zeros((100, 160), dtype=np.int8)            # an empty 8 x 5 m hall at 0.05 m
>>> costmap = build_costmap(OccupancyMap(grid, resolution=0.05), CostmapParams(robot_radius_m=0.12))
>>> spots = clear_spots(costmap, (3.5, 2.5), (1.0, 2.5), [(4.5, 3.2)], ClearWayParams())
>>> [tuple(round(v, 2) for v in s) for s in spots]         # the side away from her (she stands at +y) first
[(3.5, 1.7), (3.5, 3.3)]
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from services.plan.costmap import Costmap, Disc
from services.plan.dwa import DWAState
from services.plan.navigate import Navigator
from shared.messages import CmdVel


@dataclass(frozen=True)
class ClearWayParams:
    """How far and how long the messenger steps aside (units in the names)."""

    # [m] sideways, across the package robot's line of sight: enough for it to pass, and less than the 1 m that
    # would make it take this robot for one come up to gesture (BehaviourParams.head_on_moved_m)
    step_m: float = 0.8
    room_m: float = 0.3  # [m] wall clearance at the spot
    timeout_s: float = 25.0  # [s] not there by then: stop where it is
    person_radius_m: float = 0.25  # [m] people kept clear of while driving
    turn_gain: float = 1.5  # [1/s] turning back to the heading it drew with
    max_turn_rad_s: float = 0.8  # [rad/s]
    heading_tol_rad: float = math.radians(4.0)  # [rad]


def clear_spots(costmap: Costmap, messenger_xy: Sequence[float], package_xy: Sequence[float],
                people: Sequence[Sequence[float]], params: ClearWayParams) -> list[tuple[float, float]]:
    """The free spots ``step_m`` either side of the messenger, across the line from the package robot; the side
    away from the people (the person nearest the messenger) first."""
    mx, my = messenger_xy[:2]
    ax, ay = mx - package_xy[0], my - package_xy[1]
    norm = math.hypot(ax, ay)
    if norm < 1e-6:
        return []
    side = (-ay / norm, ax / norm)  # left of the line from the package robot to the messenger
    spots = [(mx + s * params.step_m * side[0], my + s * params.step_m * side[1]) for s in (1.0, -1.0)]
    if people:
        hx, hy = min(people, key=lambda h: math.dist(h[:2], (mx, my)))[:2]
        spots.sort(key=lambda s: -math.dist(s, (hx, hy)))
    return [s for s in spots if float(costmap.clearance_at(*s)) >= params.room_m]


@dataclass
class ClearWay:
    """Drive to one of :func:`clear_spots`; :meth:`step` until ``done``."""

    navigator: Navigator
    params: ClearWayParams
    started: float | None = None
    done: bool = False
    spot: tuple[float, float] | None = None
    heading_rad: float | None = None  # [rad] the heading it drew with, turned back to once there
    _there: bool = False

    def start(self, pose: DWAState, package_xy: Sequence[float], people: Sequence[Sequence[float]],
              now: float, remembered: Sequence[Sequence[float]] = ()) -> str:
        """Plan the step aside from ``people`` (in view now; kept clear of on the way) or, with none in view,
        the people it saw lately (``remembered``: drawing, it faces the package robot, and she who is to be
        followed mostly stands behind it, out of view; stepping to the side she stood on put it on the package
        robot's way to her: development seeds 344 and 453); a readable status."""
        self.started, self.heading_rad = now, pose.yaw
        self.navigator.clear()
        discs = [Disc(h[0], h[1], self.params.person_radius_m) for h in people]
        side_of = people if people else remembered
        for spot in clear_spots(self.navigator.static, (pose.x, pose.y), package_xy, side_of, self.params):
            if self.navigator.set_goal(spot, pose, now, discs).ok:
                self.spot = spot
                return f"clearing the way: moving aside to ({spot[0]:.2f}, {spot[1]:.2f})"
        self.done = True
        return "clearing the way: no free spot beside it, staying here"

    def step(self, pose: DWAState, now: float) -> tuple[CmdVel, str]:
        """The command and a readable status; ``done`` once there, stuck or out of time."""
        if self.done or self.spot is None:
            self.done = True
            return CmdVel(stamp=max(0.0, now)), "out of the package robot's way"
        if now - self.started > self.params.timeout_s:
            self.done = True
            self.navigator.clear()
            return CmdVel(stamp=max(0.0, now)), f"clearing the way: not there in {self.params.timeout_s:.0f} s, " \
                                                "staying here"
        p = self.params
        if not self._there:
            out = self.navigator.step(pose, now)
            if out.status not in ("arrived", "unreachable", "idle"):
                return (CmdVel(linear=out.v, angular=out.w, emergency=out.brake, stamp=max(0.0, now)),
                        f"clearing the way: {out.status}, {out.detail}")
            self._there = True
            self.navigator.clear()
        error = math.remainder(self.heading_rad - pose.yaw, 2 * math.pi)
        if abs(error) > p.heading_tol_rad:
            w = max(-p.max_turn_rad_s, min(p.max_turn_rad_s, p.turn_gain * error))
            turning = f"clearing the way: turning back ({math.degrees(error):+.0f} deg)"
            return CmdVel(angular=w, stamp=max(0.0, now)), turning
        self.done = True
        return CmdVel(stamp=max(0.0, now)), "out of the package robot's way"
