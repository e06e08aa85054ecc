"""Cut the watched robot's filtered track into gestures, and time them for eq. 1.

What the camera can and cannot see
----------------------------------
The messenger draws a triangle (paper §3.1): an alignment turn in place at
15°/s, then three sides of 0.4 m at speed v, each followed by a 120° turn in
place at 30°/s (4 s). Eq. 1's duration T = 3a/v + 3·(2π/3)/ω_δ counts the
three sides *and the three corner turns*, but not the alignment turn. A
turn in place does not move the robot's centre, so the track sees:

    still (approach done, alignment turn) | side 1 | still 4 s | side 2 | still 4 s | side 3 | still ...

The first side's start is visible; the third corner turn, at the end vertex
after side 3, is not (the robot is still there, whether turning or not).

Convention (coordinated with the messenger, ``services/dance``)
--------------------------------------------------------------
* A gesture starts with motion after the robot was seen still for at least
  ``min_lead_still_s`` (4.5 s: longer than a corner pause, so a track
  picked up mid-gesture does not yield a partial gesture).
* Every shape (triangle, square, circle) ends where it began: a run whose
  end is more than ``max_closure_m`` from its start (an approach, a
  departure) is not a gesture.
* A gesture is a run of motion whose pauses are all shorter than
  ``end_still_s`` (5 s, longer than any corner turn: 4 s for the triangle's
  120°, 3 s for a square's 90°). It ends when the robot has been still for
  ``end_still_s``.
* The messenger therefore holds still for at least ``end_still_s`` + 1 s
  before its first side (the alignment turn counts, since it is in place)
  and after its last side (the final corner turn counts).
* ``t_start`` is the start of the first motion; ``t_motion_end`` the end of
  the last motion; the final corner turn is not observable, so
  ``t_end = t_motion_end + final_turn_s`` with ``final_turn_s`` =
  (2π/3)/ω_δ = 4 s by default, and T = ``t_end - t_start`` is eq. 1's T.
  For squares and circles T is not used by the decoder; the same constant is
  added, and ``t_motion_end`` is kept in :class:`Gesture` for anyone who
  needs the raw motion span.

Finite acceleration: a hinge fitted to a speed ramp lands in the ramp's
middle, v/(2a) after the motion began (or before it ended). With the
target's ``accel_m_s2`` / ``decel_m_s2`` set, the start and stop are moved
back to where the ramps begin and end, using the measured cruise speed.

Timing precision
----------------
Speed hysteresis finds motion robustly but late. The speed is the
least-squares slope of the filtered positions over the last
``speed_window_s`` (the filter's own velocity state is too noisy for 0.05 m/s
thresholds on a stationary target and lags as much). The start and end are then refined to a fraction of a frame by
fitting a hinge to the raw ground-plane measurements around each coarse time:
constant position on one side of the hinge, constant velocity on the other
(:func:`fit_onset`), by exhaustive search of the hinge time.

Examples
--------
>>> import numpy as np
>>> t = np.arange(0, 6, 1 / 30)
>>> x = np.where(t < 2.0, 0.0, 0.05 * (t - 2.0))
>>> round(fit_onset(t, x, np.zeros_like(t), 0.0, 6.0), 2)
2.0
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass, field

import numpy as np

from shared.equations import CORNER_RATE_RAD_S
from shared.messages import GestureTrace


@dataclass(frozen=True)
class SegmentParams:
    """Parameters of :class:`GestureSegmenter`."""

    speed_window_s: float = 2.0  # speed = least-squares slope of the filtered positions over this window [s]
    speed_on_m_s: float = 0.03  # speed above this (for min_on_s) starts motion [m/s]
    speed_off_m_s: float = 0.018  # speed below this (for min_off_s) ends motion [m/s]
    min_on_s: float = 0.5  # [s]
    min_off_s: float = 0.5  # [s]
    end_still_s: float = 5.0  # a gesture ends after this long still; > the longest corner turn [s]
    final_turn_s: float = (2.0 * math.pi / 3.0) / CORNER_RATE_RAD_S  # unseen last corner turn, added to T [s]
    max_lost_s: float = 3.0  # a gesture is abandoned when the target is lost this long [s]
    min_lead_still_s: float = 4.5  # a gesture must start after this long seen still (a corner pause is shorter) [s]
    min_path_m: float = 0.3  # shorter paths are not gestures [m]
    max_closure_m: float = 0.25  # gestures (triangle, square, circle) end where they began; farther apart: not one [m]
    path_sample_s: float = 0.5  # path length is measured on points this far apart, so jitter does not add up [s]
    min_motion_s: float = 1.5  # gestures with less motion than this are dropped [s]
    max_gesture_s: float = 180.0  # longer runs are not gestures (the robot is just driving) [s]
    fit_pre_s: float = 5.0  # hinge fit: still samples used before a coarse start / after a coarse end [s]
    fit_post_s: float = 4.0  # hinge fit: moving samples used after a coarse start / before a coarse end [s]
    fit_step_s: float = 0.002  # hinge fit: search resolution [s]
    still_drift: bool = True  # ramp fit: let the still parts creep linearly (turning in place, see fit_ramp)
    # The target's speed-up and braking, to move the hinges from mid-ramp to the ramps' ends (inf: instant).
    # Defaults fit our messenger (services/dance): its time-parameterised reference starts each side on time
    # and ramps at DanceParams.accel_linear_m_s2 = 0.8 m/s²; its closed-loop stop at a vertex is sharp (in the
    # simulator the stop hinge falls within 0.04 s of the reference's side end). The paper's ideal profile
    # (instant speed changes) wants inf for both.
    accel_m_s2: float = 0.8  # [m/s²]
    decel_m_s2: float = math.inf  # [m/s²]
    history_s: float = 10.0  # samples kept before a gesture starts [s]


@dataclass(frozen=True)
class Gesture:
    """One segmented gesture (observer frame)."""

    t: np.ndarray  # [s] stamps of the points
    x: np.ndarray  # [m] filtered positions
    y: np.ndarray  # [m]
    t_start: float  # [s] first motion starts
    t_motion_end: float  # [s] last motion ends
    t_end: float  # [s] t_motion_end + final_turn_s
    path_m: float  # [m] length of the filtered path between t_start and t_motion_end (see path_length_m)
    motions: tuple[tuple[float, float], ...]  # coarse (start, end) of each run of motion [s]

    @property
    def duration_s(self) -> float:
        """Eq. 1's T [s]."""
        return self.t_end - self.t_start

    def to_message(self, observer_x: float = math.nan, observer_y: float = math.nan,
                   observer_yaw: float = math.nan, stamp: float | None = None) -> GestureTrace:
        """The :class:`~shared.messages.GestureTrace` for this gesture."""
        return GestureTrace(t=[float(v) for v in self.t], x=[float(v) for v in self.x], y=[float(v) for v in self.y],
                            t_start=float(self.t_start), t_end=float(self.t_end), observer_x=float(observer_x),
                            observer_y=float(observer_y), observer_yaw=float(observer_yaw),
                            stamp=float(self.t_end if stamp is None else stamp))


