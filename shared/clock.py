"""Time for services: sim time from the clock key, or sensor time from message stamps.

Nothing in waggle measures a gesture with the receiver's wall clock: a
gesture's duration is the difference of the stamps of the frames that saw
it. :class:`StampClock` tracks the newest time a service has been told
about, from a ``Clock`` message (under the simulator) or from any message
stamp, and never runs backwards.

Examples
--------
>>> clock = StampClock()
>>> clock.observe(2.5); clock.observe(1.0); clock.now()
2.5
>>> clock.seen
True
"""

from __future__ import annotations

import math
import threading


class StampClock:
    """Monotonic 'now' [s] driven by observed stamps (sim or sensor time)."""

    def __init__(self) -> None:
        self._now = 0.0
        self._seen = False
        self._lock = threading.Lock()

    def observe(self, stamp: float) -> None:
        """Advance to ``stamp`` if it is newer; ignore non-finite or older stamps."""
        if not math.isfinite(stamp):
            return
        with self._lock:
            if stamp > self._now or not self._seen:
                self._now = max(self._now, stamp)
                self._seen = True

    def now(self) -> float:
        with self._lock:
            return self._now

    @property
    def seen(self) -> bool:
        """True once any time has been observed."""
        return self._seen
