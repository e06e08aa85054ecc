"""Costmaps for planning: map obstacles inflated by the robot's radius.

A :class:`Costmap` is built once from a :class:`shared.maps.OccupancyMap`
(the shared ROS map_server loader) and optional dynamic obstacles (tracked
robots and people, as discs). It holds

* ``lethal``: cells that are obstacles themselves (map obstacles, unknown
  cells when ``unknown_is_occupied``, and the rasterised dynamic discs);
* ``clearance_m``: for every cell, the distance [m] from its centre to the
  nearest lethal cell's edge (0 inside an obstacle), from one vectorised
  ``cv2.distanceTransform``;
* ``blocked``: cells a robot of radius ``robot_radius_m`` cannot have its
  centre in, i.e. ``clearance_m < robot_radius_m + safety_margin_m``.

The clearance is measured centre-to-centre minus half a cell, which is exact
for obstacles straight along a row or column and at most 0.21 cells
optimistic along a diagonal.

Examples
--------
>>> import numpy as np
>>> from shared.maps import OccupancyMap
>>> grid = np.zeros((5, 9), dtype=np.int8); grid[:, 4] = 100
>>> cm = build_costmap(OccupancyMap(grid, resolution=0.1), CostmapParams(robot_radius_m=0.1))
>>> cm.blocked[2].astype(int).tolist()
[0, 0, 0, 1, 1, 1, 0, 0, 0]
>>> round(float(cm.clearance_m[2, 1]), 3)
0.25
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from shared.maps import OccupancyMap


@dataclass(frozen=True)
class CostmapParams:
    """How a costmap is built."""

    robot_radius_m: float = 0.18  # [m] radius of the robot's footprint circle
    safety_margin_m: float = 0.02  # [m] extra clearance added to the radius
    unknown_is_occupied: bool = True  # unknown (-1) cells count as obstacles

    def __post_init__(self) -> None:
        if not (math.isfinite(self.robot_radius_m) and self.robot_radius_m >= 0):
            raise ValueError(f"robot_radius_m must be a finite number >= 0, got {self.robot_radius_m}")
        if not (math.isfinite(self.safety_margin_m) and self.safety_margin_m >= 0):
            raise ValueError(f"safety_margin_m must be a finite number >= 0, got {self.safety_margin_m}")

    @property
    def inflation_m(self) -> float:
        """Clearance [m] a cell needs for the robot's centre to be there."""
        return self.robot_radius_m + self.safety_margin_m


@dataclass(frozen=True)
class Disc:
    """A dynamic obstacle: a tracked robot or person, as a disc in the map frame."""

    x: float  # [m]
    y: float  # [m]
    radius_m: float  # [m] the obstacle's own radius (without the robot's)


