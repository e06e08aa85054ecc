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
  ``end_still_s``, and is back where it began. A run not back where it began
  waits ``open_grace_s`` longer for more motion: the speed hysteresis (and
  the filter) see a slow side start late (at the code's slowest speeds, up
  to 2.7 s after it began) and, on a side along the line of sight, stop
  early, so a 4 s corner can look 7 s long. A run that is not closed when it ends is tried again from
  each pause of ``end_still_s`` or more in it (an approach, then the
  messenger's lead-in stillness, then its shape, taken for one run).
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
constant position on one side of the hinge, constant velocity on the other, by
exhaustive search of the hinge time (:mod:`services.track.hinge_fit`, with its
examples).
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass, field

import numpy as np

from services.track.hinge_fit import fit_onset, fit_ramp, fit_stop, path_length_m, whiten
from shared.equations import CORNER_RATE_RAD_S
from shared.messages import GestureTrace

# the hinge fits live in services.track.hinge_fit; imported from here as well, as they always were
__all__ = ["Gesture", "GestureSegmenter", "SegmentParams", "fit_onset", "fit_ramp", "fit_stop", "path_length_m",
           "segment_track", "whiten"]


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
    # [s] a run not back where it began waits this much longer than end_still_s for more motion: a corner seen
    # up to 8.5 s long (at the code's slowest speeds a side's onset is seen up to 2.7 s late, measured in the
    # simulator). An approach's run may then take in the first side; _finish splits it off again
    open_grace_s: float = 3.5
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
    # [s] the trace begins with the last still sample before the start, if it is no older than this: where the
    # shape began, even when frames were lost just as it set off (a starved detector left 1-2 s gaps), so the
    # classifier sees the shape closed. The classify service accepts samples up to LEAD_SLACK_S before t_start
    lead_sample_s: float = 3.0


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
            if t - last_end < p.end_still_s + p.open_grace_s and not self._back_where_it_began():
                return None  # not closed yet: a slow side may still be coming (see open_grace_s)
            return self._finish()
        return None

    def _back_where_it_began(self) -> bool:
        """Whether the active run's latest second of raw positions lies within ``max_closure_m`` of its
        start's (medians, as :meth:`_finish` tests the closure)."""
        act, p = self.active, self.params
        on0 = act.motions[0][0]
        valid = [s for s in act.samples if s.valid]
        if not valid:
            return False
        t_last = valid[-1].t
        before = [(s.mx, s.my) for s in valid if on0 - 1.0 <= s.t <= on0]
        after = [(s.mx, s.my) for s in valid if s.t >= t_last - 1.0]
        if not before or not after:
            return False
        b, a = np.median(np.array(before), axis=0), np.median(np.array(after), axis=0)
        return math.hypot(float(a[0] - b[0]), float(a[1] - b[1])) <= p.max_closure_m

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
        act = self.active
        self.active = None
        # keep the tail as history: the next gesture's leading stillness
        self.history = collections.deque(s for s in act.samples if s.t > act.motions[-1][1])
        gesture, why = self._judge(act)
        if why == "not a closed shape":
            # an approach and a shape taken for one run: the shape alone, from each long pause in it, in turn
            for k in range(1, len(act.motions)):
                if act.motions[k][0] - act.motions[k - 1][1] >= self.params.min_lead_still_s:
                    rest = _Active(samples=[s for s in act.samples if s.t >= act.motions[k - 1][1]],
                                   motions=act.motions[k:])
                    gesture, again = self._judge(rest)
                    if gesture is not None:
                        return gesture
        if why is not None:
            self.dropped[why] += 1
        return gesture

    def _judge(self, act: _Active) -> tuple[Gesture | None, str | None]:
        """The gesture a finished run makes, or None and why it is not one."""
        p = self.params
        samples = [s for s in act.samples if s.valid]
        if len(samples) < 10:
            return None, "too few points"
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
        lead = int(np.searchsorted(t, t_start, side="right")) - 1  # the last sample at or before the start
        t_from = t[lead] if lead >= 0 and t_start - t[lead] <= p.lead_sample_s else t_start
        keep = (t >= t_from) & (t <= t_stop + p.final_turn_s)
        inside = (t >= t_start) & (t <= t_stop)
        path = path_length_m(t[inside], all_x[inside], all_y[inside], p.path_sample_s)
        if path < p.min_path_m:
            return None, "path too short"
        if moving < p.min_motion_s:
            return None, "too little motion"
        raw_x = np.array([s.mx for s in samples])
        raw_y = np.array([s.my for s in samples])
        before = (t >= t_start - 1.0) & (t <= t_start)
        after = (t >= t_stop) & (t <= t_stop + 1.0)
        if before.any() and after.any():
            gap = math.hypot(float(np.median(raw_x[after]) - np.median(raw_x[before])),
                             float(np.median(raw_y[after]) - np.median(raw_y[before])))
            if gap > p.max_closure_m:
                return None, "not a closed shape"
        return Gesture(t=t[keep], x=all_x[keep], y=all_y[keep], t_start=t_start, t_motion_end=t_stop,
                       t_end=t_stop + p.final_turn_s, path_m=path,
                       motions=tuple((float(b), float(e)) for b, e in act.motions)), None


def segment_track(t, x, y, valid=None, measured_x=None, measured_y=None, measured_cov=None,
                  params: SegmentParams = SegmentParams()) -> list[Gesture]:
    """Offline: every gesture in a whole filtered track (arrays of equal length; ``measured_cov`` (N, 2, 2)).

    Examples
    --------
    A target still for 10 s, then three 1 m sides at 0.1 m/s with a 4 s
    turn after each, then still again (30 frames per second):

    >>> import numpy as np
    >>> t = np.arange(0, 62, 1 / 30)
    >>> times = [0, 10, 20, 24, 34, 38, 48, 62]  # [s] each corner reached and left
    >>> xs, ys = [0, 0, 1, 1, 0.5, 0.5, 0, 0], [0, 0, 0, 0, 0.866, 0.866, 0, 0]  # [m]
    >>> p = np.column_stack([np.interp(t, times, xs), np.interp(t, times, ys)])
    >>> (g,) = segment_track(t, p[:, 0], p[:, 1])
    >>> round(g.t_start), round(g.t_motion_end), round(g.path_m, 2)  # [s], [s], [m]
    (10, 48, 3.0)
    """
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
