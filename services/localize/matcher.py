"""Scan-to-map matching: where a planar scan fits the map best, near where odometry says the robot is.

A likelihood field (Thrun, Burgard and Fox, *Probabilistic Robotics*, section 6.4): every map cell holds
its distance to the nearest occupied cell (:func:`distance_field`); a scan's end points, placed with a
candidate pose, score the mean of ``exp(-d^2 / 2 sigma^2)`` over their distances d. :func:`match_scan`
searches a window round the odometry prior on a coarse grid of poses, then a fine one round the best, and
subtracts a small penalty for straying from the prior so that where the scan cannot tell (along a bare
corridor) the prior wins. Beams that hit what the map does not hold (the other robot, people) only lower the
score; a match is kept when enough beams fit well (:attr:`MatchParams.min_score`).

Examples
--------
>>> import numpy as np
>>> from shared.maps import OccupancyMap
>>> grid = np.zeros((80, 120), dtype=np.int8); grid[0, :] = grid[-1, :] = grid[:, 0] = grid[:, -1] = 100
>>> grid[30:50, 60:62] = 100                                   # a 6 x 4 m room with a pillar
>>> field = distance_field(OccupancyMap(grid, resolution=0.05))
>>> true = (2.0, 2.0, 0.3)
>>> pts = simulated_points(field, true)                        # what a scanner at the true pose sees
>>> m = match_scan(field, pts, prior=(2.1, 1.9, 0.3 + np.radians(2)))
>>> [round(v, 2) for v in m.pose], m.ok
([2.0, 2.0, 0.3], True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy import ndimage

from shared.maps import OccupancyMap

#: The field is sampled this many times finer than the map's cells (bilinear between their centres), so that a
#: lookup is one array read: four reads and a blend per point made a match several times slower (in-process
#: trial missions ran out of wall time); one read of a 4x grid reads within an eighth of a cell of the blend.
#: ``python -m sim_bridge.checks.scan_match`` prints the time per match.
FIELD_UPSAMPLE = 4
FIELD_MAX_CELLS = 16_000_000  # a bigger map gets a coarser sampling (64 MB of float32 at most)


@dataclass(frozen=True)
class DistanceField:
    """Signed distance [m] to the nearest wall surface, positive in free space and negative inside walls, on a
    grid finer than the map's (:func:`distance_field`)."""

    d: np.ndarray  # float32 (rows, cols) [m], signed
    resolution: float  # [m/cell] of ``d``
    origin_x: float  # [m]
    origin_y: float  # [m]

    def signed_at(self, x: np.ndarray, y: np.ndarray, off_map_m: float = 1.0) -> np.ndarray:
        """Signed distances at world points (any shape); ``off_map_m`` off the grid."""
        col = np.floor((np.asarray(x, dtype=float) - self.origin_x) / self.resolution).astype(np.intp)
        row = np.floor((np.asarray(y, dtype=float) - self.origin_y) / self.resolution).astype(np.intp)
        inside = (row >= 0) & (row < self.d.shape[0]) & (col >= 0) & (col < self.d.shape[1])
        return np.where(inside, self.d[np.where(inside, row, 0), np.where(inside, col, 0)], off_map_m)

    def at(self, x: np.ndarray, y: np.ndarray, off_map_m: float = 1.0) -> np.ndarray:
        """Distances [m] to the nearest wall surface at world points (any shape), inside a wall as outside."""
        return np.abs(self.signed_at(x, y, off_map_m))

    @cached_property
    def unsigned_padded(self) -> np.ndarray:
        """``|d|`` flattened, with a border of one cell reading 1 m (off the map) all round: a clipped index into it
        reads the off-map distance without a mask (:func:`_scores`)."""
        return np.pad(np.abs(self.d), 1, constant_values=1.0).ravel()


