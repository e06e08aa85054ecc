"""The gesture distance code shared by the messenger and the package robot.

A triangle gesture tells its distance by its duration ``T`` (eq. 1 of the
paper: ``T = 3a/v + 12 s`` for a = 0.4 m and 30°/s corners). Both robots
must agree on how ``T`` maps to a distance ``r``; they agree without any
network because both read the same ``gesture_code:`` section of the robot
config YAML (:func:`load_gesture_code`).

Two codes
---------
``paper``
    Eq. 7: ``r = k·T`` with ``k`` from eq. 6, ``k = d_max·v_ref / (12·(0.1 + v_ref))``
    = 0.278 m/s for d_max = 10 m and v_ref = 0.05 m/s. Since ``T > 12 s``
    always, it cannot express distances below ``12·k`` ≈ 3.3 m, and with a
    messenger limited to ``v_limit`` (TurtleBot3 Burger: 0.22 m/s) nothing
    below ``k·(12 + 3a/v_limit)`` ≈ 4.85 m.
``full_range``
    ``T = T0 + r/c`` (so ``r = c·(T − T0)``). The messenger's speed is
    ``v = 3a/(T − 12)``, which falls as ``T`` grows, so the speed limits pin the
    two ends of the range:

    * ``r = 0`` gives the shortest gesture and the fastest side speed, so
      ``T0 = 12 + 3a/v_max``;
    * ``r = d_max`` gives the longest gesture and the slowest speed, so
      ``T0 + d_max/c = 12 + 3a/v_min``, i.e. ``c = d_max / (3a/v_min − 3a/v_max)``.

    Defaults ``v_max = 0.20 m/s`` (10 % under the Burger's 0.22 m/s, so the
    closed-loop controller has headroom) and ``v_min = 0.05 m/s`` (the paper's
    slowest speed; slower sides drift more on odometry and take longer than
    36 s) give ``T0 = 18 s`` and ``c = 10/18 = 0.556 m/s``: every r in
    [0, 10] m is expressible, with the messenger between 0.05 and 0.2 m/s —
    exactly the speeds of the paper's experiment. A timing error of δT
    costs ``c·δT`` of distance, about twice the paper's ``k·δT``: the price
    of a range that starts at 0 instead of 5 m.

Examples
--------
>>> code = GestureCode()                       # the paper's code
>>> round(code.k_m_s, 3)
0.278
>>> round(code.decode(36.0), 3), round(code.speed_for_distance(10.0), 3)
(10.0, 0.05)
>>> full = GestureCode(name="full_range")
>>> full.t0_s, round(full.c_m_s, 4)
(18.0, 0.5556)
>>> round(full.encode(0.0), 3), round(full.encode(10.0), 3)
(18.0, 36.0)
>>> round(full.speed_for_distance(0.0), 3), round(full.speed_for_distance(10.0), 3)
(0.2, 0.05)
>>> round(full.decode(full.encode(3.7)), 6)
3.7
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from shared import equations

CODES = ("paper", "full_range")
#: TurtleBot3 Burger's top speed [m/s].
BURGER_MAX_SPEED_M_S = 0.22


class CodeRangeError(ValueError):
    """A distance (or duration) the code in use cannot express."""


@dataclass(frozen=True)
class GestureCode:
    """Settings of the distance code (one section of the robot config YAML).

    Parameters
    ----------
    name : {"paper", "full_range"}
        Which code: eq. 7 (``r = k·T``) or ``T = T0 + r/c``.
    d_max_m : float
        Largest distance the code must express [m] (paper: 10 m).
    v_ref_m_s : float
        Speed at which the paper evaluates eq. 6 [m/s] (paper: 0.05).
    v_min_m_s, v_max_m_s : float
        Side speeds at r = d_max and r = 0 for the full-range code [m/s].
    v_limit_m_s : float
        The messenger's hard speed limit [m/s] (TurtleBot3 Burger 0.22).
    side_m : float
        Triangle side a [m] (paper: 0.4).
    corner_rate_rad_s : float
        Corner turn rate ω_δ [rad/s] (paper: 30°/s).
    """

    name: str = "paper"
    d_max_m: float = 10.0  # [m]
    v_ref_m_s: float = 0.05  # [m/s]
    v_min_m_s: float = 0.05  # [m/s]
    v_max_m_s: float = 0.20  # [m/s]
    v_limit_m_s: float = BURGER_MAX_SPEED_M_S  # [m/s]
    side_m: float = equations.SIDE_M  # [m]
    corner_rate_rad_s: float = equations.CORNER_RATE_RAD_S  # [rad/s]

    def __post_init__(self) -> None:
        if self.name not in CODES:
            raise ValueError(f"gesture code {self.name!r} not one of {CODES}")
        for f in dataclasses.fields(self):
            if f.name != "name":
                value = getattr(self, f.name)
                if (isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value)
                        or value <= 0):
                    raise ValueError(f"gesture code: {f.name} must be a positive number, got {value!r}")
        if not self.v_min_m_s < self.v_max_m_s:
            raise ValueError("gesture code: v_min_m_s must be below v_max_m_s")
        if self.v_max_m_s > self.v_limit_m_s:
            raise ValueError(f"gesture code: v_max_m_s {self.v_max_m_s} exceeds the robot limit {self.v_limit_m_s}")

    # -- derived constants -------------------------------------------------
    @property
    def turning_s(self) -> float:
        """Time spent in the three corner turns [s] (12 s for 30°/s)."""
        return equations.turning_time_s(self.corner_rate_rad_s)

    @property
    def k_m_s(self) -> float:
        """Eq. 6 gain k [m/s] of the paper's code (for a = 0.4 m and 30°/s)."""
        # eq. 6 is written for a = 0.4 m, 30°/s; the general form is
        # k = d_max / T(v_ref) with T from eq. 1, which is identical for those values.
        return self.d_max_m / float(equations.triangle_duration_s(self.v_ref_m_s, self.side_m, self.corner_rate_rad_s))

    @property
    def t0_s(self) -> float:
        """Full-range code: gesture duration for r = 0 [s]."""
        return float(equations.triangle_duration_s(self.v_max_m_s, self.side_m, self.corner_rate_rad_s))

    @property
    def t_max_s(self) -> float:
        """Full-range code: gesture duration for r = d_max [s]."""
        return float(equations.triangle_duration_s(self.v_min_m_s, self.side_m, self.corner_rate_rad_s))

    @property
    def c_m_s(self) -> float:
        """Full-range code: metres of distance per second of duration [m/s]."""
        return self.d_max_m / (self.t_max_s - self.t0_s)

    @property
    def metres_per_second(self) -> float:
        """dr/dT [m/s]: distance told per second of duration (k for the paper's code, c for the full-range one)."""
        return self.k_m_s if self.name == "paper" else self.c_m_s

    @property
    def r_min_m(self) -> float:
        """Smallest distance the code can express within the speed limit [m]."""
        if self.name == "full_range":
            return 0.0
        return self.k_m_s * float(equations.triangle_duration_s(self.v_limit_m_s, self.side_m, self.corner_rate_rad_s))

    # -- the code ----------------------------------------------------------
    def encode(self, r_m: float) -> float:
        """Gesture duration T [s] that tells distance ``r_m`` [m].

        Raises
        ------
        CodeRangeError
            If ``r_m`` is negative, beyond ``d_max_m``, or (paper code) needs a
            side speed above the robot's limit.
        """
        r = float(r_m)
        if not math.isfinite(r) or r < 0 or r > self.d_max_m * (1 + 1e-9):
            raise CodeRangeError(f"distance {r_m!r} m outside [0, {self.d_max_m}] m")
        if self.name == "paper":
            if r < self.r_min_m * (1 - 1e-9):
                raise CodeRangeError(
                    f"the paper's code cannot express {r:.2f} m: it needs a side speed above "
                    f"{self.v_limit_m_s} m/s (shortest distance {self.r_min_m:.2f} m)")
            return r / self.k_m_s
        return self.t0_s + r / self.c_m_s

    def speed_for_distance(self, r_m: float) -> float:
        """The messenger's side speed v = 3a/(T − 12) [m/s] for distance ``r_m``."""
        return float(equations.speed_for_duration(self.encode(r_m), self.side_m, self.corner_rate_rad_s))

    def clamp_distance(self, r_m: float) -> float:
        """The nearest distance the code can express [m]."""
        return min(max(float(r_m), self.r_min_m), self.d_max_m)

    def decode(self, duration_s: float) -> float:
        """Distance r [m] told by a gesture of duration ``duration_s`` [s].

        Paper code: eq. 7, ``r = k·T`` (not clipped: that is the paper's
        decoder). Full-range code: ``r = c·(T − T0)``, clipped to [0, d_max].
        """
        t = float(duration_s)
        if not math.isfinite(t) or t <= 0:
            raise CodeRangeError(f"duration {duration_s!r} s must be a positive number")
        if self.name == "paper":
            return float(equations.distance_from_duration(t, self.k_m_s))
        return min(max(self.c_m_s * (t - self.t0_s), 0.0), self.d_max_m)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def gesture_code_from_mapping(data: Mapping[str, Any] | None) -> GestureCode:
    """Build a :class:`GestureCode` from a mapping; unknown keys are an error.

    >>> gesture_code_from_mapping({"name": "full_range", "v_min_m_s": 0.04}).t_max_s
    42.0
    >>> gesture_code_from_mapping({"nmae": "paper"})
    Traceback (most recent call last):
    ...
    ValueError: gesture_code: unknown setting(s) ['nmae']; known: ...
    """
    data = dict(data or {})
    known = {f.name for f in dataclasses.fields(GestureCode)}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ValueError(f"gesture_code: unknown setting(s) {unknown}; known: {sorted(known)}")
    return GestureCode(**data)


