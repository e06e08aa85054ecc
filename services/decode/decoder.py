"""Decode a triangle gesture into a polar goal {r, θ} and a map goal (paper §3.2.4).

Direction θ (observer frame)
----------------------------
``paper``
    Eq. 8–9 via :func:`shared.equations.direction_rad`: the centroid is the
    mean of all observed points, the start/end vertex the mean of the first
    5 and last 5 points, ``θ = atan2(vertex − centroid)``. Both means are
    raw: a depth outlier among the 10 end points moves the vertex, and the
    centroid is weighted by where the robot dwelt. Yet on the realistic
    pipeline it scored best: 1.14° RMS in the full evaluation (64 cases,
    rendered RGB-D, builtin detector; ``docs/eval/full.txt``) against the
    fit's 1.44°, and on 8 triangles recorded in ``waggle demo`` runs
    1.57° RMS from the direction the messenger told against the fit's 2.71°
    (``python tools/replay_gestures.py``). The fit is the choice for noisier
    traces than the simulator's (synthetic grid below: 2.85° vs 6.16°). A
    trace that barely moved is refused (eqs. 8–9 would return a direction).
``timed`` (default)
    Eqs. 8–9 with the centroid the path's *time* average (each point
    weighted by the time around it) instead of the mean of the points. On
    evenly spaced frames it is the paper's estimator; when frames are lost
    unevenly (a starved detector) the points' mean leans to where more
    frames came through. On a trace from a loaded demo run (gaps of 0.5-0.7 s
    on some sides) the paper's eqs. read 21.0° for a triangle drawn at
    15.0°, the time average 15.1°. On the development grid (seed 1, eight
    directions, 32 triangles, commit 977baf8) the two gave 1.1516° and
    1.1517° RMS, so it became the default there; the report grid scores
    both (``estimators`` in ``docs/eval/report.json``).
``fit``
    Fit the triangle the messenger drew, with its timing. First a geometric
    fit: the trace is despiked (running median in time), the three corners
    are the largest triangle inscribed in the cleaned contour's hull,
    refined by total-least-squares lines through the middle 60 % of each
    side, ordered in the trace's turning sense, the start vertex being the
    corner nearest the median of the trace's two ends. Then a trajectory
    fit (:func:`motion_duration`) refines the corners together with the
    timing, using every sample (residuals capped, so outliers do not pull).
    ``θ = atan2(vertex − centroid)`` (eq. 9) with the centroid the mean of
    the three fitted corners — it does not depend on where or how long the
    robot dwelt — and the vertex the median of the despiked samples at the
    trace's two ends, where the robot stands for seconds
    (``vertex_from="ends"``; ``"fit"`` takes the fitted corner instead).
    ``python -m services.decode.synth_report``: on the 22 triangles recorded
    from the simulator pipeline (rendered depth, Kalman track) the fitted
    corner, pulled by the track's lag, gives 2.21° RMS against the intended
    θ, the ends 1.17°, the paper's eqs. 8–9 1.12° (all including the
    messenger's own ~1.4° odometry error); on the synthetic 64-case grid,
    which has no track lag, the fitted corner is better (2.85° vs 3.96° at
    the default noise; eqs. 8–9 6.16°).
    If the trajectory fit fails, the geometric estimate is used (the
    start point's direction from the contour's area centroid).

Duration T
----------
``segment`` (default)
    ``t_end − t_start`` of the GestureTrace, as the segmenter cut it (the
    track service adds the unseen last corner turn, so this is eq. 1's T).
    Full evaluation: e_r 0.027 m RMS (motion: 0.040 m).
``motion``
    From the trajectory fit, independently of where the segmenter cut: the
    model robot stands on the start vertex, leaves at ``t_leave``, drives
    each side in τ = a/v and stands (2π/3)/ω_δ at each corner;
    ``T = 3τ + 12 s``. Falls back to ``segment`` if the fit fails.

Distance ``r = code.decode(T)`` (:mod:`shared.gesture_code`: the paper's
``r = k·T`` or the full-range code), and the map goal is
``observer + r·(cos, sin)(yaw + θ)`` (:func:`shared.equations.polar_to_map`).

Examples
--------
>>> import numpy as np
>>> from services.classify.synthetic import synth_trace, NoiseModel
>>> tr = synth_trace("triangle", np.random.default_rng(0), noise=NoiseModel.off(), theta_rad=np.radians(60),
...                  speed_m_s=0.1)
>>> d = decode_arrays(tr.t, tr.x, tr.y, t_start=tr.t_gesture_start, t_end=tr.t_gesture_end)
>>> round(float(np.degrees(d.theta_rad)), 1), round(d.duration_s, 2), round(d.r_m, 3)   # T = 24 s, r = k·T
(60.0, 24.0, 6.667)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from services.classify.features import despike, prepare_contour
from services.decode.timing import timing_problem
from shared import equations
from shared.gesture_code import GestureCode

THETA_METHODS = ("fit", "paper", "timed")
DURATION_METHODS = ("motion", "segment")


MIN_EXTENT_FRACTION = 0.5  # a trace smaller than this fraction of the side cannot be a triangle


class DecodeError(ValueError):
    """The trace cannot be decoded (too short, degenerate); no goal."""


@dataclass(frozen=True)
class DecodeParams:
    """Parameters of :func:`decode_arrays`.

    Parameters
    ----------
    theta_method : {"fit", "paper", "timed"}
    duration_method : {"motion", "segment"}
    min_points : int
        Fewest samples for any decoding.
    vertex_points : int
        Paper estimator: points averaged at each end (5).
    median_window_s : float
        Despiking window for the fit estimators [s].
    end_window_s : float
        The start/end position is the median over this much of each end [s].
    side_keep : float
        Fraction of each side (its middle) used by the line fits.
    fit_cap_m : float
        Residuals beyond this count as outliers in the timing fit [m].
    fit_rounds : int
        Alternations of timing and corner fits.
    vertex_from : {"ends", "fit", "lines"}
        ``fit`` θ: the start vertex is the median of the trace's two ends
        (where the robot stands for seconds) or the trajectory fit's corner;
        ``lines`` takes vertex and centroid from the side-line intersections
        only. On the recorded simulator traces: ends 1.17°, lines 1.62°,
        fit 2.21° RMS (the dwell positions during in-place turns are biased:
        a mean shift onto the dwell cluster, ``vertex_radius_m`` 0.03, gave
        2.98°; ``python -m services.decode.synth_report``, section 5).
    vertex_radius_m : float
        If > 0, the ends' median then moves to the densest cluster within
        this radius [m] (see :func:`_ends`).
    max_timing_error_m : float
        A trace whose start or motion end fell in a gap in the observations
        longer than this much distance (through the code's dr/dT) is refused
        [m]: :mod:`services.decode.timing`. 0.3 m is issue 12's e_d target.
    """

    theta_method: str = "timed"
    duration_method: str = "segment"
    min_points: int = 12
    vertex_points: int = equations.VERTEX_END_POINTS
    median_window_s: float = 0.7  # [s]
    end_window_s: float = 1.0  # [s]
    side_keep: float = 0.6
    fit_cap_m: float = 0.12  # [m]
    fit_rounds: int = 3
    vertex_from: str = "ends"
    vertex_radius_m: float = 0.0  # [m]
    max_timing_error_m: float = 0.3  # [m]

    def __post_init__(self) -> None:
        if self.theta_method not in THETA_METHODS:
            raise ValueError(f"theta_method {self.theta_method!r} not one of {THETA_METHODS}")
        if self.duration_method not in DURATION_METHODS:
            raise ValueError(f"duration_method {self.duration_method!r} not one of {DURATION_METHODS}")


@dataclass(frozen=True)
class TriangleFit:
    """A triangle fitted to a trace (observer frame, metres)."""

    vertices: np.ndarray  # (3, 2) corners from side-line fits; row 0 is the start/end vertex
    centroid: tuple[float, float]  # area centroid of the cleaned contour
    start_point: tuple[float, float]  # median of the despiked trace's ends: the start/end vertex

    @property
    def theta_rad(self) -> float:
        """Direction of the start point from the centroid [rad] (eq. 9 with robust estimates)."""
        v = self.start_point
        return math.atan2(v[1] - self.centroid[1], v[0] - self.centroid[0])

    @property
    def side_m(self) -> float:
        """Mean side length [m]."""
        return float(np.mean([np.hypot(*(self.vertices[i] - self.vertices[(i + 1) % 3])) for i in range(3)]))


@dataclass(frozen=True)
class Decoded:
    """A decoded triangle gesture."""

    r_m: float  # [m]
    theta_rad: float  # [rad] observer frame
    duration_s: float  # [s] T used for r
    theta_method: str
    duration_method: str  # the method actually used (motion may fall back to segment)
    code: str
    goal_x: float = math.nan  # [m] map frame, NaN without an observer pose
    goal_y: float = math.nan
    side_m: float = math.nan  # [m] fitted side (fit method)


# --------------------------------------------------------------------------
# Pieces
# --------------------------------------------------------------------------


def _tls_line(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Total-least-squares line through points: (point on line, unit direction)."""
    centre = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centre, full_matrices=False)
    return centre, vt[0]


