"""The messenger's shapes as timed segments (paper §3.1): :func:`plan_shape`.

A shape is a list of timed segments:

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
measures; :func:`_budget` lengthens a segment the rate and acceleration
limits cannot fit into its nominal time and takes the excess from the next
turn. :class:`services.dance.controller.DanceController` drives a plan.

The shapes are those of :data:`shared.vocabulary.SHAPES`; a shape added
there but not here is refused (``ValueError``), never drawn as another one.

Direction: θ is in the *package robot's* frame. After the approach the
messenger faces the package robot head-on, so in that frame its heading is
π (plus ``observer_yaw_offset_rad`` if the package robot is known not to
face the messenger), and α, the turn, is the same in every frame.

Examples
--------
>>> p = plan_shape("square", 0.0)
>>> [s.phase for s in p.segments][:3], round(p.gesture_duration_s, 6)   # 4 sides of 4 s, 4 corners of 3 s
(['lead_still', 'side_1', 'corner_1'], 28.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from shared import equations
from shared.gesture_code import triangle_plan
from shared.vocabulary import SHAPES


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
        a lagging base, a process starved past the base's 0.5 s command
        timeout) hands over at its *planned* end time, so the next one
        catches up and the lateness does not add up over the gesture: T
        carries the distance, 0.28 m per second. With 0.3 s, a 1 s stall on a
        side at 0.1 m/s drew T 0.6 s long; with 2 s, on time (tests/test_dance.py).
    observer_yaw_offset_rad : float
        The messenger's heading in the package robot's frame is π + this [rad].
    """

    side_m: float = equations.SIDE_M  # [m]
    circle_radius_m: float = 0.2  # [m]
    circle_speed_m_s: float = 0.1  # [m/s]
    square_speed_m_s: float = 0.1  # [m/s]
    corner_rate_rad_s: float = equations.CORNER_RATE_RAD_S  # [rad/s]
    align_rate_rad_s: float = equations.ALIGN_RATE_RAD_S  # [rad/s]
    # [s] still before the alignment turn. The track sees an approach stop up to 2.3 s late (its speed window),
    # and must see this robot still min_lead_still_s (4.5 s) before a side for it to start a gesture: 8 s
    # leaves 1.2 s to spare even with no alignment turn (6.5 s left 0.1 s)
    lead_still_s: float = 8.0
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
    resync_s: float = 2.0  # [s]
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
    shape : str
        One of :data:`shared.vocabulary.SHAPES`; ValueError for any other, or for one with no drawing here.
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
        raise ValueError(f"unknown shape {shape!r}: not one of {SHAPES}")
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
    first = float(equations.wrap_angle(theta_rad))
    if abs(first) > 1e-9:
        segs.append(turn(first, p.align_rate_rad_s, "align"))
    if shape == "square":
        v = p.square_speed_m_s
        for i in range(4):
            segs.append(Segment("line", p.side_m, p.side_m / v, f"side_{i + 1}"))
            segs.append(turn(sign * math.pi / 2.0, p.corner_rate_rad_s, f"corner_{i + 1}"))
    elif shape == "circle":
        v = p.circle_speed_m_s
        length = 2.0 * math.pi * p.circle_radius_m
        segs.append(Segment("arc", sign * 2.0 * math.pi, length / v, "circle", radius_m=p.circle_radius_m))
        hold = (2.0 * math.pi / 3.0) / p.corner_rate_rad_s  # like a final corner turn, for the segmenter
        segs.append(Segment("still", hold, hold, "final_hold"))
    else:  # in the vocabulary but with no drawing here: refuse rather than draw another shape
        raise ValueError(f"no drawing for shape {shape!r}: add its segments to plan_shape")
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

