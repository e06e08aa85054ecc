"""The messenger's gesture controllers: approach the package robot, then draw a shape (paper §3.1).

Everything here is pure: no I/O, no clock; the caller feeds odometry (and,
while approaching, detections) and gets velocity commands back.

Drawing (:class:`DanceController`)
----------------------------------
A shape is a list of timed segments (:func:`plan_shape`):

* ``still`` — stand; the track service needs the messenger seen still
  before and after a gesture (services/track/segment.py: ≥ 4.5 s before the
  first side, 5 s after the last), so the plan holds ``lead_still_s`` before
  the alignment turn and ``tail_still_s`` after the final corner turn;
* ``turn`` — in place: the alignment turn α at ω₁ = 15°/s, corners at
  ω_δ = 30°/s (triangle 3 × 120°, square 4 × 90°), always the shorter way
  (|α| ≤ 150° for triangles by :func:`shared.gesture_code.triangle_plan`);
* ``line`` — a side of a = 0.4 m at v (triangle: ``v = 1.2/(T − 12)`` from
  the gesture code, :mod:`shared.gesture_code`);
* ``arc`` — the circle, radius ``circle_radius_m`` at ``circle_speed_m_s``.

Each segment's duration is its nominal one — |angle|/ω, length/v — so the
whole triangle lasts exactly eq. 1's T, which is what the package robot
measures. To keep that true with acceleration limits, each segment follows a
*time-parameterised* trapezoidal reference whose peak rate is raised just
enough that the segment still ends on time (:func:`trapezoid_peak`), and the
controller closes the loop on odometry: feed-forward rate + P on the
odometry error to the reference (heading P on the sides, too). A segment
ends when its time is up and odometry says it arrived (or after a grace
period).

Direction: θ is in the *package robot's* frame. After the approach the
messenger faces the package robot head-on, so in that frame its heading is
π (plus ``observer_yaw_offset_rad`` if the package robot is known not to
face the messenger), and α, the turn, is the same in every frame.

Approach (:func:`approach_command`)
-----------------------------------
A P-controller on the package robot's detection in the messenger's camera:
bearing from the box centre, range from the box height (pinhole, known
robot height). Turn toward it; drive to ``standoff_m`` once roughly facing
it; done when within tolerance for ``settle_s``.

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
from dataclasses import dataclass, field, replace

from shared import geometry
from shared.gesture_code import triangle_plan
from shared.messages import CmdVel, GestureProgress, Odometry

SHAPES = ("triangle", "square", "circle")


@dataclass(frozen=True)
class DanceParams:
    """Shapes, timing and control gains of the messenger (units in the names).

    Parameters
    ----------
    side_m : float
        Triangle and square side a [m] (paper: 0.4).
    circle_radius_m : float
        Circle radius [m]; 0.2 m makes a circle as wide as the other shapes.
    circle_speed_m_s, square_speed_m_s : float
        Speeds of the non-coding shapes [m/s].
    corner_rate_rad_s, align_rate_rad_s : float
        ω_δ = 30°/s and ω₁ = 15°/s [rad/s].
    lead_still_s, tail_still_s : float
        Standing still before the alignment turn and after the last corner turn [s].
    accel_linear_m_s2, accel_angular_rad_s2 : float
        Accelerations of the reference profiles [m/s², rad/s²] (below the base's limits).
    k_along, k_angle, k_heading : float
        P gains [1/s]: along-track error, turn-angle error, heading error on sides.
    max_linear_m_s, max_angular_rad_s : float
        Command limits (TurtleBot3 Burger: 0.22 m/s, 2.84 rad/s).
    angle_tol_rad, along_tol_m : float
        A segment is finished when its time is up and its error is below these;
        what is left is corrected by the next segment, which is planned from
        the planned (not the measured) heading.
    grace_s : float
        Longest a segment may run past its time to reach its tolerance [s].
    resync_s : float
        A segment that ends at most this late [s] (control-tick quantisation,
        a lagging base) hands over at its *planned* end time, so the next one
        catches up and the lateness does not add up over the gesture.
    observer_yaw_offset_rad : float
        The messenger's heading in the package robot's frame is π + this [rad].
    """

    side_m: float = geometry.SIDE_M  # [m]
    circle_radius_m: float = 0.2  # [m]
    circle_speed_m_s: float = 0.1  # [m/s]
    square_speed_m_s: float = 0.1  # [m/s]
    corner_rate_rad_s: float = geometry.CORNER_RATE_RAD_S  # [rad/s]
    align_rate_rad_s: float = geometry.ALIGN_RATE_RAD_S  # [rad/s]
    lead_still_s: float = 6.5  # [s]
    tail_still_s: float = 2.5  # [s]
    accel_linear_m_s2: float = 0.8  # [m/s^2]
    accel_angular_rad_s2: float = 3.0  # [rad/s^2]
    k_along: float = 2.0  # [1/s]
    k_angle: float = 3.0  # [1/s]
    k_heading: float = 2.0  # [1/s]
    max_linear_m_s: float = 0.22  # [m/s]
    max_angular_rad_s: float = 2.84  # [rad/s]
    angle_tol_rad: float = math.radians(3.0)  # [rad]
    along_tol_m: float = 0.02  # [m]
    grace_s: float = 1.5  # [s]
    resync_s: float = 0.3  # [s]
    observer_yaw_offset_rad: float = 0.0  # [rad]


@dataclass(frozen=True)
class Segment:
    """One timed piece of a shape."""

    kind: str  # still | turn | line | arc
    amount: float  # still: s; turn: signed rad; line: m; arc: signed rad (turned)
    duration_s: float  # [s] nominal
    phase: str  # name for progress reports
    radius_m: float = 0.0  # arc radius [m]


@dataclass(frozen=True)
class ShapePlan:
    """A shape as segments, with what it tells."""

    shape: str
    segments: tuple[Segment, ...]
    theta_rad: float = math.nan  # triangle: direction told, package robot frame
    speed_m_s: float = 0.0  # [m/s]
    ccw: bool = True

    @property
    def total_s(self) -> float:
        return sum(s.duration_s for s in self.segments)

    @property
    def gesture_duration_s(self) -> float:
        """Eq. 1's T: from the first side to the end of the last corner turn [s]."""
        first = next((i for i, s in enumerate(self.segments) if s.kind in ("line", "arc")), None)
        if first is None:
            return 0.0
        last = max(i for i, s in enumerate(self.segments) if s.kind != "still" or s.phase == "final_hold")
        return sum(s.duration_s for s in self.segments[first:last + 1])


def plan_shape(shape: str, theta_rad: float = 0.0, speed_m_s: float = 0.1, params: DanceParams | None = None,
               ccw: bool | None = None) -> ShapePlan:
    """Plan a shape.

    Parameters
    ----------
    shape : {"triangle", "square", "circle"}
    theta_rad : float
        Triangle: the direction to tell, package robot frame [rad]. Square and
        circle: the first heading relative to the current one [rad] (so the
        shapes can be drawn at any orientation).
    speed_m_s : float
        Triangle side speed [m/s] (from the gesture code); ignored otherwise.
    ccw : bool, optional
        Square/circle turning sense (default counter-clockwise); a triangle's
        follows from θ.

    >>> p = plan_shape("triangle", math.radians(-90), 0.05)
    >>> [s.kind for s in p.segments][:4], round(math.degrees(p.segments[1].amount), 3), p.ccw
    (['still', 'turn', 'line', 'turn'], -60.0, False)
    >>> round(p.gesture_duration_s, 6)
    36.0
    """
    p = params or DanceParams()
    if shape not in SHAPES:
        raise ValueError(f"unknown shape {shape!r}")
    segs = [Segment("still", p.lead_still_s, p.lead_still_s, "lead_still")]

    def turn(angle: float, rate: float, phase: str) -> Segment:
        return Segment("turn", angle, abs(angle) / rate, phase)

    if shape == "triangle":
        if not speed_m_s > 0:
            raise ValueError("triangle speed must be > 0")
        heading = math.pi + p.observer_yaw_offset_rad
        alpha, ccw_t = triangle_plan(theta_rad, heading)
        sign = 1.0 if ccw_t else -1.0
        if abs(alpha) > 1e-9:
            segs.append(turn(alpha, p.align_rate_rad_s, "align"))
        for i in range(3):
            segs.append(Segment("line", p.side_m, p.side_m / speed_m_s, f"side_{i + 1}"))
            segs.append(turn(sign * 2.0 * math.pi / 3.0, p.corner_rate_rad_s, f"corner_{i + 1}"))
        segs.append(Segment("still", p.tail_still_s, p.tail_still_s, "tail_still"))
        return ShapePlan(shape, tuple(_budget(segs, p)), theta_rad=float(theta_rad), speed_m_s=speed_m_s, ccw=ccw_t)
    ccw = True if ccw is None else bool(ccw)
    sign = 1.0 if ccw else -1.0
    first = float(geometry.wrap_angle(theta_rad))
    if abs(first) > 1e-9:
        segs.append(turn(first, p.align_rate_rad_s, "align"))
    if shape == "square":
        v = p.square_speed_m_s
        for i in range(4):
            segs.append(Segment("line", p.side_m, p.side_m / v, f"side_{i + 1}"))
            segs.append(turn(sign * math.pi / 2.0, p.corner_rate_rad_s, f"corner_{i + 1}"))
    else:
        v = p.circle_speed_m_s
        length = 2.0 * math.pi * p.circle_radius_m
        segs.append(Segment("arc", sign * 2.0 * math.pi, length / v, "circle", radius_m=p.circle_radius_m))
        hold = (2.0 * math.pi / 3.0) / p.corner_rate_rad_s  # like a final corner turn, for the segmenter
        segs.append(Segment("still", hold, hold, "final_hold"))
    segs.append(Segment("still", p.tail_still_s, p.tail_still_s, "tail_still"))
    return ShapePlan(shape, tuple(_budget(segs, p)), speed_m_s=v, ccw=ccw)


def min_duration_s(amount: float, peak: float, accel: float) -> float:
    """Shortest time to cover ``amount`` from rest to rest with rate ≤ ``peak`` and ``accel`` [s]."""
    x = abs(amount)
    if x <= peak * peak / accel:
        return 2.0 * math.sqrt(x / accel)
    return x / peak + peak / accel


def _budget(segs: list[Segment], p: DanceParams) -> list[Segment]:
    """Give each moving segment at least its feasible time under the rate and acceleration limits
    (with 5 % headroom for the feedback), taking the excess from the next turn, so the gesture as a
    whole still lasts its nominal time (eq. 1) whenever the turns can spare it."""
    out, debt = [], 0.0
    for seg in segs:
        if seg.kind == "line":
            need = min_duration_s(seg.amount, 0.95 * p.max_linear_m_s, p.accel_linear_m_s2)
        elif seg.kind == "turn":
            need = min_duration_s(seg.amount, 0.95 * p.max_angular_rad_s, p.accel_angular_rad_s2)
        elif seg.kind == "arc":
            need = min_duration_s(seg.amount * seg.radius_m, 0.95 * p.max_linear_m_s, p.accel_linear_m_s2)
        else:
            need = 0.0
        duration = seg.duration_s
        if seg.kind == "turn" and debt > 0:
            take = min(debt, max(0.0, duration - 1.1 * need))
            duration -= take
            debt -= take
        if duration < need:
            debt += need - duration
            duration = need
        out.append(Segment(seg.kind, seg.amount, duration, seg.phase, seg.radius_m))
    return out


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
        return (max(-p.max_linear_m_s, min(p.max_linear_m_s, v)), max(-p.max_angular_rad_s, min(p.max_angular_rad_s, w)))

    def _run(self, seg: Segment, odom: Odometry, t: float) -> tuple[float, float] | None:
        p, st = self.params, self._state
        tau = t - st.t0
        late = tau >= seg.duration_s
        if seg.kind == "still":
            return None if late else (0.0, 0.0)
        if seg.kind == "turn":
            ref, rate = trapezoid_ref(tau, seg.amount, seg.duration_s, p.accel_angular_rad_s2)
            err = float(geometry.wrap_angle(st.yaw0 + ref - odom.yaw))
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
            heading_err = float(geometry.wrap_angle(h - odom.yaw)) - 2.0 * across  # back onto the line
            return self._clip(rate + p.k_along * err, p.k_heading * heading_err)
        if seg.kind == "arc":
            st.turned += float(geometry.wrap_angle(odom.yaw - st.last_yaw))
            st.last_yaw = odom.yaw
            ref, rate = trapezoid_ref(tau, seg.amount, seg.duration_s, p.accel_angular_rad_s2 * 0.25)
            err = ref - st.turned
            if late and (abs(err) < p.angle_tol_rad or tau > seg.duration_s + p.grace_s):
                return None
            w = rate + p.k_angle * err
            return self._clip(abs(rate) * seg.radius_m, w)
        raise ValueError(f"unknown segment kind {seg.kind!r}")


# --------------------------------------------------------------------------
# Approach
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class ApproachParams:
    """The approach P-controller (units in the names).

    Parameters
    ----------
    standoff_m : float
        Distance to stop at, camera to package robot [m].
    target_height_m : float
        Height of the package robot, for range from box height [m].
    k_bearing, k_range : float
        P gains [1/s].
    max_linear_m_s, max_angular_rad_s : float
        Limits during the approach.
    facing_tol_rad : float
        Drive forward only while the bearing is below this [rad].
    bearing_tol_rad, range_tol_m : float
        Done when both errors are below these...
    settle_s : float
        ...for this long [s].
    search_rate_rad_s : float
        Turn rate while the package robot is not seen [rad/s].
    """

    standoff_m: float = 2.5  # [m]
    target_height_m: float = 1.45  # [m] the simulator's package robot (sim_bridge.models.PACKAGE_HEIGHT_M)
    target_radius_m: float = 0.177  # [m] its footprint radius: box edges are its near surface, not its centre
    # The builtin detector's boxes stop short of the package robot's thin mast top: they span this fraction
    # of its height (median over renders, measured by `python -m services.dance.ranging_bench`).
    box_height_scale: float = 0.90
    k_bearing: float = 1.5  # [1/s]
    k_range: float = 0.4  # [1/s]
    max_linear_m_s: float = 0.15  # [m/s]
    max_angular_rad_s: float = 0.6  # [rad/s]
    facing_tol_rad: float = math.radians(15.0)  # [rad]
    bearing_tol_rad: float = math.radians(1.5)  # [rad]
    range_tol_m: float = 0.08  # [m]
    settle_s: float = 1.0  # [s]
    search_rate_rad_s: float = 0.3  # [rad/s]
    # Already this near when first seen (e.g. the package robot is following it): only turn to face it,
    # do not back away (a following package robot would follow it forever).
    accept_min_m: float = 2.0  # [m] (nearer, the package robot sees too little of the gesture: it backs off)
    accept_max_m: float = 2.6  # [m]


def bearing_range_from_box(x1: float, y1: float, x2: float, y2: float, fx: float, fy: float, cx: float,
                           target_height_m: float) -> tuple[float, float]:
    """Bearing [rad, left positive] and range [m] of a detected robot from its box (pinhole).

    >>> b, r = bearing_range_from_box(300, 100, 340, 340, 500, 500, 320, 1.2)
    >>> round(b, 6), round(r, 3)
    (0.0, 2.5)
    """
    u = 0.5 * (x1 + x2)
    bearing = math.atan2(cx - u, fx)
    h = max(y2 - y1, 1e-6)
    return bearing, fy * target_height_m / h


def target_from_box(x1: float, y1: float, x2: float, y2: float, info, target_height_m: float,
                    max_range_m: float = 15.0) -> tuple[float, float | None]:
    """Bearing [rad, left positive] and range [m, from the robot centre] of a detected robot.

    The range comes from where the box's bottom edge meets the floor
    (:func:`shared.camera.floor_intersection`, with the camera's mounting from
    ``info``, a CameraInfo); if that ray misses the floor, from the box's
    angular height and the robot's known height (pinhole), if its top is not
    cut. If the bottom is cut by the image edge the range is None: the robot
    is too close to see its foot (a cut box would give a wrong range).

    >>> import numpy as np
    >>> from shared.camera import intrinsics_from_fov, project
    >>> info = intrinsics_from_fov(640, 480, 62.2, mount_height_m=0.22, tilt_down_rad=math.radians(-12))
    >>> u, v, _ = project(np.array([[2.5, 0.0, 0.0], [2.5, 0.0, 1.45]]), info)   # robot foot and top, 2.5 m ahead
    >>> b, r = target_from_box(300, float(v[1]), 340, float(v[0]), info, 1.45)
    >>> round(b, 3), round(r, 3)
    (0.0, 2.5)
    """
    from shared.camera import floor_intersection, pixel_ray

    u = 0.5 * (x1 + x2)
    ray = pixel_ray(u, 0.5 * (y1 + y2), info)
    bearing = math.atan2(ray[1], ray[0])
    if y2 >= info.height - 2:  # the foot is below the image: too close
        return bearing, None
    foot = floor_intersection(u, y2, info)
    if foot is not None and 0.0 < foot[0] < max_range_m:
        return bearing, float(math.hypot(foot[0], foot[1]))
    if y1 > 2 and y2 - y1 > 1:
        top, bottom = pixel_ray(u, y1, info), pixel_ray(u, y2, info)
        # angular height of the box -> range for a robot of known height (small-angle pinhole)
        ang = math.atan2(top[2], math.hypot(top[0], top[1])) - math.atan2(bottom[2], math.hypot(bottom[0], bottom[1]))
        if ang > 1e-4:
            return bearing, float(target_height_m / (2.0 * math.tan(ang / 2.0)))
    return bearing, None


def range_package_robot(x1: float, y1: float, x2: float, y2: float, info, params: ApproachParams | None = None
                        ) -> tuple[float, float | None]:
    """Bearing [rad, left positive] and centre-to-centre range [m] of the package robot from its box.

    The box's height (:func:`shared.box_ranging.box_range_bearing`, with the height the detector's boxes
    really span and the robot's radius) when neither its top nor its bottom is cut by the image edge;
    otherwise :func:`target_from_box` (the floor under the box). From the messenger's camera 0.22 m up the
    floor ray is about three times as sensitive to box error (``python -m services.dance.ranging_bench``).

    >>> import numpy as np
    >>> from shared.camera import intrinsics_from_fov, project
    >>> info = intrinsics_from_fov(640, 480, 62.2, mount_height_m=0.22, tilt_down_rad=math.radians(-12))
    >>> p = ApproachParams(box_height_scale=1.0, target_radius_m=0.0)
    >>> u, v, _ = project(np.array([[2.5, 0.0, 0.0], [2.5, 0.0, 1.45]]), info)
    >>> b, r = range_package_robot(300, float(v[1]), 340, float(v[0]), info, p)
    >>> round(b, 3), round(r, 3)
    (0.0, 2.5)
    """
    from shared.box_ranging import box_range_bearing
    from shared.messages import Box

    p = params or ApproachParams()
    where = box_range_bearing(Box(label="package_robot", x1=x1, y1=y1, x2=x2, y2=y2), info,
                              p.target_height_m * p.box_height_scale, near_surface_m=p.target_radius_m)
    if where.method == "height" and math.isfinite(where.range_m):
        return where.bearing_rad, where.range_m
    bearing, rng = target_from_box(x1, y1, x2, y2, info, p.target_height_m)
    return bearing, (None if rng is None else rng + p.target_radius_m)


def approach_command(bearing_rad: float | None, range_m: float | None, params: ApproachParams | None = None
                     ) -> tuple[float, float, bool]:
    """One step of the approach: (linear [m/s], angular [rad/s], within tolerance now).

    ``bearing_rad`` None: the target is not seen, turn slowly to search.
    ``range_m`` None: seen but too close to range (it fills the view): back
    off slowly while turning toward it.

    >>> approach_command(0.2, 4.0)[1] > 0, approach_command(0.0, 2.5)[2], approach_command(0.0, None)[0] < 0
    (True, True, True)
    """
    p = params or ApproachParams()
    if bearing_rad is None or not math.isfinite(bearing_rad):
        return 0.0, p.search_rate_rad_s, False
    if range_m is None or not math.isfinite(range_m):
        w = max(-p.max_angular_rad_s, min(p.max_angular_rad_s, p.k_bearing * bearing_rad))
        return -min(0.05, p.max_linear_m_s), w, False
    w = max(-p.max_angular_rad_s, min(p.max_angular_rad_s, p.k_bearing * bearing_rad))
    err = range_m - p.standoff_m
    v = max(-p.max_linear_m_s, min(p.max_linear_m_s, p.k_range * err))
    if abs(bearing_rad) > p.facing_tol_rad:
        v = 0.0
    ok = abs(bearing_rad) < p.bearing_tol_rad and abs(err) < p.range_tol_m
    return (0.0 if ok else v), (0.0 if ok else w), ok


@dataclass
class Approach:
    """Stateful wrapper of :func:`approach_command`: done after ``settle_s`` within tolerance."""

    params: ApproachParams = field(default_factory=ApproachParams)
    _ok_since: float | None = None
    _target_m: float | None = None  # [m] the range to settle at, chosen when first ranged
    done: bool = False

    def step(self, bearing_rad: float | None, range_m: float | None, t: float) -> CmdVel:
        if self.done:
            return CmdVel(stamp=max(0.0, t))
        if self._target_m is None and range_m is not None and math.isfinite(range_m):
            p = self.params
            self._target_m = range_m if p.accept_min_m <= range_m <= p.accept_max_m else p.standoff_m
        params = self.params if self._target_m is None else replace(self.params, standoff_m=self._target_m)
        v, w, ok = approach_command(bearing_rad, range_m, params)
        if ok:
            self._ok_since = t if self._ok_since is None else self._ok_since
            if t - self._ok_since >= self.params.settle_s:
                self.done = True
        else:
            self._ok_since = None
        return CmdVel(linear=v, angular=w, stamp=max(0.0, t))


# --------------------------------------------------------------------------
# What to tell: a map target as a triangle in the package robot's frame
# --------------------------------------------------------------------------


def compose_pose(origin: tuple[float, float, float], local: tuple[float, float, float]) -> tuple[float, float, float]:
    """``origin ⊕ local``: a pose given in a frame whose map pose is ``origin`` (x, y, yaw), in the map.

    >>> [round(v, 6) for v in compose_pose((1.0, 2.0, math.pi / 2), (1.0, 0.0, 0.0))]
    [1.0, 3.0, 1.570796]
    """
    ox, oy, oyaw = origin
    x, y, yaw = local
    c, s = math.cos(oyaw), math.sin(oyaw)
    return ox + c * x - s * y, oy + s * x + c * y, float(geometry.wrap_angle(oyaw + yaw))


def target_in_package_frame(target_x: float, target_y: float, messenger_pose: tuple[float, float, float],
                            package_range_m: float, params: DanceParams | None = None) -> tuple[float, float]:
    """(r [m], θ [rad]) of a map target from the package robot, in the package robot's frame.

    After the approach the package robot stands ``package_range_m`` straight
    ahead of the messenger and (head-on) faces it: its yaw is the
    messenger's + π + ``observer_yaw_offset_rad``.

    >>> r, th = target_in_package_frame(0.0, 3.0, (2.0, 0.0, math.pi), 2.0)   # package at the origin facing +x
    >>> round(r, 6), round(math.degrees(th), 6)
    (3.0, 90.0)
    """
    p = params or DanceParams()
    mx, my, myaw = messenger_pose
    px, py = mx + package_range_m * math.cos(myaw), my + package_range_m * math.sin(myaw)
    pyaw = myaw + math.pi + p.observer_yaw_offset_rad
    r = math.hypot(target_x - px, target_y - py)
    theta = float(geometry.wrap_angle(math.atan2(target_y - py, target_x - px) - pyaw))
    return r, theta
