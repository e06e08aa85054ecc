"""The messenger's closed-loop shape drawing: :class:`DanceController` drives a :class:`ShapePlan` on odometry.

Everything here is pure: no I/O, no clock; the caller feeds odometry and
gets velocity commands back. The plan (:func:`plan_shape`,
:mod:`services.dance.shapes`) gives each segment its nominal time, so the
whole triangle lasts eq. 1's T. To keep that true with acceleration limits,
each segment follows a *time-parameterised* trapezoidal reference whose peak
rate is raised just enough that the segment still ends on time
(:func:`trapezoid_peak`), and the controller closes the loop on odometry:
feed-forward rate + P on the odometry error to the reference (heading P on
the sides, too). A segment ends when its time is up and odometry says it
arrived (or after a grace period).

The rest of the messenger is beside this module: the approach to the
package robot and ranging it from its box (:mod:`services.dance.approach`),
and where a map target lies in the package robot's frame
(:mod:`services.dance.frames`). :class:`DanceParams` and :func:`plan_shape`
are imported here too, for the callers that draw shapes (the service, the
evaluation, ``sim_check``).

Examples
--------
>>> from shared.messages import Odometry
>>> ctl = DanceController(plan_shape("triangle", theta_rad=math.radians(30), speed_m_s=0.1))
>>> cmd, prog = ctl.step(Odometry(stamp=0.0), 0.0)
>>> (cmd.linear, cmd.angular, prog.phase)          # first: stand still for the observer
(0.0, 0.0, 'lead_still')
>>> round(ctl.plan.gesture_duration_s, 6)          # eq. 1 for v = 0.1 m/s
24.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from services.dance.shapes import DanceParams, Segment, ShapePlan, plan_shape
from shared import equations
from shared.messages import CmdVel, GestureProgress, Odometry

__all__ = ["DanceController", "DanceParams", "Segment", "ShapePlan", "plan_shape", "trapezoid_peak", "trapezoid_ref"]


def trapezoid_peak(amount: float, duration_s: float, accel: float) -> float:
    """Peak rate of a trapezoidal profile that covers ``amount`` in exactly ``duration_s`` with ``accel``.

    Solves amount = w·(D − w/a); if even a triangle profile cannot make it,
    returns the triangle's peak (the segment then runs slightly long).

    >>> round(trapezoid_peak(0.4, 4.0, 0.8), 4)                 # 0.1 m/s nominal -> a little faster
    0.1033
    """
    a, d, x = float(accel), float(duration_s), abs(float(amount))
    if d <= 0 or x == 0:
        return 0.0
    disc = a * a * d * d - 4.0 * a * x
    if disc < 0:
        return math.sqrt(a * x)
    return (a * d - math.sqrt(disc)) / 2.0


def trapezoid_ref(tau: float, amount: float, duration_s: float, accel: float) -> tuple[float, float]:
    """(position, rate) of the trapezoidal reference at time ``tau`` into the segment (signed like amount)."""
    sign = 1.0 if amount >= 0 else -1.0
    x = abs(amount)
    w = trapezoid_peak(x, duration_s, accel)
    if w <= 0:
        return amount if tau >= 0 else 0.0, 0.0
    t_acc = w / accel
    d = max(duration_s, 2.0 * t_acc)
    tau = min(max(tau, 0.0), d)
    if tau < t_acc:
        pos, rate = 0.5 * accel * tau * tau, accel * tau
    elif tau <= d - t_acc:
        pos, rate = 0.5 * accel * t_acc * t_acc + w * (tau - t_acc), w
    else:
        rem = d - tau
        pos, rate = x - 0.5 * accel * rem * rem, accel * rem
    return sign * min(pos, x), sign * rate


@dataclass
class _SegState:
    t0: float
    x0: float
    y0: float
    yaw0: float  # planned heading at the segment start (odometry frame)
    turned: float = 0.0
    last_yaw: float = 0.0


@dataclass
class DanceController:
    """Closed-loop (odometry) executor of a :class:`ShapePlan`. Pure: call :meth:`step` every tick.

    ``step(odom, t)`` returns the velocity command and a GestureProgress;
    :meth:`abort` (a human "stop") makes every later command zero at once.
    """

    plan: ShapePlan
    params: DanceParams = field(default_factory=DanceParams)
    index: int = 0
    aborted: bool = False
    _state: _SegState | None = None
    _next_t0: float | None = None
    _planned_yaw: float | None = None
    _elapsed_before: float = 0.0
    _t_start: float | None = None

    @property
    def done(self) -> bool:
        return self.index >= len(self.plan.segments)

    def abort(self) -> None:
        """Stop now; the controller only answers zero from here on."""
        self.aborted = True

    def progress(self, t: float) -> GestureProgress:
        total = self.plan.total_s
        if self.done or self.aborted:
            frac = 1.0 if self.done else min(1.0, self._elapsed_before / total if total else 0.0)
            phase = "aborted" if self.aborted else "done"
        else:
            seg = self.plan.segments[self.index]
            into = 0.0 if self._state is None else min(seg.duration_s, max(0.0, t - self._state.t0))
            frac = min(1.0, (self._elapsed_before + into) / total) if total else 1.0
            phase = seg.phase
        return GestureProgress(shape=self.plan.shape, phase=phase, fraction=float(frac), done=self.done,
                               aborted=self.aborted, stamp=max(0.0, float(t)))

    def step(self, odom: Odometry, t: float) -> tuple[CmdVel, GestureProgress]:
        """Command for sim/sensor time ``t`` [s] given the latest odometry."""
        if self.aborted or self.done:
            return CmdVel(stamp=max(0.0, float(t))), self.progress(t)
        if self._t_start is None:
            self._t_start = t
        while not self.done:
            seg = self.plan.segments[self.index]
            if self._state is None:
                if self._planned_yaw is None:
                    self._planned_yaw = odom.yaw
                t0 = t if self._next_t0 is None else self._next_t0
                self._state = _SegState(t0, odom.x, odom.y, self._planned_yaw, 0.0, odom.yaw)
            cmd = self._run(seg, odom, t)
            if cmd is not None:
                return CmdVel(linear=cmd[0], angular=cmd[1], stamp=max(0.0, float(t))), self.progress(t)
            # segment finished: the next plans from the *planned* heading, so errors do not accumulate
            if seg.kind in ("turn", "arc"):
                self._planned_yaw = self._state.yaw0 + seg.amount
            planned_end = self._state.t0 + seg.duration_s
            self._next_t0 = planned_end if t - planned_end <= self.params.resync_s else t
            self._elapsed_before += seg.duration_s
            self.index += 1
            self._state = None
        return CmdVel(stamp=max(0.0, float(t))), self.progress(t)

    def _clip(self, v: float, w: float) -> tuple[float, float]:
        p = self.params
        return (max(-p.max_linear_m_s, min(p.max_linear_m_s, v)),
                max(-p.max_angular_rad_s, min(p.max_angular_rad_s, w)))

    def _run(self, seg: Segment, odom: Odometry, t: float) -> tuple[float, float] | None:
        p, st = self.params, self._state
        tau = t - st.t0
        late = tau >= seg.duration_s
        if seg.kind == "still":
            return None if late else (0.0, 0.0)
        if seg.kind == "turn":
            ref, rate = trapezoid_ref(tau, seg.amount, seg.duration_s, p.accel_angular_rad_s2)
            err = float(equations.wrap_angle(st.yaw0 + ref - odom.yaw))
            if late and (abs(err) < p.angle_tol_rad or tau > seg.duration_s + p.grace_s):
                return None
            return self._clip(0.0, rate + p.k_angle * err)
        if seg.kind == "line":
            h = st.yaw0
            dx, dy = odom.x - st.x0, odom.y - st.y0
            along = dx * math.cos(h) + dy * math.sin(h)
            across = -dx * math.sin(h) + dy * math.cos(h)
            ref, rate = trapezoid_ref(tau, seg.amount, seg.duration_s, p.accel_linear_m_s2)
            err = ref - along
            if late and (abs(err) < p.along_tol_m or tau > seg.duration_s + p.grace_s):
                return None
            heading_err = float(equations.wrap_angle(h - odom.yaw)) - 2.0 * across  # back onto the line
            return self._clip(rate + p.k_along * err, p.k_heading * heading_err)
        if seg.kind == "arc":
            st.turned += float(equations.wrap_angle(odom.yaw - st.last_yaw))
            st.last_yaw = odom.yaw
            ref, rate = trapezoid_ref(tau, seg.amount, seg.duration_s, p.accel_angular_rad_s2 * 0.25)
            err = ref - st.turned
            if late and (abs(err) < p.angle_tol_rad or tau > seg.duration_s + p.grace_s):
                return None
            # Catch up (or wait) along the arc itself: the speed follows the turn rate, so the curvature stays
            # 1/radius. Driving the reference speed while the angle catches up would cut across the circle
            # after a stall (a starved process, a command timeout) and leave it open.
            sign = 1.0 if seg.amount >= 0 else -1.0
            w = sign * max(0.0, sign * (rate + p.k_angle * err))  # never back along the arc
            v = abs(w) * seg.radius_m
            scale = min(1.0, p.max_linear_m_s / v if v > 0 else 1.0, p.max_angular_rad_s / abs(w) if w else 1.0)
            return v * scale, w * scale
        raise ValueError(f"unknown segment kind {seg.kind!r}")

