"""Going to a goal: A* for the route, DWA along it, a P-controller for the last metre.

:class:`Navigator` keeps one robot's route. :meth:`Navigator.set_goal` plans
with A* on the map inflated by the robot's radius (tracked robots and people
added as discs) and refuses unreachable or invalid goals with the planner's
reason; where the room allows, the route keeps ``route_room_m`` more than the
inflation from obstacles (a shortest route runs along the inflation's edge, too
near for DWA's own clearance). :meth:`Navigator.step` is called every control period with the
robot's map pose and velocities; it drives with DWA towards a carrot on the
path, replans periodically and when DWA finds itself blocked, and hands
over to :func:`services.plan.follow.approach_command` near the goal.

It holds state (the route and its timers) but no globals, and its time is
the caller's (sim or sensor time), so runs are reproducible.

Examples
--------
>>> import numpy as np
>>> from shared.maps import OccupancyMap
>>> nav = Navigator(OccupancyMap(np.zeros((40, 80), dtype=np.int8), resolution=0.05))
>>> nav.set_goal((3.5, 1.0), DWAState(0.5, 1.0, 0.0), now=0.0).status
'ok'
>>> out = nav.step(DWAState(0.5, 1.0, 0.0), now=0.1)
>>> out.status, out.v > 0
('driving', True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from shared.maps import OccupancyMap

from .astar import AStarParams, PlanResult, plan_path
from .astar_jit import warm_up
from .costmap import Costmap, CostmapParams, Disc, build_costmap
from .dwa import DWAParams, DWAState, RobotLimits, dwa_step, safe_command
from .follow import ApproachParams, approach_command


@dataclass(frozen=True)
class NavParams:
    """How a route is driven."""

    limits: RobotLimits = field(default_factory=RobotLimits)
    costmap: CostmapParams | None = None  # None: robot radius from limits, default margin
    astar: AStarParams = field(default_factory=AStarParams)
    dwa: DWAParams = field(default_factory=DWAParams)
    approach: ApproachParams = field(default_factory=ApproachParams)
    approach_radius_m: float = 0.5  # [m] switch from DWA to the P-controller this close to the goal
    replan_period_s: float = 2.0  # [s] replan (with the latest dynamic obstacles) this often
    blocked_replan_s: float = 0.5  # [s] replan after DWA has been blocked this long
    give_up_blocked_s: float = 15.0  # [s] blocked or stalled this long in total: give up (no motion, clear status)
    stall_s: float = 4.0  # [s] no progress along the route for this long counts as blocked (e.g. a person in a door)
    progress_m: float = 0.1  # [m] the remaining route must shrink by this much to count as progress
    # [m] a route keeps this much more clearance than the robot's inflation where the room allows: A* on a binary
    # costmap runs along the inflation's edge, where DWA (which keeps min_clearance_m more) finds no forward speed
    # (the package robot stalled against a round obstacle on development seed depot 461)
    route_room_m: float = 0.10
    # the roomier route is taken while no longer than this times the tightest route, plus route_room_extra_m
    route_room_detour: float = 1.25
    route_room_extra_m: float = 1.0  # [m]

    def costmap_params(self) -> CostmapParams:
        return self.costmap or CostmapParams(robot_radius_m=self.limits.radius_m)


@dataclass
class NavOutput:
    """One control decision of the navigator."""

    v: float  # [m/s]
    w: float  # [rad/s]
    status: str  # idle | driving | approach | arrived | blocked | unreachable
    detail: str = ""
    brake: bool = False  # no admissible velocity: brake as hard as the base can (emergency braking)


class Navigator:
    """Route keeping for one robot on one static map (see the module docstring)."""

    def __init__(self, occupancy: OccupancyMap, params: NavParams | None = None) -> None:
        self.params = params or NavParams()
        self.occupancy = occupancy
        self.static = build_costmap(occupancy, self.params.costmap_params())
        if self.params.astar.search == "compiled" or self.params.astar.shorten:
            warm_up()  # the planner's kernels compiled now, at start-up, not when the first goal comes
        self.goal: tuple[float, float] | None = None
        self.path: np.ndarray | None = None
        self.last_plan: PlanResult | None = None
        self._planned_at = -math.inf
        self._blocked_since: float | None = None
        self._blocked_total = 0.0
        self._last_now: float | None = None
        self._best_remaining = math.inf
        self._progress_at = -math.inf
        self._cum: np.ndarray | None = None

    def costmap_with(self, discs: list[Disc] | tuple[Disc, ...] = ()) -> Costmap:
        """The static costmap, or one with dynamic discs added."""
        if not discs:
            return self.static
        return build_costmap(self.occupancy, self.params.costmap_params(), dynamic=discs)

    def clear(self) -> None:
        """Forget the goal and route."""
        self.goal = None
        self.path = None
        self._blocked_since = None
        self._blocked_total = 0.0
        self._best_remaining = math.inf
        self._progress_at = -math.inf

    def remaining_m(self, x: float, y: float) -> float:
        """Route length [m] still to drive from (x, y): to the nearest path point, then along the path."""
        if self.path is None or self._cum is None or len(self.path) == 0:
            return math.inf
        d = np.hypot(self.path[:, 0] - x, self.path[:, 1] - y)
        k = int(np.argmin(d))
        return float(d[k] + self._cum[-1] - self._cum[k])

    def set_goal(self, goal_xy: tuple[float, float], pose: DWAState, now: float,
                 discs: list[Disc] | tuple[Disc, ...] = ()) -> PlanResult:
        """Plan to ``goal_xy`` [m] from ``pose``; keep the route if ok, else forget any goal."""
        result = self._plan(goal_xy, pose, now, discs)
        if not result.ok:
            # A goal that a person blocks right now is still a valid map goal: do not retry it blindly,
            # report it; the caller decides.
            self.clear()
            return result
        self.goal = (float(goal_xy[0]), float(goal_xy[1]))
        self._blocked_since = None
        self._blocked_total = 0.0
        self._best_remaining = math.inf
        self._progress_at = now
        return result

    def route(self, start_xy: tuple[float, float], goal_xy: tuple[float, float], costmap: Costmap | None = None
              ) -> PlanResult:
        """A route [m] on ``costmap`` (default the static map) as :meth:`set_goal` plans it (roomy where the room
        allows), without making it this navigator's goal: for a caller that steers along it itself (following
        round a corner, or round the messenger)."""
        return self._route(self.static if costmap is None else costmap, start_xy, goal_xy)

    def _route(self, costmap: Costmap, start_xy, goal_xy) -> PlanResult:
        """A* on ``costmap``, and again with its obstacles ``route_room_m`` wider: the roomier route when there
        is one not much longer (``route_room_detour``), else the tightest."""
        p = self.params
        tight = plan_path(costmap, start_xy, goal_xy, p.astar)
        if not tight.ok or p.route_room_m <= 0.0:
            return tight
        roomy_map = replace(costmap, blocked=costmap.lethal | (costmap.clearance_m < costmap.params.inflation_m
                                                               + p.route_room_m), _components=None)
        roomy = plan_path(roomy_map, start_xy, goal_xy, p.astar)
        if roomy.ok and roomy.length_m <= p.route_room_detour * tight.length_m + p.route_room_extra_m:
            return roomy
        return tight

    def _plan(self, goal_xy, pose: DWAState, now: float, discs) -> PlanResult:
        result = self._route(self.costmap_with(discs), (pose.x, pose.y), goal_xy)
        if not result.ok and discs:
            # Blocked (or the goal covered) only by people or robots? Plan on the static map and let DWA and
            # the stall timer deal with them: they move.
            static = self._route(self.static, (pose.x, pose.y), goal_xy)
            if static.ok:
                static.reason = ((static.reason + "; " if static.reason else "")
                                 + "route or goal blocked by tracked obstacles")
                result = static
        self.last_plan = result
        self._planned_at = now
        self.path = result.path_xy if result.ok else None
        if self.path is not None:
            self._cum = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(self.path, axis=0).T))])
        return result

    def step(self, pose: DWAState, now: float, dynamic: np.ndarray | None = None,
             discs: list[Disc] | tuple[Disc, ...] = ()) -> NavOutput:
        """The next command towards the goal.

        ``dynamic`` is the (M, 3|5) obstacle array for DWA (x, y, r [, vx, vy]);
        ``discs`` the same obstacles for replanning (may be empty).
        """
        dt = 0.0 if self._last_now is None else max(0.0, now - self._last_now)
        self._last_now = now
        if self.goal is None:
            return NavOutput(0.0, 0.0, "idle", "no goal")
        if not all(math.isfinite(v) for v in (pose.x, pose.y, pose.yaw, pose.v, pose.w)):
            return NavOutput(0.0, 0.0, "blocked", "robot pose is not finite")
        p = self.params
        gx, gy = self.goal
        dist = math.hypot(gx - pose.x, gy - pose.y)
        if dist < p.approach.tolerance_m:
            self.clear()
            return NavOutput(0.0, 0.0, "arrived", f"goal ({gx:.2f}, {gy:.2f}) reached")
        approach = dist < p.approach_radius_m
        if approach:  # the last half metre: P-controller, checked against obstacles like a DWA sample
            v, w, _ = approach_command(pose.x, pose.y, pose.yaw, gx, gy, p.approach, p.limits)
            v, w, safe = safe_command(pose, v, w, self.static, dynamic, p.limits, p.dwa)
            status, remaining = ("ok" if safe else "blocked"), dist
        else:
            if self.path is None or now - self._planned_at >= p.replan_period_s:
                result = self._plan(self.goal, pose, now, discs)
                if not result.ok:
                    goal = self.goal
                    self.clear()
                    return NavOutput(0.0, 0.0, "unreachable",
                                     f"goal ({goal[0]:.2f}, {goal[1]:.2f}) {result.status}: {result.reason}")
            out = dwa_step(pose, self.goal, self.path, self.static, dynamic, p.limits, p.dwa)
            v, w, status, remaining = out.v, out.w, out.status, self.remaining_m(pose.x, pose.y)
        if remaining < self._best_remaining - p.progress_m:
            self._best_remaining = remaining
            self._progress_at = now
        stalled = now - self._progress_at >= p.stall_s
        if status == "blocked" or stalled:
            if self._blocked_since is None:
                self._blocked_since = now
            self._blocked_total += dt
            if self._blocked_total >= p.give_up_blocked_s:
                goal = self.goal
                self.clear()
                return NavOutput(0.0, 0.0, "unreachable", f"goal ({goal[0]:.2f}, {goal[1]:.2f}): blocked for "
                                                          f"{p.give_up_blocked_s:.0f} s")
            if now - self._blocked_since >= p.blocked_replan_s:
                self._blocked_since = now
                self._planned_at = -math.inf  # replan on the next step, with the obstacles as they are then
            if status == "blocked":
                why = "obstacle at the goal: holding" if approach else "no admissible velocity: braking"
            else:
                why = f"no progress for {now - self._progress_at:.1f} s: waiting for the way to clear"
            return NavOutput(v, w, "blocked", why, brake=status == "blocked" and not approach)
        if approach:
            return NavOutput(v, w, "approach", f"{dist:.2f} m to go")
        self._blocked_since = None
        return NavOutput(v, w, "driving", f"{dist:.2f} m to go")