def distance_field(occupancy: OccupancyMap) -> DistanceField:
    """The map's likelihood field source: signed distance to the nearest wall surface (unknown cells are not walls).

    Inside a wall the distance is to its surface too, not zero: with zero there, a scan's points that sink into a
    thick wall (a map drawn from a floor plan, not from one scan) score as well as points on its face, and a
    narrow scan that sees one wall slides and turns into it (1-2 deg on the package robot's 69 deg scan, where it
    stands watching a gesture; ``python -m sim_bridge.checks.goal_budget``). Between the cells' centres the
    distance is blended (bilinear), so a wall's surface, an occupied cell's edge, reads zero where a beam that hit
    it ends; a nearest-cell lookup reads up to half a cell either side of it.

    >>> grid = np.zeros((10, 10), dtype=np.int8); grid[:, 5:] = 100     # a wall filling x >= 0.5 m
    >>> f = distance_field(OccupancyMap(grid, resolution=0.1))
    >>> [round(float(f.signed_at(np.array(x), np.array(0.5))), 2) for x in (0.2, 0.5, 0.7)]
    [0.29, -0.01, -0.19]
    """
    occupied = occupancy.grid >= 50
    res = occupancy.resolution
    # cell centre to the nearest other-kind cell's centre, less half a cell: to the surface between them
    free_d = np.maximum(ndimage.distance_transform_edt(~occupied) * res - 0.5 * res, 0.0)
    wall_d = np.maximum(ndimage.distance_transform_edt(occupied) * res - 0.5 * res, 0.0)
    d = np.where(occupied, -wall_d, free_d)
    k = max(1, min(FIELD_UPSAMPLE, int(math.sqrt(FIELD_MAX_CELLS / max(1, d.size)))))
    # the fine cells' centres, in the map's cell index units (a map cell's centre is at index + 0.5 - 0.5 = index)
    rows = (np.arange(d.shape[0] * k) + 0.5) / k - 0.5
    cols = (np.arange(d.shape[1] * k) + 0.5) / k - 0.5
    fine = ndimage.map_coordinates(d, np.meshgrid(rows, cols, indexing="ij"), order=1, mode="nearest")
    return DistanceField(fine.astype(np.float32), res / k, occupancy.origin_x, occupancy.origin_y)


@dataclass(frozen=True)
class MatchParams:
    """The search and what counts as a match (units in the names)."""

    sigma_m: float = 0.05  # [m] likelihood field width: scan noise plus a cell
    # [m] searched either side of the prior in x and y: odometry's drift between two matches (a second or two
    # apart, or several where no wall is in view) is centimetres
    window_m: float = 0.20
    step_m: float = 0.05  # [m] coarse grid
    window_rad: float = math.radians(4.0)  # [rad] either side of the prior's heading
    step_rad: float = math.radians(1.0)  # [rad]
    fine_step_m: float = 0.0125  # [m] fine grid round the coarse best (one coarse step either side)
    fine_step_rad: float = math.radians(0.25)  # [rad]
    max_points: int = 80  # beams used (evenly subsampled)
    # fewer returns: no match (nothing to fit). The messenger's 3.5 m scanner sees a dozen or two wall returns in
    # a depot's open floor; at 25 it went unmatched half the time and drifted (heading RMS 1.8-3.4 deg on the
    # depot drives of development seeds 100-101, 0.9-1.9 at 12; python -m sim_bridge.checks.localize_drive)
    min_points: int = 12
    # mean likelihood needed: most beams on a wall within ~sigma (a true fit with the other robot and a person in
    # view scores 0.65-0.85 on the testbed; a wrong local fit half a metre and 9 deg off 0.52)
    min_score: float = 0.6
    # score lost per window (squared) of straying from the prior: a tie-break only, far below what a real
    # misfit costs (a 5 cm shift of a good fit loses about 0.03 of score at sigma 0.05 m)
    prior_penalty: float = 0.02


@dataclass(frozen=True)
class Match:
    """A match: the pose [m, m, rad], its score, how many points were used, and whether it counts."""

    pose: tuple[float, float, float]
    score: float
    points: int
    ok: bool
    why: str = ""
    on_edge: bool = False  # the coarse best lay on the search window's border (not ok, whatever its score)


def scan_points(angle_min: float, increment: float, ranges, max_points: int = 10_000) -> np.ndarray:
    """(N, 2) end points [m] of the beams that returned, in the robot's frame, evenly subsampled to max_points."""
    r = np.asarray(ranges, dtype=float)
    a = angle_min + increment * np.arange(r.size)
    keep = np.nonzero(r > 0)[0]
    if keep.size > max_points:
        keep = keep[np.linspace(0, keep.size - 1, max_points).astype(int)]
    return np.column_stack([r[keep] * np.cos(a[keep]), r[keep] * np.sin(a[keep])])


