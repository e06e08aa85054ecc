"""Static geometry of a world: the built-in testbed, or boxes made from a ROS occupancy map.

Everything static is a list of :class:`Box3D`: a box standing on (or floating
above) the floor, given by its footprint centre, size and yaw in the map frame
and its vertical extent ``z0..z1`` [m]. Boxes whose bottom touches the floor
(``z0 <= 0.05``) are also physical obstacles; the others (shelves, a conveyor's
belt...) are only drawn.

The built-in testbed replicates the paper's industrial hall (section 4): a
15 m x 6 m room (map x from 0 to 15, y from 0 to 6) with a conveyor belt along
the north wall, a pick-to-light rack on the east end and a fixed manipulator
cell in the south-west corner. Named stations (:data:`TESTBED_STATIONS`) give
poses [m, m, rad] where robots or people usually stand.

Occupancy maps are converted by :func:`boxes_from_map`: occupied cells are
merged into row runs, and identical runs of consecutive rows into rectangles,
which keeps the box count low (a few thousand at most for a 600 x 300 map).

Examples
--------
>>> boxes = testbed_boxes()
>>> sorted({b.name.split(':')[0] for b in boxes})
['conveyor', 'manipulator', 'rack', 'wall']
>>> import numpy as np
>>> from shared.maps import OccupancyMap
>>> grid = np.zeros((4, 5), dtype=np.int8); grid[1:3, 1:4] = 100
>>> [(b.cx, b.cy, b.sx, b.sy) for b in boxes_from_map(OccupancyMap(grid, resolution=0.5))]
[(1.25, 1.0, 1.5, 1.0)]
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from shared.maps import OccupancyMap

HALL_LENGTH_M = 15.0
HALL_WIDTH_M = 6.0


@dataclass
class Box3D:
    """A static box: footprint centre (cx, cy) [m], size (sx, sy) [m], yaw [rad], height z0..z1 [m]."""

    cx: float
    cy: float
    sx: float
    sy: float
    z0: float = 0.0
    z1: float = 2.0
    yaw: float = 0.0
    colour: tuple[int, int, int] = (150, 150, 150)  # RGB
    name: str = "box"
    solid: bool | None = None  # None: solid if it touches the floor

    @property
    def is_solid(self) -> bool:
        return self.z0 <= 0.05 if self.solid is None else self.solid

    def footprint(self) -> np.ndarray:
        """(4, 2) corners, counter-clockwise, map frame [m]."""
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        hx, hy = self.sx / 2.0, self.sy / 2.0
        local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
        rot = np.array([[c, -s], [s, c]])
        return local @ rot.T + np.array([self.cx, self.cy])


@dataclass
class StaticWorld:
    """Static boxes plus what the renderer and top view need to know about the floor."""

    boxes: list[Box3D]
    x_min: float
    y_min: float
    x_max: float
    y_max: float
    stations: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    occupancy: OccupancyMap | None = None
    wall_height_m: float = 2.0
    #: Optional (rows, cols) int32 grid of 1-based indices into ``boxes`` for map-derived walls (0 = free),
    #: at ``occupancy.resolution``; the renderer uses it for 2D visibility culling.
    box_index_grid: np.ndarray | None = None
    floor_markings: list[tuple[np.ndarray, tuple[int, int, int]]] = field(default_factory=list)


def _wall(name: str, x0: float, y0: float, x1: float, y1: float, h: float = 2.5) -> Box3D:
    return Box3D(cx=(x0 + x1) / 2, cy=(y0 + y1) / 2, sx=abs(x1 - x0), sy=abs(y1 - y0), z1=h,
                 colour=(196, 192, 180), name=f"wall:{name}")


TESTBED_STATIONS: dict[str, tuple[float, float, float]] = {
    "package_dock": (2.0, 3.0, 0.0),
    "messenger_dock": (4.5, 3.0, np.pi),
    "conveyor": (7.5, 4.4, np.pi / 2),
    "pick_to_light": (12.6, 3.0, 0.0),
    "manipulator": (3.2, 1.6, -np.pi / 2),
    "human_area": (9.0, 2.0, np.pi / 2),
    "centre": (7.5, 3.0, 0.0),
}


def testbed_boxes() -> list[Box3D]:
    """The built-in 15 m x 6 m hall with its conveyor, pick-to-light rack and manipulator cell."""
    t = 0.2
    L, W = HALL_LENGTH_M, HALL_WIDTH_M
    boxes = [
        _wall("south", -t, -t, L + t, 0.0),
        _wall("north", -t, W, L + t, W + t),
        _wall("west", -t, 0.0, 0.0, W),
        _wall("east", L, 0.0, L + t, W),
    ]
    # Conveyor belt along the north wall: frame, dark belt on top, legs' skirt.
    boxes += [
        Box3D(7.5, 5.3, 6.0, 0.7, 0.0, 0.72, colour=(70, 90, 120), name="conveyor:frame"),
        Box3D(7.5, 5.3, 6.0, 0.6, 0.72, 0.80, colour=(35, 35, 38), name="conveyor:belt"),
        Box3D(4.4, 5.3, 0.2, 0.9, 0.0, 1.1, colour=(230, 180, 30), name="conveyor:end_guard"),
        Box3D(10.6, 5.3, 0.2, 0.9, 0.0, 1.1, colour=(230, 180, 30), name="conveyor:end_guard"),
    ]
    # Pick-to-light rack at the east end: uprights, shelves and the light bar.
    rx, ry = 14.45, 3.0
    boxes += [
        Box3D(rx, ry - 1.25, 0.6, 0.08, 0.0, 2.0, colour=(40, 80, 160), name="rack:upright"),
        Box3D(rx, ry + 1.25, 0.6, 0.08, 0.0, 2.0, colour=(40, 80, 160), name="rack:upright"),
        Box3D(rx, ry, 0.6, 2.4, 0.0, 0.12, colour=(40, 80, 160), name="rack:base"),
    ]
    for k, z in enumerate((0.55, 1.05, 1.55)):
        boxes.append(Box3D(rx, ry, 0.6, 2.42, z, z + 0.05, colour=(170, 170, 175), name=f"rack:shelf{k}"))
        boxes.append(Box3D(rx - 0.31, ry, 0.03, 2.4, z + 0.05, z + 0.10, colour=(40, 220, 60), name=f"rack:lights{k}"))
        for j, yy in enumerate((-0.8, 0.0, 0.8)):
            boxes.append(Box3D(rx + 0.02, ry + yy, 0.4, 0.5, z + 0.05, z + 0.33,
                               colour=(150, 110, 70), name=f"rack:bin{k}{j}"))
    # Fixed manipulator cell in the south-west: pedestal, arm links, a low table.
    boxes += [
        Box3D(1.6, 1.0, 0.5, 0.5, 0.0, 0.75, colour=(90, 90, 95), name="manipulator:pedestal"),
        Box3D(1.6, 1.0, 0.25, 0.25, 0.75, 1.25, colour=(240, 120, 20), name="manipulator:link1"),
        Box3D(1.9, 1.0, 0.7, 0.18, 1.25, 1.42, colour=(240, 120, 20), name="manipulator:link2"),
        Box3D(2.28, 1.0, 0.12, 0.12, 0.95, 1.42, colour=(60, 60, 60), name="manipulator:tool"),
        Box3D(2.5, 1.0, 0.8, 1.2, 0.0, 0.7, colour=(120, 100, 80), name="manipulator:table"),
        Box3D(0.9, 2.1, 1.8, 0.06, 0.0, 1.0, colour=(230, 200, 40), name="manipulator:fence"),
    ]
    return boxes


def testbed_world() -> StaticWorld:
    """The built-in testbed as a :class:`StaticWorld` (with yellow lane markings on the floor)."""
    lanes = [
        (np.array([[0.5, 3.9], [14.0, 3.9], [14.0, 4.0], [0.5, 4.0]]), (225, 190, 40)),
        (np.array([[0.5, 2.2], [14.0, 2.2], [14.0, 2.3], [0.5, 2.3]]), (225, 190, 40)),
        (np.array([[5.0, 0.3], [5.1, 0.3], [5.1, 2.2], [5.0, 2.2]]), (225, 190, 40)),
    ]
    return StaticWorld(boxes=testbed_boxes(), x_min=-0.2, y_min=-0.2, x_max=HALL_LENGTH_M + 0.2,
                       y_max=HALL_WIDTH_M + 0.2, stations=dict(TESTBED_STATIONS), wall_height_m=2.5,
                       floor_markings=lanes)


def merged_rectangles(mask: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Cover a boolean grid with rectangles: runs per row, merged downwards when identical.

    Returns ``(row0, col0, rows, cols)`` tuples; row 0 is the grid's first row.
    """
    mask = np.asarray(mask, dtype=bool)
    rects: list[tuple[int, int, int, int]] = []
    open_runs: dict[tuple[int, int], int] = {}  # (col0, col1) -> starting row
    padded = np.zeros((mask.shape[0] + 1, mask.shape[1] + 2), dtype=np.int8)
    padded[:-1, 1:-1] = mask
    for r in range(padded.shape[0]):
        d = np.diff(padded[r])
        starts = np.flatnonzero(d == 1)
        ends = np.flatnonzero(d == -1)
        runs = set(zip(starts.tolist(), ends.tolist(), strict=True))
        for run in list(open_runs):
            if run not in runs:
                r0 = open_runs.pop(run)
                rects.append((r0, run[0], r - r0, run[1] - run[0]))
        for run in runs:
            open_runs.setdefault(run, r)
    return sorted(rects)