def load_gesture_code(path: str | Path | None) -> GestureCode:
    """Read the ``gesture_code:`` section of a robot config YAML (defaults if absent or no path).

    Raises ValueError (or OSError) with a one-line reason for a bad file.
    """
    if path is None:
        return GestureCode()
    import yaml

    try:
        with open(path, encoding="utf-8") as handle:
            doc = yaml.safe_load(handle) or {}
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from exc
    if not isinstance(doc, Mapping):
        raise ValueError(f"{path}: robot config must be a mapping")
    section = doc.get("gesture_code", {})
    if not isinstance(section, Mapping):
        raise ValueError(f"{path}: gesture_code must be a mapping")
    return gesture_code_from_mapping(section)


# --------------------------------------------------------------------------
# Triangle geometry of the gesture language (used by both robots)
# --------------------------------------------------------------------------

#: Angle between the first side's heading and the start vertex's direction
#: from the centroid, for a counter-clockwise equilateral triangle [rad].
#: The centroid lies 30° to the left of the first side, seen from the start
#: vertex, so the vertex points back at heading + 180° − 30° = heading + 150°.
VERTEX_OFFSET_RAD = math.radians(150.0)


def vertex_direction(first_heading_rad: float, ccw: bool) -> float:
    """Direction of the start vertex from the centroid [rad] for a triangle whose first side
    heads ``first_heading_rad`` and that turns counter-clockwise (``ccw``) or clockwise.

    >>> round(math.degrees(vertex_direction(math.pi, True)), 6)    # facing the observer, turning left
    30.0
    >>> round(math.degrees(vertex_direction(math.pi, False)), 6)
    -30.0
    """
    offset = -VERTEX_OFFSET_RAD if ccw else VERTEX_OFFSET_RAD
    return float(equations.wrap_angle(first_heading_rad + offset))