def path_length_m(t, x, y, sample_s: float = 0.5) -> float:
    """Length [m] of the polyline through the points taken every ``sample_s`` [s] (and the last one).

    Summing every 30 Hz step would add up the measurement jitter of a
    still target; sampling coarsely keeps the length of the actual motion.

    >>> t = np.arange(0, 10.01, 0.1)
    >>> round(path_length_m(t, 0.1 * t, np.zeros_like(t)), 6)
    1.0
    """
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        return 0.0
    idx = [0]
    for i in range(1, t.size):
        if t[i] - t[idx[-1]] >= sample_s - 1e-9:
            idx.append(i)
    if idx[-1] != t.size - 1:
        idx.append(t.size - 1)
    px, py = np.asarray(x, float)[idx], np.asarray(y, float)[idx]
    return float(np.hypot(np.diff(px), np.diff(py)).sum())


def fit_onset(t, x, y, t_lo: float, t_hi: float, step_s: float = 0.002, min_side: int = 3) -> float:
    """Hinge time [s] of a track that is still before it and moves at constant velocity after it.

    Least squares over the samples with ``t_lo <= t <= t_hi``: for each
    candidate hinge τ the model p(t) = p₀ + w·max(0, t − τ) is linear in
    (p₀, w) for x and y; the τ with the smallest summed squared residual
    wins. Returns NaN with too few samples.
    """
    t = np.asarray(t, dtype=float)
    sel = (t >= t_lo) & (t <= t_hi)
    ts, xs, ys = t[sel], np.asarray(x, float)[sel], np.asarray(y, float)[sel]
    if ts.size < 2 * min_side:
        return math.nan
    lo, hi = ts[min_side - 1], ts[-min_side]
    if hi <= lo:
        return math.nan
    taus = np.arange(lo, hi + step_s, step_s)
    r = np.maximum(0.0, ts[None, :] - taus[:, None])  # (M, N)
    r_mean = r.mean(axis=1, keepdims=True)
    rc = r - r_mean
    var_r = (rc * rc).sum(axis=1)
    sse = np.zeros(taus.size)
    for p in (xs, ys):
        pc = p - p.mean()
        cov = rc @ pc
        with np.errstate(divide="ignore", invalid="ignore"):
            explained = np.where(var_r > 1e-15, cov * cov / var_r, 0.0)
        sse += (pc * pc).sum() - explained
    return float(taus[int(np.argmin(sse))])