def boxes_from_map(occ: OccupancyMap, height_m: float = 2.0, unknown_is_occupied: bool = False,
                   colour: tuple[int, int, int] = (150, 150, 150), max_piece_m: float = 2.0) -> list[Box3D]:
    """Static boxes for the occupied cells of ``occ`` (merged rectangles cut into pieces of at
    most ``max_piece_m``), ``height_m`` tall."""
    mask = occ.occupied_mask(unknown_is_occupied=unknown_is_occupied)
    res = occ.resolution
    out = []
    rects = []
    step = max(1, int(round(max_piece_m / res)))
    for r0, c0, nr, nc in merged_rectangles(mask):  # long runs in pieces, so that culling stays local
        for cc in range(c0, c0 + nc, step):
            for rr in range(r0, r0 + nr, step):
                rects.append((rr, cc, min(step, r0 + nr - rr), min(step, c0 + nc - cc)))
    for k, (r0, c0, nr, nc) in enumerate(rects):
        # a little colour variation so that walls are not one flat slab
        shade = 0.93 + 0.14 * ((k * 2654435761) % 1000) / 1000.0
        col = tuple(int(min(255, v * shade)) for v in colour)
        out.append(Box3D(cx=occ.origin_x + (c0 + nc / 2.0) * res, cy=occ.origin_y + (r0 + nr / 2.0) * res,
                         sx=nc * res, sy=nr * res, z0=0.0, z1=height_m, colour=col, name=f"map:{k}"))
    return out


def map_world(occ: OccupancyMap, height_m: float = 2.0, unknown_is_occupied: bool = False,
              stations: dict[str, tuple[float, float, float]] | None = None) -> StaticWorld:
    """A :class:`StaticWorld` from an occupancy map, with the box index grid for culling."""
    boxes = boxes_from_map(occ, height_m=height_m, unknown_is_occupied=unknown_is_occupied)
    grid = np.zeros(occ.grid.shape, dtype=np.int32)
    res = occ.resolution
    for k, b in enumerate(boxes, start=1):
        c0 = int(round((b.cx - b.sx / 2 - occ.origin_x) / res))
        r0 = int(round((b.cy - b.sy / 2 - occ.origin_y) / res))
        grid[r0:r0 + int(round(b.sy / res)), c0:c0 + int(round(b.sx / res))] = k
    return StaticWorld(boxes=boxes, x_min=occ.origin_x, y_min=occ.origin_y, x_max=occ.origin_x + occ.width_m,
                       y_max=occ.origin_y + occ.height_m, stations=dict(stations or {}), occupancy=occ,
                       wall_height_m=height_m, box_index_grid=grid)
