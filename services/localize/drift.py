"""Odometry's systematic heading errors, learnt from the scan matches, so that dead reckoning between them bends less.

Wheel odometry turns a little as it drives straight (wheels of slightly different diameters): a heading error
that grows with distance, the same every metre, ``k`` radians per metre of signed travel. And it misjudges its
turns by a fixed fraction ``c`` (a wheel base a little off): a messenger that spins two full turns looking for
the other robot, on odometry 0.7 % short, is 5 degrees off after them (development seed 446 of the depot).
Scan matching removes both wherever walls are in view; across open floor (a depot's, with a 3.5 m scanner)
nothing does, and a messenger 10 m past the last wall is 7-13 degrees off on the simulated odometry
(0.7-1.3 deg/m).

Between two good matches the odometry turned ``dpsi_odom`` while the robot truly turned ``dpsi_map`` (the
matches' headings), over ``ds`` metres of odometry travel, so ``delta = dpsi_odom - dpsi_map = k ds +
c dpsi_odom + noise`` (``dpsi_odom`` unwrapped: a full turn counts). :class:`HeadingDrift` fits ``k`` and ``c``
by weighted least squares through the origin over such pairs, forgetting old ones by distance and turn
(odometry's error changes with load and floor), with each pair weighted by the inverse of its variance: two
matches' heading noise plus odometry's random walk over ``ds`` and ``dpsi_odom``. ``k`` is used only after
``min_travel_m`` of matched driving, ``c`` only after ``min_turn_rad`` of matched turning (until then the
other is fitted alone), both clamped; the localize service takes ``k ds + c dpsi_odom`` off the heading as the
robot moves.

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
>>> drift = HeadingDrift()
>>> yaw_odom = turned = 0.0
>>> for i in range(12):                        # turning on the spot, 90 deg between matches, odometry 1 % over
...     drift.add_match(map_yaw=math.remainder(i * math.pi / 2, 2 * math.pi), odom_yaw=yaw_odom, odom_s=0.0,
...                     odom_turn=turned)
...     yaw_odom += 1.01 * math.pi / 2; turned += 1.01 * math.pi / 2
>>> round(drift.turn_scale, 4), drift.rate
(0.0099, 0.0)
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
    # [rad] matched turning before the turn scale is used: one full turn holds the matches' noise to 0.3 %
    min_turn_rad: float = 2.0 * math.pi
    forget_m: float = 30.0  # [m] a pair's weight decays by a factor e over this much later travel
    forget_rad: float = 20.0 * math.pi  # [rad] ... and over this much later turning
    max_rate_deg_per_m: float = 3.0  # [deg/m] clamp: no working odometry drifts more (the sim draws 0.7-1.3)
    max_turn_scale: float = 0.03  # clamp: no working odometry misjudges its turns by more (the sim draws 0-1 %)
    match_std_deg: float = 0.5  # [deg] heading noise of one match (python -m sim_bridge.checks.scan_match)
    walk_deg_per_sqrt_m: float = 0.15  # [deg/sqrt(m)] odometry's random walk in heading
    walk_deg_per_sqrt_rad: float = 0.3  # [deg/sqrt(rad)] ... and while it turns


class HeadingDrift:
    """Least-squares fit of odometry's heading drift ``rate`` [rad/m] and turn error ``turn_scale`` from
    successive good scan matches."""

    def __init__(self, params: DriftParams | None = None) -> None:
        self.p = params or DriftParams()
        # weighted sums over the pairs: of ds^2, ds*dturn, dturn^2, delta*ds and delta*dturn
        self._s = [0.0] * 5
        self.travel_m = 0.0  # matched travel the fit has seen [m]
        self.turned_rad = 0.0  # matched turning the fit has seen [rad]
        self.outliers = 0  # pairs left out (see add_match)
        self._last: tuple[float, float, float, float] | None = None  # (map yaw, odom yaw, odom s, odom turn)

    def add_match(self, map_yaw: float, odom_yaw: float, odom_s: float, odom_turn: float = 0.0) -> None:
        """A good match: the robot's map heading [rad], its odometry heading [rad], odometry's signed travel
        [m] and its unwrapped turn [rad] (both counted from any fixed start) at that moment. A caller that
        does not count the turn passes none: only the drift is fitted then."""
        last, self._last = self._last, (map_yaw, odom_yaw, odom_s, odom_turn)
        if last is None:
            return
        ds, dturn = odom_s - last[2], odom_turn - last[3]
        if ds == 0.0 and dturn == 0.0:
            return
        delta = math.remainder((odom_yaw - last[1]) - (map_yaw - last[0]), 2 * math.pi)
        var = (2.0 * math.radians(self.p.match_std_deg) ** 2 + math.radians(self.p.walk_deg_per_sqrt_m) ** 2 * abs(ds)
               + math.radians(self.p.walk_deg_per_sqrt_rad) ** 2 * abs(dturn))
        # a pair no working odometry could explain has a wrong fit at one end (a lost robot's): left out, or a
        # wrong heading would be fitted as drift and bent into every later metre of dead reckoning
        if (abs(delta) > math.radians(self.p.max_rate_deg_per_m) * abs(ds) + self.p.max_turn_scale * abs(dturn)
                + 3.0 * math.sqrt(var)):
            self.outliers += 1
            return
        keep = math.exp(-abs(ds) / self.p.forget_m - abs(dturn) / self.p.forget_rad)
        terms = (ds * ds, ds * dturn, dturn * dturn, delta * ds, delta * dturn)
        self._s = [keep * old + term / var for old, term in zip(self._s, terms, strict=True)]
        self.travel_m += abs(ds)
        self.turned_rad += abs(dturn)

    def break_chain(self) -> None:
        """The next match starts a new pair (after the robot was lost: odometry may have jumped in between)."""
        self._last = None

    def fit(self) -> tuple[float, float]:
        """(``rate`` [rad/m], ``turn_scale``) from the sums in one solve: both jointly once both are trusted, else
        the trusted one alone (0 for one not trusted yet)."""
        sss, sst, stt, ssd, std = self._s
        use_k = self.travel_m >= self.p.min_travel_m and sss > 0.0
        use_c = self.turned_rad >= self.p.min_turn_rad and stt > 0.0
        det = sss * stt - sst * sst
        if use_k and use_c and det > 1e-9 * sss * stt:
            k, c = (stt * ssd - sst * std) / det, (sss * std - sst * ssd) / det
        elif use_k:
            k, c = ssd / sss, 0.0
        elif use_c:
            k, c = 0.0, std / stt
        else:
            return 0.0, 0.0
        limit = math.radians(self.p.max_rate_deg_per_m)
        return max(-limit, min(limit, k)), max(-self.p.max_turn_scale, min(self.p.max_turn_scale, c))

    @property
    def rate(self) -> float:
        """The drift [rad per m of signed travel] to take off odometry's heading; 0 until it can be trusted."""
        return self.fit()[0]

    @property
    def turn_scale(self) -> float:
        """The fraction of odometry's turn to take off its heading (0.01: it turns 1 % too far); 0 until it can be
        trusted."""
        return self.fit()[1]