def triangle_plan(theta_rad: float, heading_rad: float) -> tuple[float, bool]:
    """Initial turn α and turning sense that draw a triangle telling direction ``theta_rad``.

    Both angles are in the same frame (the observer's, for the messenger:
    see services/dance). A counter-clockwise triangle needs its first side at
    θ + 150°, a clockwise one at θ − 150°; the plan takes whichever needs the
    smaller initial turn from ``heading_rad``, turning the shorter way round
    (|α| ≤ 180°). This is why θ = ±30° needs no initial turn (paper §5.2.3).

    Returns
    -------
    alpha_rad : float
        Signed initial turn [rad], counter-clockwise positive, in [−π, π).
    ccw : bool
        True if the corners turn counter-clockwise (left).

    >>> a, ccw = triangle_plan(math.radians(30), math.pi)
    >>> round(math.degrees(a), 6), ccw
    (0.0, True)
    >>> a, ccw = triangle_plan(math.radians(-90), math.pi)
    >>> round(math.degrees(a), 6), ccw
    (-60.0, False)
    """
    ccw_turn = float(equations.wrap_angle(theta_rad + VERTEX_OFFSET_RAD - heading_rad))
    cw_turn = float(equations.wrap_angle(theta_rad - VERTEX_OFFSET_RAD - heading_rad))
    if abs(ccw_turn) <= abs(cw_turn):
        return ccw_turn, True
    return cw_turn, False