def _intersect(p1, d1, p2, d2) -> np.ndarray | None:
    m = np.column_stack([d1, -d2])
    if abs(np.linalg.det(m)) < 1e-9:
        return None
    s = np.linalg.solve(m, p2 - p1)
    return p1 + s[0] * d1


def _coarse_corners(hull_pts: np.ndarray) -> np.ndarray:
    """The three hull vertices spanning the largest inscribed triangle, (3, 2)."""
    import itertools

    h = hull_pts
    if h.shape[0] > 40:
        h = h[np.linspace(0, h.shape[0] - 1, 40).astype(int)]
    idx = np.array(list(itertools.combinations(range(h.shape[0]), 3)))
    q = h[idx]
    area = np.abs((q[:, 1, 0] - q[:, 0, 0]) * (q[:, 2, 1] - q[:, 0, 1])
                  - (q[:, 2, 0] - q[:, 0, 0]) * (q[:, 1, 1] - q[:, 0, 1]))
    return q[int(np.argmax(area))]


def _ends(t: np.ndarray, x: np.ndarray, y: np.ndarray, window_s: float, radius_m: float = 0.0
          ) -> tuple[float, float]:
    """The start/end vertex: median of the samples in the first and last ``window_s``.

    With ``radius_m`` > 0 the estimate then moves to the densest cluster
    (mean shift with a flat kernel of that radius): the robot *stands* on the
    vertex during the unseen last corner turn, while the first samples may
    already be moving along the first side.
    """
    head = t <= t[0] + window_s
    tail = t >= t[-1] - window_s
    px, py = np.concatenate([x[head], x[tail]]), np.concatenate([y[head], y[tail]])
    cx, cy = float(np.median(px)), float(np.median(py))
    if radius_m > 0:
        for _ in range(10):
            near = np.hypot(px - cx, py - cy) <= radius_m
            if near.sum() < 3:
                break
            nx, ny = float(np.median(px[near])), float(np.median(py[near]))
            if math.hypot(nx - cx, ny - cy) < 1e-4:
                break
            cx, cy = nx, ny
    return cx, cy


