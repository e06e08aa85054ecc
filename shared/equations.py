"""The paper's equations (Jha & Rao, Front. Robot. AI 2022) as pure numpy functions.

Equation numbers refer to the paper in ``../shared/000_78474e327ced4657.txt``.
All angles are radians unless a name says ``_deg``.

Examples
--------
>>> round(float(triangle_duration_s(0.05)), 6)
36.0
>>> round(float(speed_for_duration(24.0)), 6)
0.1
>>> round(distance_gain_k(d_max_m=10.0, v_m_s=0.05), 3)
0.278
"""

from __future__ import annotations

import math

import numpy as np

#: Side of the gesture triangle [m] (paper §3.1.1).
SIDE_M = 0.4
#: Corner turn rate [rad/s] (30 deg/s, §3.1.1).
CORNER_RATE_RAD_S = math.radians(30.0)
#: Initial alignment turn rate [rad/s] (15 deg/s, §3.1.1).
ALIGN_RATE_RAD_S = math.radians(15.0)

#: The paper's empirical extent bands (§5.1): upper bounds, exclusive.
PAPER_BANDS = {"triangle": (0.0, 0.45), "square": (0.45, 0.63), "circle": (0.63, 0.9)}

#: Points averaged at each end of a trace to find the start/end vertex (§3.2.4).
VERTEX_END_POINTS = 5


def triangle_duration_s(v_m_s, side_m: float = SIDE_M, corner_rate_rad_s: float = CORNER_RATE_RAD_S):
    """Eq. 1: time to trace the triangle, T = 3a/v + 3(2π/3)/ω_δ [s].

    Three sides at speed ``v_m_s`` [m/s] plus three exterior turns of 120°.

    >>> [round(float(t), 6) for t in triangle_duration_s(np.array([0.05, 0.08, 0.1, 0.2]))]
    [36.0, 27.0, 24.0, 18.0]
    """
    v = np.asarray(v_m_s, dtype=float)
    return 3.0 * side_m / v + 3.0 * (2.0 * math.pi / 3.0) / corner_rate_rad_s


def turning_time_s(corner_rate_rad_s: float = CORNER_RATE_RAD_S) -> float:
    """The part of T spent turning at the three corners [s] (12 s for 30°/s)."""
    return 3.0 * (2.0 * math.pi / 3.0) / corner_rate_rad_s


def speed_for_duration(duration_s, side_m: float = SIDE_M, corner_rate_rad_s: float = CORNER_RATE_RAD_S):
    """Inverse of eq. 1: v = 3a/(T − 12) = 1.2/(T − 12) [m/s] for the paper's a and ω_δ.

    Raises ValueError when T is not longer than the turning time alone.
    """
    t = np.asarray(duration_s, dtype=float)
    turning = turning_time_s(corner_rate_rad_s)
    if np.any(t <= turning):
        raise ValueError(f"duration must exceed the {turning:.1f} s spent turning")
    return 3.0 * side_m / (t - turning)


def distance_gain_k(d_max_m: float = 10.0, v_m_s: float = 0.05) -> float:
    """Eq. 6: k = d_max·v / (12·(0.1 + v)) [m/s].

    The paper evaluates it at its slowest messenger speed (0.05 m/s, which it
    calls v_max/v_min interchangeably), so that the longest gesture maps to
    d_max. Note 0.1 = 3a/12 for a = 0.4 m.
    """
    return d_max_m * v_m_s / (12.0 * (0.1 + v_m_s))


def distance_from_duration(duration_s, k: float):
    """Eq. 7: r = k·T [m]."""
    return k * np.asarray(duration_s, dtype=float)


def shoelace_area(x, y) -> float:
    """Eq. 2: area of the closed polygon through the points (x_i, y_i) [m²].

    >>> shoelace_area([0, 1, 1, 0], [0, 0, 1, 1])
    1.0
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.size < 3:
        return 0.0
    return float(abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / 2.0)


def axis_aligned_extent(x, y) -> float:
    """Extent of area: polygon area over its axis-aligned bounding-box area (§3.2.3).

    Returns 0 for degenerate traces (fewer than 3 points, or zero box area).

    >>> axis_aligned_extent([0, 1, 1, 0], [0, 0, 1, 1])
    1.0
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.size < 3:
        return 0.0
    box = float(np.ptp(x) * np.ptp(y))
    if box <= 0.0:
        return 0.0
    return shoelace_area(x, y) / box


