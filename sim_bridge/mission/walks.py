"""Where the human can stand and walk, and what a robot's camera can see of her: pure functions of the static
world and of the poses given (no judge, no zenoh).

The judge plays the human; these functions choose her walks. A spot is *free* when it is inside the map, away
from every solid box (the :class:`Clearance` field, built once from the static world) and from the robots; a
*clear walk* is a straight line of free spots that keeps away from the robots; a robot *sees* her when the other
robot does not stand on the line between them. Coordinates are map-frame metres and may be negative: a map may
have any origin.

Examples
--------
A 6 m x 4 m room whose origin is at (-3, -2), with a 1 m box in its middle and a robot at (-2, -1):

>>> from sim_bridge.static import Box3D, StaticWorld
>>> room = StaticWorld([Box3D(0.0, 0.0, 1.0, 1.0)], -3.0, -2.0, 3.0, 2.0)
>>> field = clearance_field(room)
>>> round(field.at(-1.5, 0.0), 1)  # [m] to the box's west face
1.0
>>> is_free(0.0, 0.0, room, field), is_free(-1.5, 0.0, room, field), is_free(-2.0, -1.2, room, field, [(-2.0, -1.0)])
(False, True, False)
>>> clear_walk((-2.0, 0.0), (2.0, 0.0), room, field), clear_walk((-2.0, 1.2), (2.0, 1.2), room, field)
(False, True)
>>> in_sight((-2.0, 0.0), (2.0, 0.0), blocker=(0.0, 0.1)), in_sight((-2.0, 0.0), (2.0, 0.0), blocker=(0.0, 1.0))
(False, True)
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

CLEARANCE_CELL_M = 0.05  # [m] cell of the wall-distance field (where the human can walk)
SPOT_CLEARANCE_M = 0.45  # [m] a free spot keeps this far from walls, boxes and the map's edge
SPOT_ROBOT_CLEARANCE_M = 0.9  # [m] a free spot keeps this far from every robot
WALK_ROBOT_CLEARANCE_M = 0.7  # [m] a clear walk passes no robot nearer than this
WALK_SAMPLE_M = 0.2  # [m] a walk is tested at points this far apart
SIGHT_CLEARANCE_M = 0.4  # [m] a robot this near the line of sight blocks it
# [m] either side of her, the camera's lines to her must miss every wall: her arms out sideways (the
# follow_messenger T) span 0.8 m each way, and a wall's edge that hides a hand hides the pose (development seed 411)
VIEW_HALF_WIDTH_M = 0.85
# [m] the same with her arms down or crossed (the stop, and standing to be followed): her shoulders and elbows
BODY_HALF_WIDTH_M = 0.3
# [m] the lines to her lie this far apart across her: a pole narrower than the gap between two lines would hide
# her arms unseen (depot development seed 516: two poles hid her stop between the lines 0.85 m apart)
VIEW_LINE_SPACING_M = 0.1
DETOUR_RADIUS_M = 1.6  # [m] a walk round a robot goes via a point this far beside it
DETOUR_BEARINGS_DEG = tuple(range(0, 360, 30))  # [deg] bearings of those points from the robot
OFF_LINE_DEG = 40.0  # [deg] a spot this far off the line between the robots keeps that line free...
OFF_LINE_BONUS = 3.0  # ...which is worth this many metres of walk
OFFSET_COST_PER_DEG = 0.2  # [m/deg] a spot off the robot's camera axis costs this much walk per degree
FOLLOW_WALK_STEPS_M = (3.0, 2.5, 2.0, 1.5)  # [m] how far she walks on to be followed, longest first
ROUTE_CELL_M = 0.1  # [m] cell of the grid her planned walks are searched on
# [m] a planned walk keeps this far from walls, a little more than a free spot, so that the straight legs
# between its corners (tested at WALK_SAMPLE_M) stay free though the grid only tests cell centres
ROUTE_WALL_CLEARANCE_M = SPOT_CLEARANCE_M + 0.05
ROUTE_START_SNAP_M = 1.0  # [m] she may first step this far straight to the nearest cell the grid lets her walk

XY = tuple[float, float]
Pose = tuple[float, float, float]  # x [m], y [m], yaw [rad]


@dataclass(frozen=True)
class Clearance:
    """Distance [m] from each cell to the nearest solid box; cell (row, col) covers
    ``x_min + col * cell_m .. + cell_m`` and ``y_min + row * cell_m .. + cell_m``."""

    grid: np.ndarray  # (rows, cols) [m]
    x_min: float  # [m]
    y_min: float  # [m]
    cell_m: float  # [m]

    def at(self, x: float, y: float) -> float:
        """Distance [m] from (x, y) to the nearest solid box; 0 outside the field."""
        col = math.floor((x - self.x_min) / self.cell_m)
        row = math.floor((y - self.y_min) / self.cell_m)
        rows, cols = self.grid.shape
        if not (0 <= row < rows and 0 <= col < cols):
            return 0.0
        return float(self.grid[row, col])

    def at_many(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """:meth:`at` for arrays of points [m]."""
        cols = np.floor((np.asarray(xs, float) - self.x_min) / self.cell_m).astype(int)
        rows = np.floor((np.asarray(ys, float) - self.y_min) / self.cell_m).astype(int)
        r, c = self.grid.shape
        inside = (rows >= 0) & (rows < r) & (cols >= 0) & (cols < c)
        out = np.zeros(cols.shape)
        out[inside] = self.grid[rows[inside], cols[inside]]
        return out


def clearance_field(static, cell_m: float = CLEARANCE_CELL_M) -> Clearance:
    """The wall-distance field of a static world, built once.

    A real map has thousands of boxes, too many to test one by one for every candidate walk.

    Parameters
    ----------
    static : sim_bridge.static.StaticWorld
        Its solid boxes are the obstacles; its bounds are the field's.
    cell_m : float
        Cell size [m].

    Returns
    -------
    Clearance
    """
    import cv2

    cols = int(math.ceil((static.x_max - static.x_min) / cell_m))
    rows = int(math.ceil((static.y_max - static.y_min) / cell_m))
    free = np.full((rows, cols), 255, dtype=np.uint8)
    for b in static.boxes:
        if b.is_solid:
            cells = np.round((b.footprint()[:, :2] - (static.x_min, static.y_min)) / cell_m).astype(np.int32)
            cv2.fillPoly(free, [cells], 0)
    grid = cv2.distanceTransform(free, cv2.DIST_L2, 5) * cell_m
    return Clearance(grid, float(static.x_min), float(static.y_min), cell_m)


def is_free(x: float, y: float, static, clearance: Clearance, robots: Iterable[Sequence[float]] = (),
            clearance_m: float = SPOT_CLEARANCE_M) -> bool:
    """Whether the human can stand at (x, y) [m].

    Parameters
    ----------
    x, y : float
        The spot [m].
    static : sim_bridge.static.StaticWorld
        Its bounds: the spot keeps ``clearance_m`` inside them.
    clearance : Clearance
        The static world's wall-distance field: the spot keeps more than ``clearance_m`` from every solid box.
    robots : iterable of (x, y, ...)
        Where the robots are [m]: the spot keeps :data:`SPOT_ROBOT_CLEARANCE_M` from each.
    clearance_m : float
        [m]
    """
    st = static
    if not (st.x_min + clearance_m < x < st.x_max - clearance_m
            and st.y_min + clearance_m < y < st.y_max - clearance_m):
        return False
    if clearance.at(x, y) <= clearance_m:
        return False
    return all(math.hypot(p[0] - x, p[1] - y) >= SPOT_ROBOT_CLEARANCE_M for p in robots)


def clear_walk(start: Sequence[float], end: Sequence[float], static, clearance: Clearance,
               robots: Iterable[Sequence[float]] = (), robot_clearance_m: float = WALK_ROBOT_CLEARANCE_M) -> bool:
    """Whether a straight walk from ``start`` to ``end`` (x, y [m]) keeps clear of walls and of the robots.

    Every point :data:`WALK_SAMPLE_M` along it is free (:func:`is_free`, robots aside) and at least
    ``robot_clearance_m`` [m] from each robot in ``robots`` (x, y, ...).
    """
    robots = list(robots)
    (x0, y0), (x1, y1) = start[:2], end[:2]
    length = math.hypot(x1 - x0, y1 - y0)
    for s in np.linspace(0.0, 1.0, max(2, int(length / WALK_SAMPLE_M) + 1)):
        x, y = x0 + s * (x1 - x0), y0 + s * (y1 - y0)
        if not is_free(x, y, static, clearance):
            return False
        if any(math.hypot(p[0] - x, p[1] - y) < robot_clearance_m for p in robots):
            return False
    return True


def in_sight(viewer: Sequence[float], target: Sequence[float], blocker: Sequence[float] | None) -> bool:
    """Whether ``blocker`` (x, y, ... [m]; None: nobody) stays off the line of sight from ``viewer`` to ``target``.

    It blocks when it stands within :data:`SIGHT_CLEARANCE_M` of the segment between them.
    """
    if blocker is None:
        return True
    (mx, my), (x, y) = viewer[:2], target[:2]
    dx, dy = x - mx, y - my
    s = max(0.0, min(1.0, ((blocker[0] - mx) * dx + (blocker[1] - my) * dy) / (dx * dx + dy * dy)))
    return math.hypot(mx + s * dx - blocker[0], my + s * dy - blocker[1]) > SIGHT_CLEARANCE_M


def body_in_view(viewer: Sequence[float], target: Sequence[float], clearance: Clearance,
                 half_width_m: float = VIEW_HALF_WIDTH_M) -> bool:
    """Whether no wall hides any of a person at ``target`` (x, y [m]) from a camera at ``viewer``: the lines
    from the camera to points across her, up to ``half_width_m`` either side across the line of sight and
    :data:`VIEW_LINE_SPACING_M` apart, cross no solid box (sampled every 5 cm, from 0.3 m out from the camera).

    >>> import numpy as np
    >>> grid = np.full((100, 100), 1.0); grid[60:, 60:65] = 0.0   # a wall piece x 3-3.25 m, y >= 3 m
    >>> field = Clearance(grid, 0.0, 0.0, 0.05)
    >>> body_in_view((2.5, 0.5), (2.5, 3.4), field)                # her right hand behind its edge
    False
    >>> body_in_view((1.0, 0.5), (1.0, 3.4), field)
    True
    >>> grid = np.full((100, 100), 1.0); grid[40:43, 22:25] = 0.0  # a 0.15 m pole 0.1 m beside the line to her
    >>> body_in_view((1.0, 0.5), (1.0, 3.4), Clearance(grid, 0.0, 0.0, 0.05))
    False
    >>> grid = np.full((100, 100), 1.0); grid[58:61, 30:33] = 0.0  # a pole just in front of her hand held out
    >>> field = Clearance(grid, 0.0, 0.0, 0.05)
    >>> body_in_view((1.0, 0.5), (1.0, 3.4), field), body_in_view((1.0, 0.5), (1.0, 3.4), field, BODY_HALF_WIDTH_M)
    (False, True)
    """
    (vx, vy), (tx, ty) = viewer[:2], target[:2]
    d = math.hypot(tx - vx, ty - vy)
    if d < 1e-6:
        return True
    nx, ny = -(ty - vy) / d, (tx - vx) / d  # across the line of sight
    n_side = math.ceil(half_width_m / VIEW_LINE_SPACING_M - 1e-9)
    sides = np.linspace(-half_width_m, half_width_m, 2 * n_side + 1)
    ex, ey = tx + sides * nx, ty + sides * ny  # (lines,) the ends of the lines, across her
    steps = np.arange(0.3, d + half_width_m, 0.05)  # [m] along each line (none is longer than this)
    lengths = np.hypot(ex - vx, ey - vy)
    s = steps[None, :] / lengths[:, None]
    keep = s <= 1.0
    xs, ys = vx + s * (ex - vx)[:, None], vy + s * (ey - vy)[:, None]
    return not bool(np.any(clearance.at_many(xs[keep], ys[keep]) <= 0.0))


class RouteField:
    """Every walk the human can plan from one spot: the shortest 8-connected walk on a :data:`ROUTE_CELL_M` grid
    of the map that keeps :data:`ROUTE_WALL_CLEARANCE_M` from walls and ``robot_clearance_m`` from each robot
    (scipy's Dijkstra, one search for every end), cut to the few corners a person would walk between.

    A straight walk is what she takes when one is clear; this is for a walk round shelves, poles and robots.

    Parameters
    ----------
    start : (x, y, ...)
        Where she stands [m].
    static, clearance
        The static world and its :func:`clearance_field`.
    robots : iterable of (x, y, ...)
        The robots she walks round [m].
    robot_clearance_m : float
        [m]
    """

    def __init__(self, start: Sequence[float], static, clearance: Clearance, robots: Iterable[Sequence[float]] = (),
                 robot_clearance_m: float = WALK_ROBOT_CLEARANCE_M) -> None:
        from scipy.sparse.csgraph import dijkstra

        from services.plan.astar import grid_graph

        self.static, self.clearance, self.robots = static, clearance, list(robots)
        self.robot_clearance_m = robot_clearance_m
        cell = ROUTE_CELL_M
        self.cols = max(1, int(math.ceil((static.x_max - static.x_min) / cell)))
        self.rows = max(1, int(math.ceil((static.y_max - static.y_min) / cell)))
        xs = static.x_min + (np.arange(self.cols) + 0.5) * cell
        ys = static.y_min + (np.arange(self.rows) + 0.5) * cell
        gx, gy = np.meshgrid(xs, ys)
        crow = np.clip(np.floor((gy - clearance.y_min) / clearance.cell_m).astype(int), 0, clearance.grid.shape[0] - 1)
        ccol = np.clip(np.floor((gx - clearance.x_min) / clearance.cell_m).astype(int), 0, clearance.grid.shape[1] - 1)
        margin = ROUTE_WALL_CLEARANCE_M
        blocked = ((clearance.grid[crow, ccol] <= margin) | (gx <= static.x_min + margin)
                   | (gx >= static.x_max - margin) | (gy <= static.y_min + margin) | (gy >= static.y_max - margin))
        for r in self.robots:
            blocked |= np.hypot(gx - r[0], gy - r[1]) < robot_clearance_m + cell
        self.blocked = blocked
        self.start = (float(start[0]), float(start[1]))
        first = self._nearest_free(self.start, ROUTE_START_SNAP_M)
        self.first = first
        if first is None:
            self.dist = self.pred = None
            return
        self.dist, self.pred = dijkstra(grid_graph(blocked), directed=True, indices=first[0] * self.cols + first[1],
                                        return_predecessors=True)

    def _cell(self, x: float, y: float) -> tuple[int, int]:
        return (math.floor((y - self.static.y_min) / ROUTE_CELL_M), math.floor((x - self.static.x_min) / ROUTE_CELL_M))

    def _centre(self, row: int, col: int) -> XY:
        return (self.static.x_min + (col + 0.5) * ROUTE_CELL_M, self.static.y_min + (row + 0.5) * ROUTE_CELL_M)

    def _nearest_free(self, xy: XY, within_m: float) -> tuple[int, int] | None:
        row, col = self._cell(*xy)
        reach = int(math.ceil(within_m / ROUTE_CELL_M))
        r0, r1 = max(row - reach, 0), min(row + reach + 1, self.rows)
        c0, c1 = max(col - reach, 0), min(col + reach + 1, self.cols)
        rr, cc = np.nonzero(~self.blocked[r0:r1, c0:c1])
        if rr.size == 0:
            return None
        d2 = (rr + r0 - row) ** 2 + (cc + c0 - col) ** 2
        k = int(np.argmin(d2))
        return (int(rr[k] + r0), int(cc[k] + c0)) if d2[k] <= reach**2 else None

    def route_to(self, end: Sequence[float]) -> tuple[list[XY], float] | None:
        """Her walk to ``end`` (x, y [m]): the corners in order, ``end`` last, and its length [m]; None when the
        grid has no walk there (``end`` must be a free spot: :func:`is_free`)."""
        if self.dist is None:
            return None
        row, col = self._cell(end[0], end[1])
        if not (0 <= row < self.rows and 0 <= col < self.cols):
            return None
        node = row * self.cols + col
        if not math.isfinite(self.dist[node]):
            return None
        cells = []
        while node >= 0:
            cells.append(self._centre(*divmod(int(node), self.cols)))
            node = int(self.pred[node])
        cells.reverse()
        points = [self.start] + cells[1:-1] + [(float(end[0]), float(end[1]))]
        route: list[XY] = []
        here = 0
        while here < len(points) - 1:
            # the furthest point a straight, clear walk reaches (at least the next one: the grid's own step)
            nxt = next((j for j in range(len(points) - 1, here + 1, -1)
                        if clear_walk(points[here], points[j], self.static, self.clearance, self.robots,
                                      self.robot_clearance_m)), here + 1)
            route.append(points[nxt])
            here = nxt
        legs = [self.start] + route
        return route, sum(math.dist(legs[i], legs[i + 1]) for i in range(len(route)))


@dataclass(frozen=True)
class HumanWalk:
    """A walk for the human: the waypoints (x, y [m]) in order, the last one where she stops, and the heading
    [rad] she turns to there."""

    route: list[XY]
    heading_rad: float


def walk_in_front_of(robot: Pose, other: Pose, human: Sequence[float], static, clearance: Clearance,
                     distances: Iterable[float], offsets_deg: Iterable[float], face_away: bool = False,
                     half_width_m: float = VIEW_HALF_WIDTH_M) -> HumanWalk | None:
    """The human's walk round both robots into ``robot``'s camera view, facing it (or facing away from it).

    Parameters
    ----------
    robot : (x, y, yaw)
        The robot that must see her [m, m, rad].
    other : (x, y, yaw)
        The other robot: it must not stand between them, and both robots are kept clear of.
    human : (x, y, ...)
        Where she stands now [m].
    static, clearance
        The static world and its :func:`clearance_field`.
    distances : iterable of float
        [m] from ``robot`` to the spots tried.
    offsets_deg : iterable of float
        [deg] bearings of the spots tried, from the robot's heading.
    face_away : bool
        Turn her back to the robot at the spot (to be followed) instead of facing it.
    half_width_m : float
        [m] how far either side of her must be in view (:func:`body_in_view`): :data:`VIEW_HALF_WIDTH_M` for a
        pose with her arms out, :data:`BODY_HALF_WIDTH_M` with them down or crossed.

    Returns
    -------
    HumanWalk or None
        The best spot's walk (a straight walk, one via a point :data:`DETOUR_RADIUS_M` beside ``robot``, or
        else one planned round everything in the way: :class:`RouteField`), scored by walk length plus
        :data:`OFFSET_COST_PER_DEG` per degree off the camera axis, less :data:`OFF_LINE_BONUS` for a spot out
        of the line between the robots (the other robot must keep seeing this one); None when no free spot in
        view can be walked to.
    """
    mx, my, myaw = robot[:3]
    hx, hy = human[0], human[1]
    robots = [robot, other]
    to_other = math.atan2(other[1] - my, other[0] - mx)
    offsets_deg = list(offsets_deg)
    best: tuple[float, list[XY]] | None = None
    planned: RouteField | None = None  # built only when no straight walk or detour reaches a spot
    for dist in distances:
        for offset_deg in offsets_deg:
            a = myaw + math.radians(offset_deg)
            x, y = mx + dist * math.cos(a), my + dist * math.sin(a)
            if (not is_free(x, y, static, clearance, robots) or not in_sight((mx, my), (x, y), blocker=other)
                    or not body_in_view((mx, my), (x, y), clearance, half_width_m)):
                continue
            routes = [[(x, y)]] + [[(mx + DETOUR_RADIUS_M * math.cos(b), my + DETOUR_RADIUS_M * math.sin(b)), (x, y)]
                                   for b in np.radians(DETOUR_BEARINGS_DEG)]
            found = None
            for route in routes:
                legs = [(hx, hy)] + route
                if all(clear_walk(legs[i], legs[i + 1], static, clearance, robots) for i in range(len(route))):
                    found = (route, sum(math.dist(legs[i], legs[i + 1]) for i in range(len(route))))
                    break
            if found is None:
                planned = planned or RouteField((hx, hy), static, clearance, robots)
                found = planned.route_to((x, y))
            if found is None:
                continue
            route, walk = found
            off_line = abs(math.remainder(a - to_other, 2 * math.pi))
            score = (walk + OFFSET_COST_PER_DEG * abs(offset_deg)
                     - (OFF_LINE_BONUS if off_line > math.radians(OFF_LINE_DEG) else 0.0))
            if best is None or score < best[0]:
                best = (score, route)
    if best is None:
        return None
    route = best[1]
    x, y = route[-1]
    facing = math.atan2(my - y, mx - x)
    return HumanWalk(route, facing + math.pi if face_away else facing)


def follow_human_target(human: Pose, static, clearance: Clearance, robots: Iterable[Sequence[float]],
                        fallback: XY, follower: Sequence[float] | None = None, far_m: float = 0.0) -> XY:
    """Where the human walks on to be followed: straight ahead, away from the robot behind her, as far as
    the room lets her (the longest clear walk of :data:`FOLLOW_WALK_STEPS_M`), else turning 30, 60 or 90 deg
    either way; ``fallback`` (the mission's ``walk_to``) when none is clear.

    Parameters
    ----------
    human : (x, y, heading)
        Where she stands and faces [m, m, rad].
    static, clearance
        The static world and its :func:`clearance_field`.
    robots : iterable of (x, y, ...)
        The robots, which the walk keeps clear of [m].
    fallback : (x, y)
        [m]
    follower, far_m : (x, y, ...), float
        The robot that is to follow her, and how far from it [m] her walk should end so that it must follow:
        the first clear walk that ends that far from it, else the clear walk that ends farthest from it (a
        follower that keeps 4.5 m could otherwise stay put while she walks 2 m towards a wall).
    """
    hx, hy, heading = human[:3]
    robots = list(robots)
    best, best_d = None, -math.inf
    # straight ahead first, then turning a little more each time (a wall ahead: she walks along it)
    for turn_deg in (0, 30, -30, 60, -60, 90, -90):
        for step in FOLLOW_WALK_STEPS_M:
            a = heading + math.radians(turn_deg)
            cx, cy = hx + step * math.cos(a), hy + step * math.sin(a)
            if not clear_walk((hx, hy), (cx, cy), static, clearance, robots):
                continue
            if follower is None:
                return cx, cy
            d = math.hypot(cx - follower[0], cy - follower[1])
            if d >= far_m:
                return cx, cy
            if d > best_d:
                best, best_d = (cx, cy), d
            break  # the longest clear walk this way: a shorter one ends nearer the follower
    return best if best is not None else fallback


def arm_offset_rad(shoulder: Sequence[float], wrist: Sequence[float], heading_rad: float) -> float:
    """Direction of the arm from ``shoulder`` to ``wrist`` (map x, y [m]) relative to ``heading_rad``, in [-pi, pi].

    >>> round(math.degrees(arm_offset_rad((0.0, 0.0), (-0.6, 0.0), math.pi / 2)), 1)  # facing +y, pointing left
    90.0
    >>> round(math.degrees(arm_offset_rad((1.0, 1.0), (1.5, 1.5), 0.0)), 1)
    45.0
    """
    direction = math.atan2(wrist[1] - shoulder[1], wrist[0] - shoulder[0])
    return math.atan2(math.sin(direction - heading_rad), math.cos(direction - heading_rad))


@dataclass(frozen=True)
class PointingArm:
    """A pointing pose as the person knows her own body: the arm's direction and where it starts.

    ``offset_rad``: the arm's direction (shoulder -> wrist) relative to her heading; ``shoulder_fwd_m`` and
    ``shoulder_left_m``: the shoulder relative to her position, in her frame [m]. She aims the arm's line,
    which starts at the shoulder, not at her centre: for a target a metre away the shoulder's 0.2 m lies
    several degrees off.
    """

    offset_rad: float = 0.0
    shoulder_fwd_m: float = 0.0
    shoulder_left_m: float = 0.0

    def heading_to_aim(self, x: float, y: float, target: Sequence[float]) -> float:
        """Her heading [rad] at (x, y) [m] that puts the arm's line through ``target`` (x, y) [m].

        >>> arm = PointingArm(offset_rad=-math.pi / 2, shoulder_left_m=-0.2)  # right arm straight sideways
        >>> round(math.degrees(arm.heading_to_aim(0.0, 0.0, (0.0, -1.0))), 1)  # target on her right: face +x
        0.0
        >>> arm = PointingArm(offset_rad=0.0, shoulder_left_m=-0.2)  # arm straight ahead from the right shoulder
        >>> round(math.degrees(arm.heading_to_aim(0.0, 0.0, (1.0, 0.0))), 1)  # turns a little left of it
        11.5
        """
        heading = math.atan2(target[1] - y, target[0] - x) - self.offset_rad
        for _ in range(8):  # fixed point: the shoulder moves as she turns
            c, s = math.cos(heading), math.sin(heading)
            sx = x + c * self.shoulder_fwd_m - s * self.shoulder_left_m
            sy = y + s * self.shoulder_fwd_m + c * self.shoulder_left_m
            heading = math.atan2(target[1] - sy, target[0] - sx) - self.offset_rad
        return math.atan2(math.sin(heading), math.cos(heading))


def pointing_arm(world, human: str, point_body: str) -> PointingArm:
    """The pointing pose ``point_body`` of ``human``, measured on a private copy of the world (``world`` is
    stepped 1 s with her in that pose; do not use it for anything else afterwards)."""
    world.command_human(human, body=point_body)
    world.step(1.0)
    lm = world.human_landmarks(human)
    shoulder, wrist = (11, 15) if "left" in point_body else (12, 16)  # BlazePose landmark indices
    x, y, heading = world.true_pose(human)
    dx, dy = lm[shoulder][0] - x, lm[shoulder][1] - y
    c, s = math.cos(heading), math.sin(heading)
    return PointingArm(arm_offset_rad(lm[shoulder], lm[wrist], heading), c * dx + s * dy, -s * dx + c * dy)


def pointing_arm_offset(world, human: str, point_body: str) -> float:
    """Where the pointing pose ``point_body`` aims, relative to the person's heading [rad] (:func:`pointing_arm`)."""
    return pointing_arm(world, human, point_body).offset_rad