def fit_triangle(t, x, y, params: DecodeParams | None = None) -> TriangleFit:
    """Fit the gesture triangle; see the module docstring ("fit").

    >>> s = np.linspace(0, 1, 301)
    >>> tri = np.array([[2, 0], [2.4, 0], [2.2, 0.3464], [2, 0]])
    >>> f = fit_triangle(s * 30, np.interp(s, np.linspace(0, 1, 4), tri[:, 0]),
    ...                  np.interp(s, np.linspace(0, 1, 4), tri[:, 1]))
    >>> np.round(f.vertices[0], 3).tolist(), round(f.side_m, 3)
    ([2.0, 0.0], 0.4)
    """
    p = params or DecodeParams()
    t, x, y = (np.asarray(v, dtype=float) for v in (t, x, y))
    if t.size < p.min_points:
        raise DecodeError(f"too few points ({t.size} < {p.min_points})")
    mx, my = despike(t, x, y, p.median_window_s)
    try:
        contour = prepare_contour(t, x, y)
    except ValueError as exc:
        raise DecodeError(str(exc)) from exc
    import cv2

    centre = contour.mean(axis=0)
    hull = cv2.convexHull((contour - centre).astype(np.float32)).reshape(-1, 2).astype(float) + centre
    corners = _coarse_corners(hull)
    pts = np.column_stack([mx, my])
    # refine: a TLS line through the middle of each side
    lines = []
    for i in range(3):
        a, b = corners[i], corners[(i + 1) % 3]
        d = b - a
        length = float(np.hypot(*d))
        if length <= 1e-6:
            raise DecodeError("degenerate triangle")
        u = d / length
        rel = pts - a
        along = rel @ u
        across = rel @ np.array([-u[1], u[0]])
        lo, hi = 0.5 * (1 - p.side_keep) * length, 0.5 * (1 + p.side_keep) * length
        sel = (along > lo) & (along < hi) & (np.abs(across) < 0.25 * length)
        lines.append(_tls_line(pts[sel]) if sel.sum() >= 3 else (a, u))
    refined = []
    for i in range(3):
        # corner i+1 is where side i meets side i+1
        q = _intersect(*lines[i], *lines[(i + 1) % 3])
        refined.append(corners[(i + 1) % 3]
                       if q is None or np.hypot(*(q - corners[(i + 1) % 3])) > 0.5 * np.ptp(hull, axis=0).max()
                       else q)
    refined = np.array(refined)
    start = _ends(t, mx, my, p.end_window_s, p.vertex_radius_m)
    k = int(np.argmin(np.hypot(refined[:, 0] - start[0], refined[:, 1] - start[1])))
    vertices = np.roll(refined, -k, axis=0)
    # order the corners as the robot drove them: the trace's turning sense
    trace_area = float(np.sum(mx * np.roll(my, -1) - np.roll(mx, -1) * my))
    v = vertices
    corner_area = float((v[1, 0] - v[0, 0]) * (v[2, 1] - v[0, 1]) - (v[2, 0] - v[0, 0]) * (v[1, 1] - v[0, 1]))
    if trace_area * corner_area < 0:
        vertices = vertices[[0, 2, 1]]
    c = polygon_centroid(contour)
    return TriangleFit(vertices=vertices, centroid=c, start_point=start)