def fit_stop(t, x, y, t_lo: float, t_hi: float, step_s: float = 0.002, min_side: int = 3) -> float:
    """Hinge time [s] of a track that moves at constant velocity before it and is still after it."""
    t = np.asarray(t, dtype=float)
    rev = slice(None, None, -1)
    tau = fit_onset(-t[rev], np.asarray(x, float)[rev], np.asarray(y, float)[rev], -t_hi, -t_lo, step_s, min_side)
    return -tau


def fit_ramp(t, x, y, tau1_range: tuple[float, float], tau2_range: tuple[float, float],
             step_s: float = 0.002, coarse_step_s: float = 0.05, drift: bool = False) -> tuple[float, float]:
    """Start and stop [s] of one straight run between two still periods.

    Model: p(t) = p₀ + w·clip(t − τ₁, 0, τ₂ − τ₁) for x and y: still, a constant
    velocity ramp, still again. Both still levels pin the ramp, so its ends
    are found more precisely than by a one-sided hinge. With ``drift`` the
    still parts may creep linearly (+ d₁·min(t − τ₁, 0) + d₂·max(t − τ₂, 0)):
    a box-shaped robot turning in place seems to move by a centimetre or two
    as its near face changes, which at 0.05 m/s would shift a constant-level
    hinge by tenths of a second. Exhaustive search over (τ₁, τ₂) on a coarse
    grid, then on finer grids around the best pair down to ``step_s``. Pass all samples of the
    window (still, ramp, still); returns (NaN, NaN) when there are too few.
    """
    t = np.asarray(t, dtype=float)
    pts = np.vstack([np.asarray(x, float), np.asarray(y, float)])  # (2, N)
    if t.size < 10:
        return math.nan, math.nan
    scale = max(1.0, float(np.ptp(t)))
    ridge = 1e-9 * t.size

    def best(taus1: np.ndarray, taus2: np.ndarray) -> tuple[float, float, float]:
        top = (math.inf, math.nan, math.nan)
        total = float((pts * pts).sum())
        for tau1 in taus1:
            t2 = taus2[taus2 > tau1 + 1e-6]
            if t2.size == 0:
                continue
            ramp = np.clip(t[None, :] - tau1, 0.0, (t2 - tau1)[:, None])  # (M, N)
            cols = [np.ones_like(ramp), ramp]
            if drift:
                cols.append(np.broadcast_to(np.minimum(t - tau1, 0.0)[None, :], ramp.shape) / scale)
                cols.append(np.maximum(t[None, :] - t2[:, None], 0.0) / scale)
            design = np.stack(cols, axis=-1)  # (M, N, K)
            gram = np.einsum("mnk,mnl->mkl", design, design) + ridge * np.eye(design.shape[-1])
            rhs = np.einsum("mnk,cn->mkc", design, pts)  # (M, K, 2)
            coef = np.linalg.solve(gram, rhs)
            sse = total - np.einsum("mkc,mkc->m", rhs, coef)
            k = int(np.argmin(sse))
            if sse[k] < top[0]:
                top = (float(sse[k]), float(tau1), float(t2[k]))
        return top

    g1 = np.arange(tau1_range[0], tau1_range[1] + coarse_step_s, coarse_step_s)
    g2 = np.arange(tau2_range[0], tau2_range[1] + coarse_step_s, coarse_step_s)
    _, a, b = best(g1, g2)
    if not math.isfinite(a):
        return math.nan, math.nan
    # refine around the best pair, a decade of resolution at a time, down to step_s
    span = coarse_step_s
    while span > step_s * 1.001:
        fine = max(step_s, span / 5.0)
        f1 = np.arange(a - span, a + span + fine / 2, fine)
        f2 = np.arange(b - span, b + span + fine / 2, fine)
        _, a, b = best(f1, f2)
        span = fine
    return a, b