def _scores(field: DistanceField, points: np.ndarray, xs, ys, yaws, sigma: float) -> np.ndarray:
    """Mean likelihood of the points for every (x, y, yaw) combination: array (len(yaws), len(ys), len(xs)).

    A point's column depends on (yaw, x) only and its row on (yaw, y) only, so both are worked out on those
    small grids and only the flat index and the read span the whole (yaw, y, x, point) grid: the same reads as
    :meth:`DistanceField.at`, several times faster (the match is the localize service's whole cost).
    """
    c, s = np.cos(yaws)[:, None], np.sin(yaws)[:, None]
    px = c * points[:, 0] - s * points[:, 1]  # (Y, N): rotated points
    py = s * points[:, 0] + c * points[:, 1]
    rows, cols = field.d.shape
    res = field.resolution
    # +1: the padded field's border (off the map) is index 0 and rows + 1 / cols + 1
    col = np.clip(np.floor((px[:, None, :] + xs[None, :, None] - field.origin_x) / res), -1, cols) + 1  # (Y, X, N)
    row = np.clip(np.floor((py[:, None, :] + ys[None, :, None] - field.origin_y) / res), -1, rows) + 1  # (Y, Ys, N)
    flat = (row.astype(np.intp) * (cols + 2))[:, :, None, :] + col.astype(np.intp)[:, None, :, :]  # (Y, Ys, X, N)
    d = field.unsigned_padded[flat]
    return np.exp(-0.5 / sigma ** 2 * d * d).mean(axis=-1)


def match_scan(field: DistanceField, points: np.ndarray, prior: tuple[float, float, float],
               params: MatchParams | None = None) -> Match:
    """The pose near ``prior`` at which ``points`` (robot frame) fit the map best; see the module docstring."""
    p = params or MatchParams()
    if len(points) < p.min_points:
        return Match(tuple(prior), 0.0, len(points), False, f"{len(points)} returns (< {p.min_points})")
    x0, y0, yaw0 = prior
    best = (x0, y0, yaw0)
    on_edge = False
    for stage, (step_m, step_rad, half_m, half_rad) in enumerate(((p.step_m, p.step_rad, p.window_m, p.window_rad),
                                                                  (p.fine_step_m, p.fine_step_rad, p.step_m,
                                                                   p.step_rad))):
        bx, by, byaw = best
        xs = bx + np.arange(-half_m, half_m + 1e-9, step_m)
        ys = by + np.arange(-half_m, half_m + 1e-9, step_m)
        yaws = byaw + np.arange(-half_rad, half_rad + 1e-9, step_rad)
        # a coarse grid samples a field at least as wide as its step: narrower, a sample a half-step from the true
        # pose scores as little as one far off (the widened searches step 0.1-0.2 m)
        sigma = max(p.sigma_m, 0.5 * step_m) if stage == 0 else p.sigma_m
        score = _scores(field, points, xs, ys, yaws, sigma)
        # tie-break towards the prior where the scan cannot tell
        stray = (((xs[None, None, :] - x0) ** 2 + (ys[None, :, None] - y0) ** 2) / p.window_m ** 2
                 + ((yaws[:, None, None] - yaw0) / p.window_rad) ** 2)
        k = np.unravel_index(int(np.argmax(score - p.prior_penalty * stray)), score.shape)
        if stage == 0:  # the coarse best on the window's border: the true pose may lie outside it
            on_edge = any(i in (0, n - 1) for i, n in zip(k, score.shape, strict=True))
        best, best_score = (float(xs[k[2]]), float(ys[k[1]]), float(yaws[k[0]])), float(score[k])
    pose = (best[0], best[1], math.remainder(best[2], 2 * math.pi))
    if best_score < p.min_score:
        return Match(pose, best_score, len(points), False, f"score {best_score:.2f} < {p.min_score}")
    if on_edge:  # do not trust it
        return Match(pose, best_score, len(points), False, "best fit at the search window's edge", on_edge=True)
    return Match(pose, best_score, len(points), True)


def simulated_points(field: DistanceField, pose: tuple[float, float, float], beams: int = 180,
                     range_max_m: float = 6.0) -> np.ndarray:
    """End points (robot frame) a noiseless scanner at ``pose`` sees on the field's map (tests, examples): each
    beam steps half a cell at a time to the first point inside a wall, then halves back to its surface."""
    x, y, yaw = pose

    def signed(r: float, a: float) -> float:
        return float(field.signed_at(np.array(x + r * math.cos(yaw + a)), np.array(y + r * math.sin(yaw + a))))

    pts = []
    for a in np.linspace(-math.pi, math.pi, beams, endpoint=False):
        for r in np.arange(0.05, range_max_m, field.resolution / 2):
            if signed(r, a) <= 0.0:
                lo, hi = r - field.resolution / 2, r
                for _ in range(12):  # to well under a millimetre
                    mid = 0.5 * (lo + hi)
                    lo, hi = (lo, mid) if signed(mid, a) <= 0.0 else (mid, hi)
                pts.append((hi * math.cos(a), hi * math.sin(a)))
                break
    return np.array(pts)