def paper_band_shape(extent: float, bands: dict[str, tuple[float, float]] = PAPER_BANDS) -> str:
    """Map an extent to the paper's shape bands; ``unknown`` outside all of them.

    >>> [paper_band_shape(e) for e in (0.3, 0.5, 0.7, 0.95)]
    ['triangle', 'square', 'circle', 'unknown']
    """
    for name, (low, high) in bands.items():
        if low <= extent < high:
            return name
    return "unknown"


def centroid(x, y, t=None) -> tuple[float, float]:
    """Eq. 8: the mean of the observed points.

    With their stamps ``t`` [s]: the path's time average instead (each point
    weighted by half the time to its neighbours). On evenly spaced frames the
    two agree; when frames are lost unevenly (a loaded detector) the plain
    mean leans towards where more frames came through, the time average does
    not.

    >>> centroid([0, 1, 1], [0, 0, 0]), centroid([0, 1, 1], [0, 0, 0], t=[0, 5, 6])
    ((0.6666666666666666, 0.0), (0.5833333333333334, 0.0))
    """
    if t is None:
        return float(np.mean(x)), float(np.mean(y))
    t = np.asarray(t, dtype=float)
    w = np.zeros_like(t)
    step = np.diff(t)
    w[:-1] += 0.5 * step
    w[1:] += 0.5 * step
    if t.size < 2 or not w.sum() > 0:
        return float(np.mean(x)), float(np.mean(y))
    return float(w @ np.asarray(x, dtype=float) / w.sum()), float(w @ np.asarray(y, dtype=float) / w.sum())


def start_vertex(x, y, n: int = VERTEX_END_POINTS) -> tuple[float, float]:
    """The start/end vertex: the mean of the first ``n`` and the last ``n`` points (§3.2.4)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    n = max(1, min(n, x.size // 2 if x.size >= 2 else 1))
    ends_x = np.concatenate([x[:n], x[-n:]])
    ends_y = np.concatenate([y[:n], y[-n:]])
    return float(ends_x.mean()), float(ends_y.mean())


def direction_rad(x, y, n: int = VERTEX_END_POINTS, t=None) -> float:
    """Eq. 9: θ = atan2(y_vtx − y_ctd, x_vtx − x_ctd) [rad] (with ``t``, the centroid is the time average)."""
    cx, cy = centroid(x, y, t)
    vx, vy = start_vertex(x, y, n)
    return math.atan2(vy - cy, vx - cx)


def polar_to_map(r_m: float, theta_rad: float, observer_x: float, observer_y: float,
                 observer_yaw: float) -> tuple[float, float]:
    """Turn an observer-frame polar goal {r, θ} into map coordinates.

    Eq. 3 of the paper has a sign typo (x² − y²); the distance is the
    ordinary Euclidean norm, so the goal is observer + r·(cos, sin)(yaw + θ).

    >>> [round(v, 6) for v in polar_to_map(2.0, math.pi / 2, 1.0, 1.0, 0.0)]
    [1.0, 3.0]
    """
    heading = observer_yaw + theta_rad
    return observer_x + r_m * math.cos(heading), observer_y + r_m * math.sin(heading)


def euclidean_distance(x0: float, y0: float, x1: float, y1: float) -> float:
    """Eq. 3, corrected: r = sqrt((x_T − x_0)² + (y_T − y_0)²)."""
    return math.hypot(x1 - x0, y1 - y0)


def wrap_angle(a):
    """Wrap angles to [−π, π)."""
    return (np.asarray(a, dtype=float) + math.pi) % (2.0 * math.pi) - math.pi


def wrap_deg(a_deg):
    """Wrap angles in degrees to [−180, 180)."""
    return (np.asarray(a_deg, dtype=float) + 180.0) % 360.0 - 180.0


def rmse(errors) -> float:
    """The true root-mean-square error sqrt(mean(e²))."""
    e = np.asarray(errors, dtype=float)
    if e.size == 0:
        return float("nan")
    return float(np.sqrt(np.mean(e**2)))


def paper_form_error(errors) -> float:
    """The form printed in the paper's eqs. 10–11: (1/N)·sqrt(Σe²).

    This is not an RMSE (it shrinks like 1/√N); keep it only to set results
    beside Table 2.
    """
    e = np.asarray(errors, dtype=float)
    if e.size == 0:
        return float("nan")
    return float(np.sqrt(np.sum(e**2)) / e.size)


def angle_errors_deg(observed_rad, expected_rad):
    """θ errors in degrees, wrapped to ±180° so that 179° vs −179° is 2°."""
    return wrap_deg(np.degrees(np.asarray(observed_rad, float) - np.asarray(expected_rad, float)))