def whiten(x: np.ndarray, y: np.ndarray, covs: list[tuple[float, float, float]]) -> tuple[np.ndarray, np.ndarray]:
    """Map points by L⁻¹ (mean covariance = L Lᵀ) so their noise is isotropic; identity without covariances.

    The still–ramp–still model is preserved by any linear map, and after
    whitening an unweighted least-squares fit is the maximum-likelihood one.
    """
    if not covs:
        return x, y
    xx, xy, yy = np.mean(np.array(covs), axis=0)
    try:
        chol = np.linalg.cholesky(np.array([[xx, xy], [xy, yy]]))
    except np.linalg.LinAlgError:
        return x, y
    w = np.linalg.solve(chol, np.vstack([x, y]))
    return w[0], w[1]


@dataclass
class _Sample:
    t: float
    x: float
    y: float
    mx: float
    my: float
    valid: bool
    cov: tuple[float, float, float] | None = None  # measurement covariance (xx, xy, yy) [m²]


@dataclass
class _Hysteresis:
    moving: bool = False
    since: float | None = None  # when the pending change's condition first held


@dataclass
class _Active:
    samples: list[_Sample] = field(default_factory=list)
    motions: list[list[float]] = field(default_factory=list)  # [start, end (nan while moving)]
    lost_since: float | None = None


