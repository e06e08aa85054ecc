"""Squaring up to the messenger: the package robot's small sub-state machine that faces it head-on before a gesture.

The direction a triangle tells is relative to the package robot's heading,
and the messenger assumes the package robot faces it (as in the paper). So
once per gesture, when the messenger comes to rest in front of it after
moving (it is about to draw), the package robot turns until it faces it
head-on within a tight tolerance, then keeps still while it draws.

States: *waiting* (nothing to do), *moved* (the messenger moved since the
last gesture), *squaring* (turning to face it), *squared up* (faced it,
until the next gesture is read or it goes somewhere else). The behaviour
(:class:`services.plan.behaviour.Behaviour`) feeds it every messenger track
(:meth:`SquareUp.saw`) and, each tick it keeps the messenger in view, asks
it which bearing tolerance to turn to (:meth:`SquareUp.step`); a classified
gesture resets it (:meth:`SquareUp.reset`).

Examples
--------
>>> s = SquareUp(tolerance_rad=0.02, near_m=4.0, moved_m=1.0, moving_speed_m_s=0.03)
>>> s.saw((3.0, 0.0), speed_m_s=0.2)                 # the messenger drives up...
>>> s.step(bearing_rad=0.1, range_m=2.5, speed_m_s=0.0, messenger_at=(3.0, 0.0)).tolerance_rad   # ...and stops
0.02
>>> s.squaring, s.step(0.01, 2.5, 0.0, (3.0, 0.0)).notes[-1]
(True, 'facing the messenger head-on (+0.6 deg)')
>>> s.squared_up, s.step(0.1, 2.5, 0.0, (3.0, 0.0)).tolerance_rad   # squared up: no more head-on turning
(True, None)
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class SquareUpStep:
    """What one :meth:`SquareUp.step` asks of the behaviour."""

    tolerance_rad: float | None  # [rad] turn until the bearing is within this; None: not squaring up
    notes: tuple[str, ...] = ()  # worth a log line
    detail: str = ""  # the behaviour's new status detail, when there is one


class SquareUp:
    """Face a messenger that came to rest near by, head-on, once per gesture.

    Parameters
    ----------
    tolerance_rad : float
        Squared up once the messenger's bearing is within this [rad].
    near_m : float
        Only a messenger at rest this near is about to draw [m].
    moved_m : float
        A messenger this far from where it was squared up to went somewhere else [m] (gestures are smaller):
        square up again when it stops.
    moving_speed_m_s : float
        A tracked messenger at least this fast is moving [m/s]; slower, it is at rest.
    """

    def __init__(self, tolerance_rad: float, near_m: float, moved_m: float, moving_speed_m_s: float) -> None:
        self.tolerance_rad = tolerance_rad
        self.near_m = near_m
        self.moved_m = moved_m
        self.moving_speed_m_s = moving_speed_m_s
        self.moved = False  # the messenger moved since the last gesture was read
        self.squaring = False  # turning to face it head-on
        self.squared_up = False  # faced it (or it set off first) for this gesture
        self.squared_at: tuple[float, float] | None = None  # [m] map frame, where the messenger was squared up to

    def reset(self) -> None:
        """A gesture was read: square up again for the next one."""
        self.moved = self.squaring = self.squared_up = False

    def saw(self, seen_at: tuple[float, float] | None, speed_m_s: float) -> None:
        """A valid messenger track: where it is in the map frame [m] (None without a pose) and its speed [m/s]."""
        if (self.squared_up and seen_at is not None and self.squared_at is not None
                and math.dist(seen_at, self.squared_at) > self.moved_m):
            self.squared_up = False  # it went somewhere else (not a gesture): square up when it stops
        if speed_m_s >= self.moving_speed_m_s and not self.squared_up:
            self.moved = True

    def step(self, bearing_rad: float, range_m: float, speed_m_s: float,
             messenger_at: tuple[float, float] | None) -> SquareUpStep:
        """One tick with the messenger tracked: whether to turn to face it head-on, and how well.

        Parameters
        ----------
        bearing_rad, range_m : float
            The tracked messenger's bearing [rad] and range [m] (observer frame).
        speed_m_s : float
            Its speed [m/s]; below ``moving_speed_m_s`` it is at rest.
        messenger_at : tuple of float, optional
            Where the behaviour last saw it (map frame) [m], remembered as the spot squared up to.

        Returns
        -------
        SquareUpStep
            ``tolerance_rad`` is the bearing to turn to while squaring up (None otherwise: the behaviour only
            keeps it in view).
        """
        at_rest = speed_m_s < self.moving_speed_m_s
        if self.squaring and not at_rest:  # it set off before this robot faced it: keep still for the gesture
            self.squaring, self.squared_up, self.squared_at = False, True, messenger_at
            return SquareUpStep(None, (f"the messenger set off {math.degrees(bearing_rad):+.1f} deg off head-on",))
        if not (self.squaring or (not self.squared_up and self.moved and at_rest and range_m <= self.near_m)):
            return SquareUpStep(None)
        notes: list[str] = []
        if not self.squaring:
            notes.append(f"squaring up to the messenger at rest {range_m:.2f} m away, "
                         f"{math.degrees(bearing_rad):+.1f} deg off")
        self.squaring = True
        detail = ""
        if abs(bearing_rad) <= self.tolerance_rad:
            self.squaring, self.squared_up, self.squared_at = False, True, messenger_at
            detail = f"facing the messenger head-on ({math.degrees(bearing_rad):+.1f} deg)"
            notes.append(detail)
        return SquareUpStep(self.tolerance_rad, tuple(notes), detail)
