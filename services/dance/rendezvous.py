"""The messenger finds the package robot and drives, on the map, to a spot in front of it to gesture from.

Before it draws, the messenger must stand ``standoff_m`` in front of the
package robot, facing it. The box approach (:mod:`services.dance.approach`)
only drives a straight line on the box's bearing; this module adds what a
real hall needs, with the same costmap, A* and DWA as the package robot
(:class:`services.plan.navigate.Navigator`):

* **where it is**: each sighting (bearing and range from the box) composed
  with the messenger's own map pose gives the package robot's place on the
  map (:func:`sighting_on_map`); the messenger keeps the latest one;
* **the gesture spot** (:func:`gesture_spots`): on the line from the
  package robot towards the messenger, ``standoff_m`` out (when the last
  shape the messenger drew told the package robot to follow the human, the
  package robot faces her, so the spot is sought beside the person nearest
  it instead: ``follows_person``), free of walls
  with room to draw, away from the people it sees (the human who sent it
  often stands right there) and with a line of sight to the package robot
  that neither a wall nor a person blocks;
  when that spot is blocked, the free one nearest it round the package
  robot. The messenger cannot see which way the package robot faces; the
  package robot keeps the messenger in view and squares up to it when it
  comes to rest (:mod:`services.plan.square_up`), so the line of sight
  becomes its camera axis;
* **driving there** with the Navigator, then the box approach for the last
  alignment (:class:`~services.dance.approach.Approach`);
* **where it sent it**: after a triangle the messenger knows where it told
  the package robot to go (``expected_xy``), so it first drives to a spot
  in front of that place and looks; not there, it searches as below. This
  is the messenger's own command, not a sighting: it is never believed
  over what the camera sees;
* **searching** when it has never seen the package robot, or lost it where
  it expected it: a full turn on the spot, then a drive of ``search_move_m``
  to the reachable place farthest from where it searched before, then
  another turn; after ``search_timeout_s`` it says so and starts again.

Every step returns a status line a person can read (the messenger's
``plan/state`` shows it).

Examples
--------
>>> import numpy as np
>>> from shared.maps import OccupancyMap
>>> from services.plan.costmap import build_costmap, CostmapParams
>>> grid = np.zeros((100, 160), dtype=np.int8)            # an empty 8 x 5 m hall at 0.05 m
>>> costmap = build_costmap(OccupancyMap(grid, resolution=0.05), CostmapParams(robot_radius_m=0.12))
>>> sighting_on_map((1.0, 2.5, 0.0), bearing_rad=0.0, range_m=5.0)
(6.0, 2.5)
>>> spot = next(gesture_spots(costmap, (6.0, 2.5), (1.0, 2.5), RendezvousParams()))
>>> [round(v, 2) for v in spot]                             # 2.5 m from it, on the line towards the messenger
[3.5, 2.5]
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from services.plan.costmap import Disc
from services.plan.dwa import DWAState, safe_command
from services.plan.navigate import Navigator, NavParams
from shared.messages import CmdVel

from .approach import Approach, GestureApproachParams
from .rendezvous_params import MESSENGER_LIMITS, RendezvousParams
from .spots import gesture_spots, line_is_clear, segment_distance, sighting_on_map

__all__ = ["MESSENGER_LIMITS", "Rendezvous", "RendezvousParams", "RendezvousStep", "gesture_spots", "line_is_clear",
           "sighting_on_map"]


@dataclass
class RendezvousStep:
    """One step: the velocity command, whether the messenger stands ready to draw, and why (readable)."""

    cmd: CmdVel
    done: bool
    status: str


@dataclass
class Rendezvous:
    """Find the package robot, drive to a gesture spot in front of it, align (see the module docstring).

    Call :meth:`step` at the odometry rate with the messenger's map pose and the latest sighting.
    """

    navigator: Navigator
    params: RendezvousParams = field(default_factory=RendezvousParams)
    approach_params: GestureApproachParams = field(default_factory=GestureApproachParams)
    mode: str = "start"  # start | turning | moving | driving | facing | aligning | done
    package_xy: tuple[float, float] | None = None  # [m] where it was last seen, on the map
    spot: tuple[float, float] | None = None
    _spot_for: tuple[float, float] | None = None  # the package place the spot was chosen for
    _seen_at: float = -math.inf
    _since: float | None = None  # when the search (or this search round) started
    _turned_rad: float = 0.0
    _last_yaw: float | None = None
    _searched: list[tuple[float, float]] = field(default_factory=list)
    _approach: Approach | None = None
    _mode_since: float = 0.0
    _people: dict = field(default_factory=dict)  # (x, y) rounded to 0.5 m -> (x, y, when seen)
    _scan_points: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # [m] this step's off-map returns
    _waiting: dict = field(default_factory=dict)  # the same, kept ``followed_memory_s`` (see ``_toward``)
    _sightings: list = field(default_factory=list)  # (when, x, y) of the latest sightings
    _search_from: tuple[float, float] | None = None
    # the messenger last told the package robot to follow the human: it faces her, not the messenger
    follows_person: bool = False
    # [m] where the messenger last sent the package robot (a triangle's target): looked at first, unseen
    expected_xy: tuple[float, float] | None = None
    _expecting: bool = False  # package_xy is expected_xy, not a sighting yet
    # it looked where it sent the package robot and did not see it there; until then, a sighting that comes to
    # nothing sends it back there (a false box on the way had sent it searching the depot's far side for 180 s
    # while the package robot stood at its goal: development seed depot 519)
    _expected_looked: bool = False
    _back_to_expected_count: int = 0  # times it went back there (at most ``params.back_to_expected_max``)
    _doubted: list = field(default_factory=list)  # (x, y, until) of places it could not align on
    _failed: list = field(default_factory=list)  # (x, y, until) of every failed align, lidar or not
    _lidar_saw_body: bool = False  # while aligning, a sighting was ranged by the lidar
    # [s] aligning and facing since it last drove to a spot, moved to search or stood ready: the align timeout
    # counts this, across the turns and short searches in between (a false box that comes and goes, or two boxes
    # taken in turn, handed it from aligning to facing and back for 200 s, every stretch shorter than the
    # timeout: development seed depot 485)
    _align_spent: float = 0.0
    _last_now: float | None = None  # [s] the previous step's time

    @classmethod
    def on_map(cls, occupancy, params: RendezvousParams | None = None,
               approach_params: GestureApproachParams | None = None) -> Rendezvous:
        """A rendezvous planner for the messenger on ``occupancy`` (a :class:`shared.maps.OccupancyMap`)."""
        nav = Navigator(occupancy, NavParams(limits=MESSENGER_LIMITS))
        p = params or RendezvousParams()
        ap = approach_params or GestureApproachParams(standoff_m=p.standoff_m)
        return cls(navigator=nav, params=p, approach_params=ap)

    # ------------------------------------------------------------------ helpers
    def _enter(self, mode: str, now: float) -> None:
        self.mode, self._mode_since = mode, now
        if mode == "turning":
            self._turned_rad, self._last_yaw = 0.0, None
        if mode in ("driving", "moving", "done"):
            self._align_spent = 0.0
        if mode == "aligning":
            self._approach = Approach(self.approach_params)
            if self._align_spent == 0.0:  # a fresh alignment, not one resumed after a turn
                self._lidar_saw_body = False

    def _elsewhere(self, now: float) -> str:
        """After a sighting came to nothing: back to where it sent the package robot, or else search; says which."""
        if self._back_to_expected(now):
            x, y = self.expected_xy
            return f"looking where it sent it ({x:.2f}, {y:.2f})"
        return "searching" if self.mode == "turning" else "searching elsewhere"

    def _back_to_expected(self, now: float) -> bool:
        """Where a sighting came to nothing: go back to where it sent the package robot, if it has not looked
        there yet. True if it does (``package_xy`` is that place again, and a spot in front of it is chosen)."""
        if (self.expected_xy is None or self._expected_looked or self._expecting
                or self._back_to_expected_count >= self.params.back_to_expected_max):
            return False
        self._back_to_expected_count += 1
        self.package_xy, self._expecting, self._spot_for, self.spot = self.expected_xy, True, None, None
        self._sightings = []
        self.navigator.clear()
        self._enter("driving", now)
        return True

    def people(self) -> list[tuple[float, float]]:
        """Where it saw people lately [m]."""
        return [(x, y) for x, y, _ in self._people.values()]

    def _discs(self) -> list[Disc]:
        """People and the package robot where it believes them, and its scan's returns off the map (replans go
        round them, as DWA does)."""
        discs = [Disc(x, y, self.params.person_radius_m) for x, y in self.people()]
        discs += [Disc(float(x), float(y), self.params.scan_point_radius_m) for x, y in self._scan_points]
        return discs + ([] if self.package_xy is None else [Disc(*self.package_xy, self.params.package_radius_m)])

    def _dynamic(self) -> np.ndarray | None:
        discs = self._discs()
        return np.array([[d.x, d.y, d.radius_m] for d in discs]) if discs else None

    def _toward(self) -> tuple[float, float] | None:
        """With ``follows_person``: where it last saw a person near the package robot (within
        ``person_near_package_m``), over the last ``followed_memory_s``: the one it follows, who gave the messenger
        its command and waits there; the messenger, turned to the package robot, has her out of view."""
        if not self.follows_person:
            return None
        reach = self.params.person_near_package_m
        near = [v for v in self._waiting.values() if math.dist(v[:2], self.package_xy) <= reach]
        return max(near, key=lambda v: v[2])[:2] if near else None

    def _spots(self, pose: DWAState):
        return gesture_spots(self.navigator.static, self.package_xy, (pose.x, pose.y), self.params, self.people(),
                             self._toward())

    def _choose_spot(self, pose: DWAState, now: float) -> str | None:
        """Plan to the best reachable gesture spot; None on success, else why not."""
        tried = 0
        for spot in self._spots(pose):
            tried += 1
            if self.navigator.set_goal(spot, pose, now, self._discs()).ok:
                self.spot, self._spot_for = spot, self.package_xy
                return None
            if tried >= 12:  # each try is an A* plan; the nearest dozen is plenty
                break
        self.spot = None
        return (f"no reachable spot {self.params.standoff_m:.1f} m from the package robot at "
                f"({self.package_xy[0]:.2f}, {self.package_xy[1]:.2f}) with room to draw and a clear view")

    def _search_target(self, pose: DWAState, now: float) -> bool:
        """Plan a search move to the reachable place farthest from where it searched; False if none."""
        static = self.navigator.static
        visited = self._searched + [(pose.x, pose.y)]
        origin = self._search_from or (pose.x, pose.y)
        candidates = []
        for k in range(12):
            a = pose.yaw + k * math.pi / 6
            xy = (pose.x + self.params.search_move_m * math.cos(a), pose.y + self.params.search_move_m * math.sin(a))
            if not static.is_blocked_world(*xy):
                # new ground first, but within the search's radius while there is any
                outside = math.dist(xy, origin) > self.params.search_radius_m
                candidates.append((not outside, min(math.dist(xy, v) for v in visited), xy))
        for *_, xy in sorted(candidates, reverse=True):
            if self.navigator.set_goal(xy, pose, now).ok:
                return True
        return False

    def _drive(self, pose: DWAState, now: float):
        return self.navigator.step(pose, now, self._dynamic(), self._discs())

    # ------------------------------------------------------------------ the step
    def free_range(self, pose: tuple[float, float, float], bearing_rad: float, range_m: float) -> float | None:
        """The range [m] at which a sighting ranged ``range_m`` stands free, or None: the box's range itself
        when it is, else the farthest one up to ``pull_back_m`` nearer.

        Free: its centre and its near face (where the lidar's beams or the box ranged it) are at least
        ``sighting_clear_m`` from any wall and on the map, with no wall on the line to the face. On a wall, they
        ranged the wall, and a box there is a false detection of the wall; a wall between this robot and the
        face: a box ranged behind a wall (the wall seen as a robot); neither is ever pulled back. A free face
        whose centre would lie in the furniture the package robot was parked against (its box reads 0.4-0.7 m
        long there: development seeds 443 and 331) is taken back along the bearing to where it can stand.
        """
        p = self.params
        static = self.navigator.static

        def face_free(r: float) -> bool:
            face = sighting_on_map(pose, bearing_rad, max(0.0, r - p.package_face_m))
            return (float(static.clearance_at(*face)) >= p.sighting_clear_m
                    and line_is_clear(static, (pose[0], pose[1]), face, p.sight_through_m))

        if not face_free(range_m):
            return None  # what was ranged is a wall (or behind one): never pulled off it
        steps = int(p.pull_back_m / p.pull_back_step_m + 1e-9)
        for i in range(steps + 1):
            r = range_m - i * p.pull_back_step_m
            if r - p.package_face_m <= 0.0:
                break
            clear = float(static.clearance_at(*sighting_on_map(pose, bearing_rad, r)))
            if i == 0 and clear >= p.sighting_clear_m or i > 0 and clear >= p.stand_clear_m and face_free(r):
                return r
        return None

    def remembered_people(self) -> list[tuple[float, float]]:
        """Where it saw people [m] over the last ``followed_memory_s`` (the human whose command it carries out
        among them), the latest first."""
        return [v[:2] for v in sorted(self._waiting.values(), key=lambda v: -v[2])]

    def on_person(self, xy: tuple[float, float]) -> bool:
        """Whether a package robot's sighting at ``xy`` [m] is a person it saw lately (``person_box_apart_m``)."""
        return any(math.dist(xy, h) < self.params.person_box_apart_m for h in self.people())

    def behind_person(self, xy: tuple[float, float], sighting: tuple[float, float]) -> bool:
        """Whether a person it saw lately stands on the line of sight from ``xy`` to a sighting at ``sighting`` [m]
        (within ``person_sight_m``), more than ``person_box_apart_m`` nearer: the box is hers, or she hides it.

        A person beside the messenger boxed as a package robot is ranged by the robot's height from a box the
        image cuts, metres beyond her (development seed depot 471: she stood 1.4 m away, the box put a package
        robot at 4.8 m, and the messenger drove off to draw for it)."""
        d = math.dist(xy, sighting)
        return any(segment_distance(h, xy, sighting) < self.params.person_sight_m
                   and math.dist(xy, h) < d - self.params.person_box_apart_m for h in self.people())

    def saw_person(self, x: float, y: float, now: float) -> None:
        """A person stands at (x, y) [m] at ``now`` [s] (its detections; the one whose command it carries out)."""
        self._people[(round(2 * x), round(2 * y))] = (x, y, now)
        self._waiting[(round(2 * x), round(2 * y))] = (x, y, now)

    def doubted(self, xy: tuple[float, float], now: float) -> bool:
        """Whether ``xy`` [m] lies by a place it could not align on, lately (see ``RendezvousParams.doubt_s``)."""
        self._doubted = [d for d in self._doubted if now < d[2]]
        return any(math.dist(xy, d[:2]) <= self.params.doubt_radius_m for d in self._doubted)

    def failed_here(self, xy: tuple[float, float], now: float) -> int:
        """How many aligns by ``xy`` [m] failed lately, the lidar's or not (``RendezvousParams.doubt_failures``)."""
        self._failed = [d for d in self._failed if now < d[2]]
        return sum(math.dist(xy, d[:2]) <= self.params.doubt_radius_m for d in self._failed)

    def step(self, pose: tuple[float, float, float, float, float], bearing_rad: float | None,
             range_m: float | None, now: float, people=(), lidar_ranged: bool = False,
             obstacles=None) -> RendezvousStep:
        """One control step.

        Parameters
        ----------
        pose : tuple
            The messenger's map pose and speeds (x [m], y [m], yaw [rad], v [m/s], w [rad/s]).
        bearing_rad, range_m : float or None
            The package robot's latest sighting (None: not seen now; range None: too near to range).
        now : float
            Time [s].
        people : sequence of (float, float)
            Where it sees people now, on the map [m].
        lidar_ranged : bool
            The range came from lidar beams that hit a body there (not from the box alone).
        obstacles : (N, 2) array or None
            Map points [m] of its scan's returns off the map's walls (services.plan.scan_obstacles): driving
            and searching, DWA keeps clear of them. A robot it has lost sight of, or one too near for its
            camera, is still in its lidar (in a trial, searching, it had driven into the package robot).
        """
        p = self.params
        state = DWAState(*pose)
        if self._last_now is not None and self.mode in ("aligning", "facing"):
            self._align_spent += min(max(0.0, now - self._last_now), 0.5)  # [s] a step's worth; a late one capped
        self._last_now = now
        self._scan_points = np.zeros((0, 2)) if obstacles is None else np.asarray(obstacles, dtype=float).reshape(-1, 2)
        for x, y in people:
            self.saw_person(x, y, now)
        self._people = {k: v for k, v in self._people.items() if now - v[2] <= p.person_memory_s}
        self._waiting = {k: v for k, v in self._waiting.items() if now - v[2] <= p.followed_memory_s}
        seen = bearing_rad is not None and math.isfinite(bearing_rad)
        ignored = False  # the box seen is not the package robot
        if seen and range_m is not None and math.isfinite(range_m):
            free = self.free_range(pose[:3], bearing_rad, range_m)
            if free is not None:
                range_m = free  # ranged into the furniture behind it: it stands in front of that
            at = sighting_on_map(pose[:3], bearing_rad, range_m)
            plausible = (free is not None and (lidar_ranged or not self.doubted(at, now)) and not self.on_person(at)
                         and not self.behind_person(pose[:2], at) and self.failed_here(at, now) < p.doubt_failures)
            if plausible:
                self._sightings = [s for s in self._sightings if now - s[0] <= p.sightings_s] + [(now, *at)]
                xs, ys = np.array([s[1] for s in self._sightings]), np.array([s[2] for s in self._sightings])
                mx, my = float(np.median(xs)), float(np.median(ys))
                agree = np.hypot(xs - mx, ys - my) <= p.sightings_agree_m
                if agree.sum() >= p.sightings_needed:
                    self.package_xy = (float(xs[agree].mean()), float(ys[agree].mean()))
                    self._seen_at, self._expecting = now, False
            else:
                # not the package robot, in every mode: aligning on it would drive at a wall, and facing it would
                # hand it to aligning again
                ignored = True
            if (self.mode == "aligning" and self.package_xy is not None and not self._expecting
                    and now - self._seen_at <= p.lost_s and math.dist(at, self.package_xy) > p.align_agree_m):
                # a box far from where agreeing sightings put it just now: something else (when they have not
                # agreed for a while, the box approach goes by the box: what else it could go by)
                ignored = True
            seen = seen and not ignored
        if self._since is None:
            self._since = now
        if self.package_xy is None and self.expected_xy is not None and self.mode == "start":
            # first look where it was sent (the messenger's own command); the search follows if it is not there
            self.package_xy, self._expecting = self.expected_xy, True
        if self.mode == "done":
            return RendezvousStep(CmdVel(stamp=max(0.0, now)), True, "in front of the package robot")
        if self.mode == "aligning":
            self._lidar_saw_body = self._lidar_saw_body or (seen and lidar_ranged)
            # a box that is not the package robot: hold still (the approach would turn to look for it)
            cmd = CmdVel(stamp=max(0.0, now)) if ignored else self._approach.step(bearing_rad if seen else None,
                                                                                 range_m, now)
            if self._approach.done:
                self._enter("done", now)
                return RendezvousStep(cmd, True, "in front of the package robot, facing it")
            # the box approach drives a straight line (and backs off): checked like a DWA sample, never into a wall
            nav = self.navigator.params
            v, w, _ = safe_command(state, cmd.linear, cmd.angular, self.navigator.static, None, nav.limits, nav.dwa)
            cmd = CmdVel(linear=v, angular=w, stamp=cmd.stamp)
            if self._align_spent > p.align_timeout_s:
                self._spot_for, self.spot = None, None
                self._enter("driving", now)
                if self.package_xy is not None and not self._expecting:
                    self._failed.append((*self.package_xy, now + p.doubt_s))
                    if self.failed_here(self.package_xy, now) >= p.doubt_failures:
                        where = self.package_xy
                        self.package_xy, self._sightings = None, []
                        return RendezvousStep(CmdVel(stamp=max(0.0, now)), False,
                                              f"could not align on ({where[0]:.2f}, {where[1]:.2f}) "
                                              f"{p.doubt_failures} times: not the package robot, "
                                              + self._elsewhere(now))
                if self.package_xy is not None and not self._expecting and not self._lidar_saw_body:
                    # the lidar never hit a body there: doubted, and forgotten (not driven to again on the strength
                    # of its old sightings)
                    where = self.package_xy
                    self._doubted.append((*where, now + p.doubt_s))
                    self.package_xy, self._sightings = None, []
                    return RendezvousStep(CmdVel(stamp=max(0.0, now)), False,
                                          f"could not align in {p.align_timeout_s:.0f} s on ({where[0]:.2f}, "
                                          f"{where[1]:.2f}), where the lidar found no body: " + self._elsewhere(now))
                return RendezvousStep(CmdVel(stamp=max(0.0, now)), False,
                                      f"could not align in {p.align_timeout_s:.0f} s: choosing a spot again")
            if seen or now - self._seen_at < p.lost_s:
                rng = "too near to range" if range_m is None else f"{range_m:.2f} m"
                bearing = (f"{math.degrees(bearing_rad):+.1f} deg" if seen else
                           "not seen (a box that is not it ignored)" if ignored else "not seen")
                return RendezvousStep(cmd, False, f"aligning with the package robot: {rng}, {bearing}")
            self._enter("facing" if self.package_xy is not None else "turning", now)
        if self.package_xy is None or self.mode in ("turning", "moving") and not seen:
            return self._search(state, now)
        # it knows where the package robot is
        near = seen and range_m is not None and range_m <= p.direct_m
        if near:  # near enough to align from here if it stands by the spot it would drive to
            best = self.spot if self.mode == "driving" and self.spot is not None else next(self._spots(state), None)
            near = best is not None and math.dist(best, (state.x, state.y)) <= p.spot_near_m
        if near and line_is_clear(self.navigator.static, (state.x, state.y), self.package_xy, p.sight_clear_m,
                                  skip_end_m=p.package_radius_m):
            self.navigator.clear()
            self._enter("aligning", now)
            return self.step(pose, bearing_rad, range_m, now)
        if self.mode == "facing":
            return self._face(state, seen, now)
        moved = self._spot_for is None or math.dist(self._spot_for, self.package_xy) > p.respot_m
        if self.mode != "driving" or moved or self.navigator.goal is None:
            why = self._choose_spot(state, now)
            if why is not None:
                self._enter("facing", now)
                return RendezvousStep(CmdVel(stamp=max(0.0, now)), False, why + "; waiting for it to move")
            self._enter("driving", now)
        out = self._drive(state, now)
        if out.status == "arrived":
            self._enter("facing", now)
            return self._face(state, seen, now)
        if out.status == "unreachable":
            self.navigator.clear()
            self._spot_for = None
            return RendezvousStep(CmdVel(stamp=max(0.0, now)), False, f"gesture spot: {out.detail}; choosing again")
        sx, sy = self.spot
        where = "where it sent the package robot" if self._expecting else "the package robot"
        return RendezvousStep(CmdVel(linear=out.v, angular=out.w, emergency=out.brake, stamp=max(0.0, now)), False,
                              f"driving to the gesture spot ({sx:.2f}, {sy:.2f}) in front of {where} at "
                              f"({self.package_xy[0]:.2f}, {self.package_xy[1]:.2f}): {out.status}, {out.detail}")

    def _face(self, state: DWAState, seen: bool, now: float) -> RendezvousStep:
        """Turn towards where the package robot was last seen; not there after ``lost_s``: search."""
        p = self.params
        if seen:
            self._enter("aligning", now)
            return RendezvousStep(CmdVel(stamp=max(0.0, now)), False, "package robot in view: aligning")
        error = math.remainder(math.atan2(self.package_xy[1] - state.y, self.package_xy[0] - state.x) - state.yaw,
                               2 * math.pi)
        if abs(error) > p.face_tol_rad:
            self._mode_since = now
            w = max(-self.approach_params.max_angular_rad_s, min(self.approach_params.max_angular_rad_s, 1.5 * error))
            return RendezvousStep(CmdVel(angular=w, stamp=max(0.0, now)), False,
                                  f"turning to where the package robot was seen ({math.degrees(error):+.0f} deg)")
        if now - self._mode_since > p.lost_s:
            where, how = self.package_xy, "sent" if self._expecting else "seen"
            self._expected_looked = self._expected_looked or self._expecting
            self.package_xy, self._spot_for, self._expecting = None, None, False
            self._enter("turning", now)
            return RendezvousStep(CmdVel(stamp=max(0.0, now)), False,
                                  f"the package robot is not where it was {how} ({where[0]:.2f}, {where[1]:.2f}): "
                                  + self._elsewhere(now))
        return RendezvousStep(CmdVel(stamp=max(0.0, now)), False, "facing where the package robot was seen")

    def _search(self, state: DWAState, now: float) -> RendezvousStep:
        """Turn a full circle, then move somewhere new, and again; readable status, restarted after a timeout."""
        p = self.params
        if now - self._since > p.search_timeout_s:
            self._since, self._searched, self._search_from = now, [], (state.x, state.y)
            self._enter("turning", now)
            return RendezvousStep(CmdVel(stamp=max(0.0, now)), False,
                                  f"no package robot found in {p.search_timeout_s:.0f} s: searching again")
        if self.mode not in ("turning", "moving"):
            self._since, self._search_from = now, (state.x, state.y)
            self._enter("turning", now)
        if self.mode == "turning":
            if self._last_yaw is not None:
                self._turned_rad += abs(math.remainder(state.yaw - self._last_yaw, 2 * math.pi))
            self._last_yaw = state.yaw
            if self._turned_rad < 2 * math.pi:
                return RendezvousStep(CmdVel(angular=p.search_rate_rad_s, stamp=max(0.0, now)), False,
                                      f"searching for the package robot: turning "
                                      f"({math.degrees(self._turned_rad):.0f} of 360 deg), {now - self._since:.0f} s")
            self._searched.append((state.x, state.y))
            if not self._search_target(state, now):
                self._enter("turning", now)
                return RendezvousStep(CmdVel(stamp=max(0.0, now)), False,
                                      "searching for the package robot: nowhere reachable to move to; turning again")
            self._enter("moving", now)
        out = self._drive(state, now)
        if out.status in ("arrived", "unreachable", "idle"):
            self.navigator.clear()
            self._enter("turning", now)
        return RendezvousStep(CmdVel(linear=out.v, angular=out.w, emergency=out.brake, stamp=max(0.0, now)), False,
                              f"searching for the package robot: moving to look elsewhere ({out.detail}), "
                              f"{now - self._since:.0f} s")