def polygon_centroid(points: np.ndarray) -> tuple[float, float]:
    """Area centroid of a closed polygon (n, 2): independent of how samples are spaced along it.

    >>> polygon_centroid(np.array([[0, 0], [3, 0], [0, 3]], float))
    (1.0, 1.0)
    """
    x, y = points[:, 0], points[:, 1]
    x1, y1 = np.roll(x, -1), np.roll(y, -1)
    cross = x * y1 - x1 * y
    a = cross.sum() / 2.0
    if abs(a) < 1e-12:
        return float(x.mean()), float(y.mean())
    return float(((x + x1) * cross).sum() / (6 * a)), float(((y + y1) * cross).sum() / (6 * a))


def theta_paper(x, y, n: int = equations.VERTEX_END_POINTS, t=None) -> float:
    """The paper's direction, eqs. 8–9 [rad]; with the stamps ``t``, the centroid is the path's time average
    (``timed``)."""
    return equations.direction_rad(x, y, n, t)


def _path_weights(t: np.ndarray, t_leave: float, side_s: float, turn_s: float) -> np.ndarray:
    """(n, 3) weights: the model position at each time is ``weights @ vertices``.

    The robot stands on vertex 0, leaves it at ``t_leave``, drives each side
    (vertex 0→1→2→0) in ``side_s``, and stands ``turn_s`` at each corner.
    """
    knots = t_leave + np.cumsum([0.0, side_s, turn_s, side_s, turn_s, side_s])
    w = np.zeros((t.size, 3))
    for j, (a, b) in enumerate(((0, 1), (1, 2), (2, 0))):
        t0, t1 = knots[2 * j], knots[2 * j + 1]
        on = (t >= t0) & (t < t1)
        f = (t[on] - t0) / side_s
        w[on, a] += 1.0 - f
        w[on, b] += f
        if j < 2:  # standing at the next corner while turning
            w[(t >= t1) & (t < knots[2 * j + 2]), b] = 1.0
    w[t < knots[0], 0] = 1.0
    w[t >= knots[5], 0] = 1.0
    return w


