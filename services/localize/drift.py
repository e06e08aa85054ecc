"""Odometry's systematic heading drift, learnt from the scan matches, so that dead reckoning between them bends less.

Wheel odometry turns a little as it drives straight (wheels of slightly different diameters): a heading error
that grows with distance, the same every metre, ``k`` radians per metre of signed travel. Scan matching
removes it wherever walls are in view; across open floor (a depot's, with a 3.5 m scanner) nothing does, and
a messenger 10 m past the last wall is 7-13 degrees off on the simulated odometry (0.7-1.3 deg/m).

Between two good matches the odometry turned ``dpsi_odom`` while the robot truly turned ``dpsi_map`` (the
matches' headings), over ``ds`` metres of odometry travel, so ``delta = dpsi_odom - dpsi_map = k ds + noise``.
:class:`HeadingDrift` fits ``k`` by weighted least squares through the origin over such pairs, forgetting
old ones by distance (odometry's error changes with load and floor), with each pair weighted by the inverse
of its variance: two matches' heading noise plus odometry's random walk over ``ds``. A pure turn (``ds`` = 0)
says nothing about ``k`` and adds nothing. The fit is used only after ``min_travel_m`` of matched driving and
is clamped to ``max_rate``; the localize service subtracts ``k ds`` from the heading as the robot drives.

Examples
--------
>>> import math
>>> drift = HeadingDrift()
>>> k = math.radians(1.0)                      # 1 deg/m to the left
>>> s = yaw_odom = 0.0
>>> for i in range(40):                        # 0.25 m steps, straight ahead on the map
...     drift.add_match(map_yaw=0.0, odom_yaw=yaw_odom, odom_s=s)
...     s += 0.25; yaw_odom += k * 0.25
>>> round(math.degrees(drift.rate), 3)
1.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class DriftParams:
    """How the drift is fitted and when it is trusted (units in the names)."""

    # matched travel before the fit is used: a metre or two of pairs fits the matches' own heading noise
    # (0.2-0.5 deg) as easily as the drift
    min_travel_m: float = 3.0
    forget_m: float = 30.0  # [m] a pair's weight decays by a factor e over this much later travel
    max_rate_deg_per_m: float = 3.0  # [deg/m] clamp: no working odometry drifts more (the sim draws 0.7-1.3)
    match_std_deg: float = 0.5  # [deg] heading noise of one match (python -m sim_bridge.checks.scan_match)
    walk_deg_per_sqrt_m: float = 0.15  # [deg/sqrt(m)] odometry's random walk in heading


class HeadingDrift:
    """Least-squares fit of odometry's heading drift ``rate`` [rad/m] from successive good scan matches."""

    def __init__(self, params: DriftParams | None = None) -> None:
        self.p = params or DriftParams()
        self._sxy = 0.0  # sum of w * delta * ds
        self._sxx = 0.0  # sum of w * ds^2
        self.travel_m = 0.0  # matched travel the fit has seen [m]
        self.outliers = 0  # pairs left out (see add_match)
        self._last: tuple[float, float, float] | None = None  # (map yaw, odom yaw, odom s) of the last match

    def add_match(self, map_yaw: float, odom_yaw: float, odom_s: float) -> None:
        """A good match: the robot's map heading [rad], its odometry heading [rad] and odometry's signed travel
        [m] at that moment."""
        last, self._last = self._last, (map_yaw, odom_yaw, odom_s)
        if last is None:
            return
        ds = odom_s - last[2]
        if ds == 0.0:
            return
        delta = math.remainder((odom_yaw - last[1]) - (map_yaw - last[0]), 2 * math.pi)
        var = (2.0 * math.radians(self.p.match_std_deg) ** 2
               + math.radians(self.p.walk_deg_per_sqrt_m) ** 2 * abs(ds))
        # a pair no working odometry could explain has a wrong fit at one end (a lost robot's): left out, or a
        # wrong heading would be fitted as drift and bent into every later metre of dead reckoning
        if abs(delta) > math.radians(self.p.max_rate_deg_per_m) * abs(ds) + 3.0 * math.sqrt(var):
            self.outliers += 1
            return
        keep = math.exp(-abs(ds) / self.p.forget_m)
        self._sxy = keep * self._sxy + delta * ds / var
        self._sxx = keep * self._sxx + ds * ds / var
        self.travel_m += abs(ds)

    def break_chain(self) -> None:
        """The next match starts a new pair (after the robot was lost: odometry may have jumped in between)."""
        self._last = None

    @property
    def rate(self) -> float:
        """The drift [rad per m of signed travel] to take off odometry's heading; 0 until it can be trusted."""
        if self.travel_m < self.p.min_travel_m or self._sxx <= 0.0:
            return 0.0
        limit = math.radians(self.p.max_rate_deg_per_m)
        return max(-limit, min(limit, self._sxy / self._sxx))