class GestureSegmenter:
    """Online gesture segmentation of one target's filtered track.

    Feed every filter output in stamp order with :meth:`feed`; it returns a
    :class:`Gesture` when one has just ended, else None. Counters
    (``dropped``) say why candidate gestures were not emitted.
    """

    def __init__(self, params: SegmentParams = SegmentParams()) -> None:
        self.params = params
        self.history: collections.deque[_Sample] = collections.deque()
        self.hyst = _Hysteresis()
        self.window: collections.deque[tuple[float, float, float]] = collections.deque()
        self.active: _Active | None = None
        self.dropped: collections.Counter[str] = collections.Counter()
        self.last_t: float | None = None
        self.last_stop_t: float | None = None  # coarse time the last motion ended [s]

    def reset(self) -> None:
        self.last_stop_t = None
        self.history.clear()
        self.window.clear()
        self.hyst = _Hysteresis()
        self.active = None
        self.last_t = None

    def _update_motion(self, s: _Sample, speed: float) -> tuple[str, float] | None:
        """Speed hysteresis; returns ("start"|"stop", time the change began) on a confirmed change."""
        p, h = self.params, self.hyst
        if not h.moving:
            if speed >= p.speed_on_m_s:
                h.since = s.t if h.since is None else h.since
                if s.t - h.since >= p.min_on_s:
                    h.moving, began, h.since = True, h.since, None
                    return "start", began
            else:
                h.since = None
        else:
            if speed <= p.speed_off_m_s:
                h.since = s.t if h.since is None else h.since
                if s.t - h.since >= p.min_off_s:
                    h.moving, began, h.since = False, h.since, None
                    return "stop", began
            else:
                h.since = None
        return None

    def window_speed(self) -> float:
        """Least-squares speed [m/s] of the filtered positions in the speed window (NaN if too few)."""
        if len(self.window) < 5:
            return math.nan
        arr = np.array(self.window)
        tc = arr[:, 0] - arr[:, 0].mean()
        den = float(tc @ tc)
        if den <= 0 or arr[-1, 0] - arr[0, 0] < 0.5 * self.params.speed_window_s:
            return math.nan
        return math.hypot(float(tc @ arr[:, 1]) / den, float(tc @ arr[:, 2]) / den)

    def feed(self, t: float, x: float, y: float, valid: bool = True,
             measured_xy: tuple[float, float] | None = None, measured_cov=None) -> Gesture | None:
        """Add one filtered sample (stamp [s], position [m]).

        ``valid`` False (coasting) samples are kept out of the motion logic
        and the trace. ``measured_xy`` is the raw measurement of this frame,
        used for the precise start/end fit (the filtered position if None);
        ``measured_cov`` its 2x2 covariance, used to weight x against y in that fit.
        """
        p = self.params
        if not all(math.isfinite(v) for v in (t, x, y)) or (self.last_t is not None and t < self.last_t):
            self.dropped["bad sample"] += 1
            return None
        self.last_t = t
        mx, my = (x, y) if measured_xy is None else measured_xy
        cov = None
        if measured_cov is not None:
            c = np.asarray(measured_cov, dtype=float).reshape(2, 2)
            if np.all(np.isfinite(c)) and c[0, 0] > 0 and c[1, 1] > 0:
                cov = (float(c[0, 0]), float(c[0, 1]), float(c[1, 1]))
        s = _Sample(t, x, y, float(mx), float(my), bool(valid), cov)
        if self.active is None:
            self.history.append(s)
            while self.history and t - self.history[0].t > p.history_s:
                self.history.popleft()
        else:
            self.active.samples.append(s)

        if not valid:
            if self.active is not None:
                self.active.lost_since = t if self.active.lost_since is None else self.active.lost_since
                if t - self.active.lost_since > p.max_lost_s:
                    self.dropped["target lost"] += 1
                    self._abandon()
            return None
        if self.active is not None:
            self.active.lost_since = None

        self.window.append((t, x, y))
        while t - self.window[0][0] > p.speed_window_s:
            self.window.popleft()
        speed = self.window_speed()
        change = None if math.isnan(speed) else self._update_motion(s, speed)
        if change is not None:
            kind, began = change
            if kind == "start":
                if self.active is None and self._still_lead_in(began):
                    self.active = _Active(samples=list(self.history))
                    self.history.clear()
                if self.active is not None:
                    self.active.motions.append([began, math.nan])
            else:
                self.last_stop_t = began
                if self.active is not None:
                    self.active.motions[-1][1] = began
        if self.active is None:
            return None
        start = self.active.motions[0][0]
        if t - start > p.max_gesture_s:
            self.dropped["too long"] += 1
            self._abandon()
            return None
        last_end = self.active.motions[-1][1]
        if not self.hyst.moving and math.isfinite(last_end) and t - last_end >= p.end_still_s:
            return self._finish()
        return None

    def _still_lead_in(self, began: float) -> bool:
        """True if the target was seen still for ``min_lead_still_s`` before motion that began at ``began``."""
        seen_from = self.history[0].t if self.history else began
        still_from = max(seen_from, self.last_stop_t if self.last_stop_t is not None else -math.inf)
        if began - still_from >= self.params.min_lead_still_s:
            return True
        self.dropped["no still lead-in"] += 1
        return False

    def _abandon(self) -> None:
        self.active = None
        self.hyst = _Hysteresis()
        self.history.clear()

    def _cruise_speed(self, t: np.ndarray, x: np.ndarray, y: np.ndarray, run: tuple[float, float]) -> float:
        """Speed [m/s] of one run between its fitted hinges: path length over duration (0 if unknown)."""
        a, b = run
        if not (math.isfinite(a) and math.isfinite(b)) or b - a <= 0.1:
            return 0.0
        inside = (t >= a) & (t <= b)
        return path_length_m(t[inside], x[inside], y[inside], self.params.path_sample_s) / (b - a)

    def _ramp(self, t, mx, my, motion, lo: float, hi: float) -> tuple[float, float]:
        """Fit one run of motion (coarse ``motion`` = (on, off)) with :func:`fit_ramp` on samples in [lo, hi]."""
        on, off = motion
        lag = self.params.speed_window_s
        sel = (t >= lo) & (t <= hi)
        if sel.sum() < 10:
            return math.nan, math.nan
        tau1 = (max(lo, on - lag - 0.5), on + 0.5)
        tau2 = (max(tau1[0] + 0.1, off - lag - 0.5), min(hi, off + 0.5))
        return fit_ramp(t[sel], mx[sel], my[sel], tau1, tau2, self.params.fit_step_s, drift=self.params.still_drift)

    def _finish(self) -> Gesture | None:
        p = self.params
        act = self.active
        self.active = None
        samples = [s for s in act.samples if s.valid]
        # keep the tail as history: the next gesture's leading stillness
        self.history = collections.deque(s for s in act.samples if s.t > act.motions[-1][1])
        if len(samples) < 10:
            self.dropped["too few points"] += 1
            return None
        t = np.array([s.t for s in samples])
        mx, my = whiten(np.array([s.mx for s in samples]), np.array([s.my for s in samples]),
                        [s.cov for s in samples if s.cov is not None])
        on0, off0 = act.motions[0]
        on_n, off_n = act.motions[-1]
        prev_t = t[0]
        # The coarse times lag the truth by up to about the speed window.
        lag = p.speed_window_s
        all_x = np.array([s.x for s in samples])
        all_y = np.array([s.y for s in samples])
        if len(act.motions) >= 2:
            # first and last runs are bounded by stills on both sides: fit each as a ramp
            first = self._ramp(t, mx, my, act.motions[0], lo=max(prev_t, on0 - p.fit_pre_s),
                               hi=act.motions[1][0] - lag)
            last = self._ramp(t, mx, my, act.motions[-1], lo=act.motions[-2][1], hi=off_n + p.fit_pre_s)
        else:  # one run (e.g. a circle): one-sided hinges near each end
            a = fit_onset(t, mx, my, max(prev_t, on0 - p.fit_pre_s),
                          max(on0 + 0.2, min(on0 + p.fit_post_s, off0 - lag)), p.fit_step_s)
            b = fit_stop(t, mx, my, min(off_n - lag - 0.2, max(on_n, off_n - lag - p.fit_post_s)),
                         off_n + p.fit_pre_s, p.fit_step_s)
            first = last = (a, b)
        t_start = first[0] if math.isfinite(first[0]) else on0
        t_stop = last[1] if math.isfinite(last[1]) else off_n
        # finite acceleration: a hinge sits mid-ramp; move it back to where the ramp began / ended
        if math.isfinite(p.accel_m_s2):
            t_start -= self._cruise_speed(t, all_x, all_y, first) / (2.0 * p.accel_m_s2)
        if math.isfinite(p.decel_m_s2):
            t_stop += self._cruise_speed(t, all_x, all_y, last) / (2.0 * p.decel_m_s2)
        moving = sum(e - b for b, e in act.motions)
        keep = (t >= t_start) & (t <= t_stop + p.final_turn_s)
        inside = (t >= t_start) & (t <= t_stop)
        path = path_length_m(t[inside], all_x[inside], all_y[inside], p.path_sample_s)
        if path < p.min_path_m:
            self.dropped["path too short"] += 1
            return None
        if moving < p.min_motion_s:
            self.dropped["too little motion"] += 1
            return None
        raw_x = np.array([s.mx for s in samples])
        raw_y = np.array([s.my for s in samples])
        before = (t >= t_start - 1.0) & (t <= t_start)
        after = (t >= t_stop) & (t <= t_stop + 1.0)
        if before.any() and after.any():
            gap = math.hypot(float(np.median(raw_x[after]) - np.median(raw_x[before])),
                             float(np.median(raw_y[after]) - np.median(raw_y[before])))
            if gap > p.max_closure_m:
                self.dropped["not a closed shape"] += 1
                return None
        return Gesture(t=t[keep], x=all_x[keep], y=all_y[keep], t_start=t_start, t_motion_end=t_stop,
                       t_end=t_stop + p.final_turn_s, path_m=path,
                       motions=tuple((float(b), float(e)) for b, e in act.motions))


def segment_track(t, x, y, valid=None, measured_x=None, measured_y=None, measured_cov=None,
                  params: SegmentParams = SegmentParams()) -> list[Gesture]:
    """Offline: every gesture in a whole filtered track (arrays of equal length; ``measured_cov`` (N, 2, 2))."""
    seg = GestureSegmenter(params)
    n = len(t)
    valid = np.ones(n, dtype=bool) if valid is None else np.asarray(valid, dtype=bool)
    out = []
    for i in range(n):
        meas = None if measured_x is None else (float(measured_x[i]), float(measured_y[i]))
        cov = None if measured_cov is None else measured_cov[i]
        g = seg.feed(float(t[i]), float(x[i]), float(y[i]), bool(valid[i]), meas, cov)
        if g is not None:
            out.append(g)
    return out
