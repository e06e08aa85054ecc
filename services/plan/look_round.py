"""Looking round for the messenger: an idle package robot turns a full circle on the spot now and then.

The messenger comes to the package robot (:mod:`services.dance.rendezvous`), but the package robot must see
it to square up and read its gesture, and it may have come up from behind. So when the package robot is
idle and has not seen a messenger for ``after_s``, it turns one full circle at ``rate_rad_s``, then holds
still for ``pause_s`` (a messenger on its way is easier to see from a robot that stands still), and again.
It only turns: it carries the package.

Examples
--------
>>> look = LookRound(after_s=6.0, rate_rad_s=0.5, pause_s=20.0)
>>> look.step(now=3.0, yaw=0.0, last_seen=0.0) is None         # seen 3 s ago: nothing to do
True
>>> look.step(now=7.0, yaw=0.0, last_seen=0.0)                  # 7 s: turn
0.5
>>> look.detail
'no messenger seen for 7 s: looking round for it'
>>> yaws = [k * 0.5 for k in range(1, 14)]                       # 13 steps of 0.5 rad: a full turn
>>> [look.step(7.0 + k, y, 0.0) for k, y in enumerate(yaws, 1)][-1] is None
True
>>> look.step(30.0, 6.5, 0.0) is None, look.step(41.0, 6.5, 0.0)   # paused 20 s, then turns again
(True, 0.5)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass
class LookRound:
    """When to turn on the spot to look for a messenger (see the module docstring)."""

    after_s: float  # [s] unseen this long: look round
    rate_rad_s: float  # [rad/s]
    pause_s: float  # [s] still between two turns
    detail: str = ""  # what it does, for the behaviour's status
    _turned: float | None = field(default=None, repr=False)  # [rad] so far in this turn (None: not turning)
    _yaw: float = field(default=0.0, repr=False)
    _done_at: float = field(default=-math.inf, repr=False)

    def seen(self) -> None:
        """A messenger was seen: stop looking."""
        self._turned = None

    def step(self, now: float, yaw: float, last_seen: float) -> float | None:
        """The turn rate [rad/s] now, or None to keep still (``last_seen``: when a messenger was last seen)."""
        if now - last_seen < self.after_s:
            self._turned = None
            return None
        if self._turned is None:
            if now - self._done_at < self.pause_s:
                return None
            self._turned, self._yaw = 0.0, yaw
            self.detail = f"no messenger seen for {now - last_seen:.0f} s: looking round for it"
        self._turned += abs(math.remainder(yaw - self._yaw, 2 * math.pi))
        self._yaw = yaw
        if self._turned >= 2 * math.pi - 1e-9:
            self._turned, self._done_at = None, now
            self.detail = (f"looked round: no messenger in sight for {now - last_seen:.0f} s; "
                           f"looking again in {self.pause_s:.0f} s")
            return None
        return self.rate_rad_s