def _model_path(t: np.ndarray, vertices: np.ndarray, t_leave: float, side_s: float, turn_s: float) -> np.ndarray:
    """Model positions (n, 2) at times ``t`` (see :func:`_path_weights`; the same path by interpolation)."""
    knots = t_leave + np.cumsum([0.0, side_s, turn_s, side_s, turn_s, side_s])
    v = vertices
    px = [v[0, 0], v[1, 0], v[1, 0], v[2, 0], v[2, 0], v[0, 0]]
    py = [v[0, 1], v[1, 1], v[1, 1], v[2, 1], v[2, 1], v[0, 1]]
    return np.column_stack([np.interp(t, knots, px), np.interp(t, knots, py)])


def motion_duration(t, x, y, vertices: np.ndarray, code: GestureCode, params: DecodeParams | None = None
                    ) -> tuple[float, float, np.ndarray]:
    """T [s], the departure time [s] and refined corners by fitting the messenger's timed path to the trace.

    The model: the robot stands on vertex 0, leaves it at ``t_leave``, drives
    each side in the same time ``τ = a/v`` — the messenger closes each side
    on its odometry, so each takes a/v whatever its true length — and turns
    in place for (2π/3)/ω_δ at each corner. Starting from the geometric
    corners, it alternates (``fit_rounds`` times): timing by a coarse grid
    then Nelder–Mead over the departure and return instants (which different
    sides locate, so they are nearly independent), and the corners by
    linear least squares given the timing (the model is linear in them).
    Residuals are truncated at ``fit_cap_m`` (outliers). Finally
    ``T = 3τ + 12 s`` (eq. 1).

    Raises DecodeError when no plausible fit exists.
    """
    from scipy.optimize import minimize

    p = params or DecodeParams()
    t = np.asarray(t, dtype=float)
    mx, my = despike(t, np.asarray(x, float), np.asarray(y, float), p.median_window_s)
    pts = np.column_stack([mx, my])
    turn_s = (2.0 * math.pi / 3.0) / code.corner_rate_rad_s
    side_lo = code.side_m / (code.v_limit_m_s * 1.2)  # [s]
    side_hi = code.side_m / 0.02  # [s] slower than 2 cm/s is not a gesture
    cap2 = p.fit_cap_m**2
    verts = np.asarray(vertices, dtype=float).copy()

    def cost(t_leave: float, side_s: float) -> float:
        r2 = np.sum((_model_path(t, verts, t_leave, side_s, turn_s) - pts) ** 2, axis=1)
        return float(np.sum(np.minimum(r2, cap2)))

    def cost2(z: np.ndarray) -> float:
        side_s = (z[1] - z[0] - 2.0 * turn_s) / 3.0
        return cost(z[0], side_s) if side_s > 0 else math.inf

    best = (math.inf, 0.0, 0.0)
    for tl in np.linspace(t[0] - 1.0, t[-1], 60):
        for ss in np.geomspace(side_lo, side_hi, 40):
            if tl + 3 * ss + 2 * turn_s > t[-1] + 1.0:  # the return must be in the trace
                break
            c = cost(tl, ss)
            if c < best[0]:
                best = (c, tl, ss)
    z = np.array([best[1], best[1] + 3 * best[2] + 2 * turn_s])
    for _ in range(p.fit_rounds):
        res = minimize(cost2, z, method="Nelder-Mead",
                       options={"xatol": 1e-3, "fatol": 1e-9, "initial_simplex": [z, z + [0.5, 0], z + [0, 0.5]]})
        z = res.x
        side_s = (z[1] - z[0] - 2.0 * turn_s) / 3.0
        w = _path_weights(t, z[0], side_s, turn_s)
        r2 = np.sum((w @ verts - pts) ** 2, axis=1)
        inl = r2 < cap2
        if inl.sum() < 10 or np.linalg.matrix_rank(w[inl]) < 3:
            break
        verts = np.linalg.lstsq(w[inl], pts[inl], rcond=None)[0]
    t_leave = float(z[0])
    side_s = float((z[1] - z[0] - 2.0 * turn_s) / 3.0)
    if not (side_lo * 1.01 < side_s < side_hi * 0.99):
        raise DecodeError(f"no plausible timing fit (side time {side_s:.2f} s at the search limit)")
    return float(3.0 * side_s + code.turning_s), t_leave, verts


