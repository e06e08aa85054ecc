"""Shape features of a gesture trace: the paper's extent and rotation-invariant ones.

A trace is the watched robot's path (t [s], x [m], y [m]) in the observer's
frame. :func:`prepare_contour` turns a raw, noisy trace into a clean closed
contour; :func:`shape_features` measures it.

Preparation (:class:`PrepParams`)
---------------------------------
1. **Clean**: drop non-finite samples, require sorted time.
2. **Despike** with a running median in time (``median_window_s``): the
   depth noise of an RGB-D camera is large along the line of sight and has
   outliers; a median over ~0.7 s removes both while keeping the corners,
   where the messenger dwells for seconds turning in place.
3. **Decimate** to points at least ``min_step_m`` apart, so what is left of
   the jitter does not inflate the path length.
4. **Close** the loop and **resample** to ``n_points`` equally spaced by arc
   length: this removes the dependence on speed, sample rate, dwell and
   gaps (dropouts become straight chords, as a detector would interpolate).
5. **Smooth** circularly with a Gaussian of ``smooth_frac`` of the perimeter.

The start point only decides where the closed contour begins; every feature
below is computed on the closed polygon, so none depends on it.

Features (all invariant to rotation, translation and scale)
-----------------------------------------------------------
=================  =========================================  ========  ======  ======
feature            definition                                 triangle  square  circle
=================  =========================================  ========  ======  ======
``rect_extent``    A / area of the minimum-area rotated rect    0.500    1.000   0.785
``circularity``    4πA / P²                                     0.605    0.785   1.000
``tri_fill``       largest inscribed triangle / A               1.000    0.500   0.413
``solidity``       contour area / convex-hull area              1.000    1.000   1.000
``corners``        vertices of approxPolyDP at ``corner_tol``     3        4      many
``axis_extent``    A / axis-aligned box (the paper's extent)  0.46–0.5  0.5–1   0.785
=================  =========================================  ========  ======  ======

(values for perfect shapes; A, P are the convex hull's area and perimeter).
The axis-aligned extent of a square swings from 0.5 at 45° to 1.0 at 0°, and a
triangle's from 0.46 to 0.50, which is why the paper's fixed bands only hold
for the orientations it tried. The three rotation-invariant features each
separate the classes differently (rect_extent: triangle < circle < square;
circularity: triangle < square < circle; tri_fill: triangle far above the
rest); the classifier models their joint distribution per class. Solidity and
the corner count are diagnostics (low solidity flags self-crossing garbage).
Measured separations are in services/classify/classifier.py.

Examples
--------
>>> import numpy as np
>>> s = np.linspace(0, 2 * np.pi, 200)
>>> f = shape_features(prepare_contour(s, 2 + 0.2 * np.cos(s), 0.2 * np.sin(s)))
>>> round(f.circularity, 2), round(f.rect_extent, 2), round(f.tri_fill, 2)
(1.0, 0.8, 0.42)
>>> prepare_contour([0, 1], [0, 0.01], [0, 0])
Traceback (most recent call last):
...
services.classify.features.TraceRejected: too few points (2 < 12)
"""

from __future__ import annotations

import itertools
import math
from dataclasses import asdict, dataclass

import cv2
import numpy as np

from shared import equations


class TraceRejected(ValueError):
    """A trace that cannot be classified (too short, too small, not closed); the shape is unknown."""


@dataclass(frozen=True)
class PrepParams:
    """Parameters of :func:`prepare_contour`.

    Parameters
    ----------
    min_points : int
        Fewest valid samples.
    min_duration_s : float
        Shortest trace [s].
    min_size_m : float
        Smallest gesture: the longer side of the trace's minimum-area
        rectangle must reach this [m].
    max_size_m : float
        Largest plausible gesture [m]; bigger is not a gesture.
    max_gap_frac : float
        Largest distance between the start and the end, as a fraction of the
        contour's size: a gesture is a closed loop (two sides of a triangle
        have a gap of 1.0).
    end_window_s : float
        The start and end are the medians of the despiked points in the
        first and last ``end_window_s`` seconds [s].
    median_window_s : float
        Running-median window [s].
    min_step_m : float
        Decimation step [m].
    n_points : int
        Points of the resampled contour.
    smooth_frac : float
        Gaussian smoothing sigma as a fraction of the perimeter.
    """

    min_points: int = 12
    min_duration_s: float = 2.0  # [s]
    min_size_m: float = 0.15  # [m]
    max_size_m: float = 3.0  # [m]
    max_gap_frac: float = 0.5
    end_window_s: float = 1.0  # [s]
    median_window_s: float = 0.7  # [s]
    min_step_m: float = 0.015  # [m]
    n_points: int = 128
    smooth_frac: float = 0.012