@dataclass
class Costmap:
    """An inflated occupancy grid on the same cells as its source map (row 0 at ``origin_y``)."""

    lethal: np.ndarray  # bool (rows, cols): obstacle cells
    blocked: np.ndarray  # bool (rows, cols): cells the robot's centre must not enter
    clearance_m: np.ndarray  # float32 (rows, cols) [m] distance from cell centre to the nearest obstacle
    resolution: float  # [m/cell]
    origin_x: float = 0.0  # [m]
    origin_y: float = 0.0  # [m]
    params: CostmapParams = field(default_factory=CostmapParams)
    _components: np.ndarray | None = field(default=None, repr=False, compare=False)

    def components(self) -> np.ndarray:
        """Labels (int32, rows x cols) of the 8-connected free regions; 0 on blocked cells. Cached.

        8-connectivity here lets diagonals cut corners, so two cells with
        different labels are certainly not joined by any planner path.
        """
        if self._components is None:
            _, labels = cv2.connectedComponents((~self.blocked).astype(np.uint8), connectivity=8)
            self._components = labels.astype(np.int32)
        return self._components

    @property
    def rows(self) -> int:
        return int(self.lethal.shape[0])

    @property
    def cols(self) -> int:
        return int(self.lethal.shape[1])

    def world_to_cell(self, x: float, y: float) -> tuple[int, int]:
        """(row, col) of the cell containing world point (x, y) [m]; may be off the grid.

        Raises ValueError for non-finite coordinates.
        """
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ValueError(f"point ({x}, {y}) is not finite")
        return (int(math.floor((y - self.origin_y) / self.resolution)),
                int(math.floor((x - self.origin_x) / self.resolution)))

    def cell_to_world(self, row: int, col: int) -> tuple[float, float]:
        """World (x, y) [m] of a cell's centre."""
        return self.origin_x + (col + 0.5) * self.resolution, self.origin_y + (row + 0.5) * self.resolution

    def cells_to_world(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Cell centres as an (N, 2) array of world (x, y) [m]."""
        rows = np.asarray(rows, dtype=float)
        cols = np.asarray(cols, dtype=float)
        return np.stack([self.origin_x + (cols + 0.5) * self.resolution,
                         self.origin_y + (rows + 0.5) * self.resolution], axis=-1)

    def in_bounds(self, row: int, col: int) -> bool:
        return 0 <= row < self.rows and 0 <= col < self.cols

    def clearance_at(self, x, y) -> np.ndarray:
        """Clearance [m] at world points (vectorised, any shape). Off-map points get 0."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        with np.errstate(invalid="ignore"):
            col = np.floor((x - self.origin_x) / self.resolution)
            row = np.floor((y - self.origin_y) / self.resolution)
        inside = (row >= 0) & (row < self.rows) & (col >= 0) & (col < self.cols)
        r = np.where(inside, row, 0).astype(np.intp)
        c = np.where(inside, col, 0).astype(np.intp)
        return np.where(inside, self.clearance_m[r, c], 0.0)

    def is_blocked_world(self, x: float, y: float) -> bool:
        """True if the robot's centre cannot be at (x, y) [m] (off map counts as blocked)."""
        row, col = self.world_to_cell(x, y)
        return not self.in_bounds(row, col) or bool(self.blocked[row, col])


def rasterise_discs(shape: tuple[int, int], resolution: float, origin_x: float, origin_y: float,
                    discs: list[Disc] | tuple[Disc, ...]) -> np.ndarray:
    """Boolean mask of cells whose centre lies inside any of ``discs``.

    Each disc only touches its own bounding box of cells, so the cost is
    proportional to the discs' area, not the map's.
    """
    rows, cols = shape
    mask = np.zeros(shape, dtype=bool)
    for disc in discs:
        if not (math.isfinite(disc.x) and math.isfinite(disc.y) and math.isfinite(disc.radius_m)) or disc.radius_m < 0:
            raise ValueError(f"bad dynamic obstacle {disc}")
        r_cells = disc.radius_m / resolution
        cc = (disc.x - origin_x) / resolution - 0.5  # disc centre in cell-index units
        rc = (disc.y - origin_y) / resolution - 0.5
        r0, r1 = max(int(math.floor(rc - r_cells)), 0), min(int(math.ceil(rc + r_cells)) + 1, rows)
        c0, c1 = max(int(math.floor(cc - r_cells)), 0), min(int(math.ceil(cc + r_cells)) + 1, cols)
        if r0 >= r1 or c0 >= c1:
            continue
        rr, cc_grid = np.ogrid[r0:r1, c0:c1]
        mask[r0:r1, c0:c1] |= (rr - rc) ** 2 + (cc_grid - cc) ** 2 <= r_cells**2
    return mask


def build_costmap(occupancy: OccupancyMap, params: CostmapParams | None = None,
                  dynamic: list[Disc] | tuple[Disc, ...] = ()) -> Costmap:
    """Inflate a map's obstacles (and dynamic discs) by the robot's radius.

    Parameters
    ----------
    occupancy : OccupancyMap
        The map, as loaded by :func:`shared.maps.load_map`.
    params : CostmapParams
        Robot radius [m], safety margin [m], treatment of unknown cells.
    dynamic : sequence of Disc
        Tracked robots and people in the map frame; each disc is rasterised
        as an obstacle before inflation.

    Returns
    -------
    Costmap
    """
    params = params or CostmapParams()
    if occupancy.origin_yaw != 0.0:
        raise ValueError(f"{occupancy.source or 'map'}: rotated maps (origin yaw {occupancy.origin_yaw}) "
                         "are not supported")
    lethal = occupancy.occupied_mask(unknown_is_occupied=params.unknown_is_occupied)
    if dynamic:
        lethal = lethal | rasterise_discs(lethal.shape, occupancy.resolution, occupancy.origin_x,
                                          occupancy.origin_y, dynamic)
    free_u8 = np.where(lethal, 0, 255).astype(np.uint8)
    if lethal.any():
        # Exact Euclidean distance [cells] from each free cell centre to the nearest obstacle centre.
        dist_cells = cv2.distanceTransform(free_u8, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
        clearance = np.maximum(dist_cells - 0.5, 0.0) * occupancy.resolution
    else:
        clearance = np.full(lethal.shape, np.float32(np.inf), dtype=np.float32)
    clearance = clearance.astype(np.float32)
    blocked = lethal | (clearance < params.inflation_m)
    return Costmap(lethal=lethal, blocked=blocked, clearance_m=clearance, resolution=float(occupancy.resolution),
                   origin_x=float(occupancy.origin_x), origin_y=float(occupancy.origin_y), params=params)


def occupancy_from_polygons(polygons, x_min: float, y_min: float, x_max: float, y_max: float,
                            resolution: float = 0.05, source: str = "") -> OccupancyMap:
    """Rasterise obstacle footprints (each an (N, 2) polygon [m], map frame) into an OccupancyMap.

    A cell is occupied when its centre lies inside a polygon (matplotlib's
    point-in-polygon, vectorised over the polygon's bounding box of cells);
    a polygon too thin to contain any centre still occupies the cell of its
    centroid. The rest is free.

    >>> m = occupancy_from_polygons([np.array([[1.0, 1.0], [2.0, 1.0], [2.0, 1.5], [1.0, 1.5]])], 0, 0, 3, 2, 0.5)
    >>> m.grid.tolist()
    [[0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0], [0, 0, 100, 100, 0, 0], [0, 0, 0, 0, 0, 0]]
    """
    from matplotlib.path import Path as PolygonPath

    if not (resolution > 0 and x_max > x_min and y_max > y_min):
        raise ValueError("occupancy_from_polygons: need resolution > 0 and a non-empty extent")
    cols = int(math.ceil((x_max - x_min) / resolution - 1e-9))
    rows = int(math.ceil((y_max - y_min) / resolution - 1e-9))
    mask = np.zeros((rows, cols), dtype=bool)
    for poly in polygons:
        pts = np.asarray(poly, dtype=float)
        c0 = max(int(math.floor((pts[:, 0].min() - x_min) / resolution)), 0)
        c1 = min(int(math.ceil((pts[:, 0].max() - x_min) / resolution)), cols)
        r0 = max(int(math.floor((pts[:, 1].min() - y_min) / resolution)), 0)
        r1 = min(int(math.ceil((pts[:, 1].max() - y_min) / resolution)), rows)
        if c0 >= c1 or r0 >= r1:
            continue
        rr, cc = np.mgrid[r0:r1, c0:c1]
        centres = np.stack([x_min + (cc.ravel() + 0.5) * resolution, y_min + (rr.ravel() + 0.5) * resolution], axis=1)
        inside = PolygonPath(pts).contains_points(centres).reshape(rr.shape)
        if not inside.any():
            cx, cy = pts.mean(axis=0)
            r, c = int((cy - y_min) // resolution), int((cx - x_min) // resolution)
            if 0 <= r < rows and 0 <= c < cols:
                mask[r, c] = True
        mask[r0:r1, c0:c1] |= inside
    grid = np.where(mask, 100, 0).astype(np.int8)
    return OccupancyMap(grid=grid, resolution=float(resolution), origin_x=float(x_min), origin_y=float(y_min),
                        source=source)