# --------------------------------------------------------------------------
# The decoder
# --------------------------------------------------------------------------


def decode_arrays(t, x, y, t_start: float, t_end: float, code: GestureCode | None = None,
                  params: DecodeParams | None = None, observer_x: float = math.nan, observer_y: float = math.nan,
                  observer_yaw: float = math.nan) -> Decoded:
    """Decode one triangle trace (observer frame) into {r, θ} and, given the observer's map pose, a map goal.

    Raises
    ------
    DecodeError
        Too few points, degenerate, or a duration the code cannot decode.
    """
    code = code or GestureCode()
    p = params or DecodeParams()
    t, x, y = (np.asarray(v, dtype=float) for v in (t, x, y))
    ok = np.isfinite(t) & np.isfinite(x) & np.isfinite(y)
    t, x, y = t[ok], x[ok], y[ok]
    if t.size < p.min_points:
        raise DecodeError(f"too few points ({t.size} < {p.min_points})")
    if (problem := timing_problem(t, t_start, t_end, code, p.max_timing_error_m)) is not None:
        raise DecodeError(problem)
    extent = float(max(np.ptp(x), np.ptp(y)))
    if extent < MIN_EXTENT_FRACTION * code.side_m:  # eqs. 8-9 would still return a direction: refuse it
        raise DecodeError(f"the trace spans {extent:.3f} m, not a triangle of {code.side_m} m sides (it barely moved)")
    fit = None
    if p.theta_method == "fit" or p.duration_method == "motion":
        fit = fit_triangle(t, x, y, p)
    duration = float(t_end - t_start)
    duration_method = "segment"
    theta = fit.theta_rad if fit is not None else theta_paper(x, y, p.vertex_points)
    side = fit.side_m if fit is not None else math.nan
    try:
        motion_t, _, corners = (motion_duration(t, x, y, fit.vertices, code, p) if fit is not None
                                else (None, None, None))
    except DecodeError:
        motion_t = corners = None
    if corners is not None and p.theta_method == "fit":
        c = corners.mean(axis=0)
        if p.vertex_from == "lines":  # everything from the side lines: the corners where they meet
            c = fit.vertices.mean(axis=0)
            vx, vy = fit.vertices[0]
        else:
            vx, vy = (fit.start_point if p.vertex_from == "ends" else (corners[0, 0], corners[0, 1]))
        theta = math.atan2(vy - c[1], vx - c[0])
        side = float(np.mean([np.hypot(*(corners[i] - corners[(i + 1) % 3])) for i in range(3)]))
    if p.theta_method == "paper":
        theta = theta_paper(x, y, p.vertex_points)
    elif p.theta_method == "timed":
        theta = theta_paper(x, y, p.vertex_points, t)
    if p.duration_method == "motion" and motion_t is not None:
        duration, duration_method = motion_t, "motion"
    try:
        r = code.decode(duration)
    except ValueError as exc:
        raise DecodeError(str(exc)) from exc
    gx = gy = math.nan
    if all(math.isfinite(v) for v in (observer_x, observer_y, observer_yaw)):
        gx, gy = equations.polar_to_map(r, theta, observer_x, observer_y, observer_yaw)
    return Decoded(r_m=float(r), theta_rad=float(theta), duration_s=float(duration), theta_method=p.theta_method,
                   duration_method=duration_method, code=code.name, goal_x=gx, goal_y=gy, side_m=side)


def decode_trace(trace, code: GestureCode | None = None, params: DecodeParams | None = None) -> Decoded:
    """:func:`decode_arrays` on a :class:`shared.messages.GestureTrace`."""
    return decode_arrays(trace.t, trace.x, trace.y, trace.t_start, trace.t_end, code, params,
                         trace.observer_x, trace.observer_y, trace.observer_yaw)