@dataclass(frozen=True)
class ShapeFeatures:
    """Measured features of one closed contour (see the module docstring)."""

    rect_extent: float
    circularity: float
    tri_fill: float
    solidity: float
    corners: int
    axis_extent: float
    size_m: float  # [m] longer side of the minimum-area rectangle
    area_m2: float  # [m²]
    perimeter_m: float  # [m]

    def vector(self, names: tuple[str, ...]) -> np.ndarray:
        return np.array([float(getattr(self, n)) for n in names])

    def to_dict(self) -> dict:
        return asdict(self)


def clean_trace(t, x, y) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Arrays of the finite samples; raise ValueError if lengths differ or time is unsorted.

    >>> clean_trace([0, 1, 2], [0, float("nan"), 1], [0, 0, 0])[1].tolist()
    [0.0, 1.0]
    """
    t, x, y = (np.asarray(v, dtype=float).ravel() for v in (t, x, y))
    if not (t.size == x.size == y.size):
        raise ValueError("t, x and y differ in length")
    ok = np.isfinite(t) & np.isfinite(x) & np.isfinite(y)
    t, x, y = t[ok], x[ok], y[ok]
    if t.size and np.any(np.diff(t) < 0):
        raise ValueError("t is not sorted")
    return t, x, y


def running_median(values: np.ndarray, window: int) -> np.ndarray:
    """Centred running median with an odd ``window`` (shrinking at the ends).

    >>> running_median(np.array([0., 0, 9, 0, 0]), 3).tolist()
    [0.0, 0.0, 0.0, 0.0, 0.0]
    """
    values = np.asarray(values, dtype=float)
    half = max(0, int(window) // 2)
    if half == 0 or values.size < 3:
        return values.copy()
    padded = np.pad(values, half, mode="edge")
    windows = np.lib.stride_tricks.sliding_window_view(padded, 2 * half + 1)
    return np.median(windows, axis=1)


def despike(t: np.ndarray, x: np.ndarray, y: np.ndarray, window_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Running median of x and y over ``window_s`` seconds of samples."""
    if t.size < 3:
        return x.copy(), y.copy()
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    window = int(round(window_s / dt)) if dt > 0 else 1
    window = max(1, min(window, t.size // 3)) | 1
    return running_median(x, window), running_median(y, window)


def decimate(x: np.ndarray, y: np.ndarray, min_step_m: float) -> np.ndarray:
    """Points at least ``min_step_m`` apart, walking along the trace; (N, 2)."""
    pts = np.column_stack([x, y])
    if pts.shape[0] == 0:
        return pts
    kept = [pts[0]]
    last = pts[0]
    for p in pts[1:]:
        if (p[0] - last[0]) ** 2 + (p[1] - last[1]) ** 2 >= min_step_m * min_step_m:
            kept.append(p)
            last = p
    return np.array(kept)


def resample_closed(points: np.ndarray, n: int) -> np.ndarray:
    """``n`` points equally spaced by arc length around the closed polygon through ``points``.

    >>> sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    >>> resample_closed(sq, 8)[:3].tolist()
    [[0.0, 0.0], [0.5, 0.0], [1.0, 0.0]]
    """
    closed = np.vstack([points, points[:1]])
    seg = np.hypot(*np.diff(closed, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 0:
        return np.repeat(points[:1], n, axis=0)
    u = np.linspace(0.0, s[-1], n, endpoint=False)
    return np.column_stack([np.interp(u, s, closed[:, 0]), np.interp(u, s, closed[:, 1])])


def smooth_closed(points: np.ndarray, sigma_pts: float) -> np.ndarray:
    """Circular Gaussian smoothing of a closed contour, sigma in points."""
    if sigma_pts <= 0.0:
        return points.copy()
    n = points.shape[0]
    half = min(n // 2, int(math.ceil(3 * sigma_pts)))
    k = np.exp(-0.5 * (np.arange(-half, half + 1) / sigma_pts) ** 2)
    k /= k.sum()
    out = np.empty_like(points)
    for j in range(2):
        padded = np.concatenate([points[-half:, j], points[:, j], points[:half, j]]) if half else points[:, j]
        out[:, j] = np.convolve(padded, k, mode="valid")
    return out


def prepare_contour(t, x, y, params: PrepParams | None = None) -> np.ndarray:
    """Clean, despike, decimate, close, resample and smooth a trace into an (n, 2) contour [m].

    Raises
    ------
    TraceRejected
        Too few points, too short, too small, too large or not closed.
    ValueError
        Inconsistent arrays (different lengths, unsorted time).
    """
    p = params or PrepParams()
    t, x, y = clean_trace(t, x, y)
    if t.size < p.min_points:
        raise TraceRejected(f"too few points ({t.size} < {p.min_points})")
    if t[-1] - t[0] < p.min_duration_s:
        raise TraceRejected(f"too short ({t[-1] - t[0]:.2f} s < {p.min_duration_s} s)")
    mx, my = despike(t, x, y, p.median_window_s)
    pts = decimate(mx, my, p.min_step_m)
    if pts.shape[0] < 4:
        raise TraceRejected(f"too small: the robot hardly moved ({pts.shape[0]} distinct points)")
    (_, _), (w, h), _ = cv2.minAreaRect(pts.astype(np.float32))
    size = max(w, h)
    if size < p.min_size_m:
        raise TraceRejected(f"too small ({size:.3f} m < {p.min_size_m} m)")
    if size > p.max_size_m:
        raise TraceRejected(f"too large for a gesture ({size:.2f} m > {p.max_size_m} m)")
    head = t <= t[0] + p.end_window_s
    tail = t >= t[-1] - p.end_window_s
    gap = float(np.hypot(np.median(mx[head]) - np.median(mx[tail]), np.median(my[head]) - np.median(my[tail])))
    if gap > p.max_gap_frac * size:
        raise TraceRejected(f"not closed (ends {gap:.2f} m apart, size {size:.2f} m)")
    contour = resample_closed(pts, p.n_points)
    return smooth_closed(contour, p.smooth_frac * p.n_points)


def count_corners(contour: np.ndarray, tol_frac: float = 0.08) -> int:
    """Vertices of the Douglas–Peucker simplification (cv2.approxPolyDP) of a closed contour.

    The tolerance is ``tol_frac`` times sqrt(area), so it scales with the shape.
    """
    area = equations.shoelace_area(contour[:, 0], contour[:, 1])
    eps = tol_frac * math.sqrt(max(area, 1e-12))
    approx = cv2.approxPolyDP(contour.astype(np.float32).reshape(-1, 1, 2), eps, True)
    return int(approx.shape[0])


def max_inscribed_triangle_area(hull: np.ndarray, max_vertices: int = 40) -> float:
    """Area of the largest triangle with corners on the convex polygon ``hull`` (n, 2) [m²].

    Exhaustive over vertex triples of the hull, thinned evenly to at most
    ``max_vertices`` vertices (the error is second order in the spacing).

    >>> round(max_inscribed_triangle_area(np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)), 6)
    0.5
    """
    h = np.asarray(hull, dtype=float)
    if h.shape[0] < 3:
        return 0.0
    if h.shape[0] > max_vertices:
        h = h[np.linspace(0, h.shape[0] - 1, max_vertices).astype(int)]
    idx = np.array(list(itertools.combinations(range(h.shape[0]), 3)))
    p = h[idx]
    area = 0.5 * np.abs((p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
                        - (p[:, 2, 0] - p[:, 0, 0]) * (p[:, 1, 1] - p[:, 0, 1]))
    return float(area.max())


def shape_features(contour: np.ndarray, corner_tol: float = 0.08) -> ShapeFeatures:
    """Measure the features of a closed contour (n, 2) [m]; see the module docstring.

    The extents and the circularity are taken on the contour's convex hull:
    every gesture shape is convex, and the hull ignores the inward half of
    the jitter that would otherwise inflate the perimeter (circularity) and
    shrink the area. Solidity (contour area / hull area) keeps the measure
    of how far the trace is from convex.

    >>> sq = resample_closed(np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float), 64)
    >>> f = shape_features(sq)
    >>> round(f.rect_extent, 3), round(f.circularity, 3), round(f.tri_fill, 3), f.corners
    (1.0, 0.785, 0.5, 4)
    """
    c = np.asarray(contour, dtype=float)
    centred = c - c.mean(axis=0)  # float32 in OpenCV loses precision far from the origin
    hull = cv2.convexHull(centred.astype(np.float32)).reshape(-1, 2).astype(float)
    hull_area = equations.shoelace_area(hull[:, 0], hull[:, 1])
    hull_perim = float(np.sum(np.hypot(*np.diff(np.vstack([hull, hull[:1]]), axis=0).T)))
    (_, _), (w, h), _ = cv2.minAreaRect(hull.astype(np.float32))
    rect_area = float(w * h)
    area = equations.shoelace_area(c[:, 0], c[:, 1])
    ok = hull_area > 0
    return ShapeFeatures(
        rect_extent=hull_area / rect_area if rect_area > 0 else 0.0,
        circularity=4.0 * math.pi * hull_area / hull_perim**2 if hull_perim > 0 else 0.0,
        tri_fill=max_inscribed_triangle_area(hull) / hull_area if ok else 0.0,
        solidity=area / hull_area if ok else 0.0,
        corners=count_corners(hull, corner_tol) if ok else 0,
        axis_extent=equations.axis_aligned_extent(c[:, 0], c[:, 1]),
        size_m=float(max(w, h)),
        area_m2=hull_area,
        perimeter_m=hull_perim,
    )
