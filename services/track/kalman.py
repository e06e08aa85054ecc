"""Constant-velocity Kalman tracking of one target on the ground plane (filterpy).

State ``(x, y, vx, vy)`` [m, m, m/s, m/s] in the observer's frame; the
measurement is the ground-plane position ``(x, y)`` with its own covariance
R per frame (from :func:`services.track.ground.ground_measurement`, i.e. the
D435 depth noise propagated to the floor). Process noise is the discrete
white-acceleration model (``filterpy.common.Q_discrete_white_noise``) with
standard deviation ``accel_sigma_m_s2``.

The tracker:

* **gates** each measurement by its squared Mahalanobis distance to the
  prediction (chi-square, 2 dof); a gated-out measurement counts as a miss,
  and after ``max_gate_rejects`` in a row the track re-initialises on the
  new measurement (the target really is elsewhere);
* **rides through** frames without a valid measurement (no detection,
  invalid depth): it predicts only, and reports ``valid=False`` once
  ``max_misses`` frames in a row had none;
* **resets** (forgets the target) after ``reset_after_s`` without a
  measurement; the next measurement starts a new track;
* refuses stamps older than its last one (``step`` returns None): the
  service reorders out-of-order detections before they get here.

Examples
--------
>>> trk = TargetTracker()
>>> R = np.eye(2) * 0.01**2
>>> [trk.step(t / 30, np.array([1.0 + 0.1 * t / 30, 0.0]), R).updated for t in range(3)]
[True, True, True]
>>> s = trk.step(3 / 30)            # a frame without a measurement: predict only
>>> s.updated, s.valid, round(s.x, 2)
(False, True, 1.01)
>>> trk.step(0.0) is None           # older than the last stamp
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter


@dataclass(frozen=True)
class KalmanParams:
    """Parameters of :class:`TargetTracker`."""

    accel_sigma_m_s2: float = 0.3  # white-acceleration process noise [m/s²]
    initial_velocity_sigma_m_s: float = 0.3  # prior on the speed of a new track [m/s]
    gate_chi2: float = 16.0  # squared Mahalanobis gate, 2 dof (99.97 %)
    max_gate_rejects: int = 8  # this many gated measurements in a row -> re-initialise
    max_misses: int = 5  # this many frames in a row without a measurement -> valid=False
    reset_after_s: float = 2.0  # no measurement for this long -> forget the track [s]
    max_dt_s: float = 1.0  # longest single prediction step [s]; longer gaps are split

    def __post_init__(self) -> None:
        if self.accel_sigma_m_s2 <= 0 or self.initial_velocity_sigma_m_s <= 0:
            raise ValueError("noise parameters must be > 0")
        if self.gate_chi2 <= 0 or self.max_misses < 1 or self.reset_after_s <= 0:
            raise ValueError("gate, max_misses and reset_after_s must be > 0")


@dataclass(frozen=True)
class TrackState:
    """The filter's belief after one step."""

    t: float  # [s] stamp
    x: float  # [m]
    y: float  # [m]
    vx: float  # [m/s]
    vy: float  # [m/s]
    covariance: np.ndarray  # (4, 4)
    valid: bool  # False while coasting for max_misses frames or more
    updated: bool  # this step used a measurement
    gated: bool  # this step's measurement was gated out
    reinitialised: bool  # this step started a new track

    @property
    def speed_m_s(self) -> float:
        return math.hypot(self.vx, self.vy)


def constant_velocity_filter(dt_s: float, params: KalmanParams) -> KalmanFilter:
    """A filterpy ``KalmanFilter`` for the (x, y, vx, vy) constant-velocity model at step ``dt_s``."""
    kf = KalmanFilter(dim_x=4, dim_z=2)
    kf.F = transition(dt_s)
    kf.H = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])
    kf.Q = process_noise(dt_s, params)
    return kf


def transition(dt_s: float) -> np.ndarray:
    """The constant-velocity state transition F for a step of ``dt_s`` [s]."""
    f = np.eye(4)
    f[0, 2] = f[1, 3] = dt_s
    return f


def process_noise(dt_s: float, params: KalmanParams) -> np.ndarray:
    """Discrete white-acceleration process noise Q for (x, y, vx, vy)."""
    return Q_discrete_white_noise(dim=2, dt=dt_s, var=params.accel_sigma_m_s2**2, block_size=2, order_by_dim=False)


class TargetTracker:
    """One target's constant-velocity Kalman filter with gating, coasting and reset.

    Call :meth:`step` once per camera frame, in stamp order, with the
    frame's measurement (or None when the frame gave none).
    """

    def __init__(self, params: KalmanParams = KalmanParams()) -> None:
        self.params = params
        self.kf: KalmanFilter | None = None
        self.t: float | None = None  # stamp of the last step [s]
        self.last_update_t: float | None = None  # stamp of the last accepted measurement [s]
        self.misses = 0  # frames in a row without an accepted measurement
        self.gate_rejects = 0  # measurements in a row gated out

    @property
    def active(self) -> bool:
        """True while a track exists."""
        return self.kf is not None

    def reset(self, forget_time: bool = False) -> None:
        """Forget the target (and, with ``forget_time``, the last stamp: a new time base)."""
        if forget_time:
            self.t = None
        self.kf = None
        self.last_update_t = None
        self.misses = 0
        self.gate_rejects = 0

    def _initialise(self, t: float, z: np.ndarray, r: np.ndarray) -> None:
        self.kf = constant_velocity_filter(0.0, self.params)
        self.kf.x = np.array([z[0], z[1], 0.0, 0.0])
        p = np.zeros((4, 4))
        p[:2, :2] = r
        p[2, 2] = p[3, 3] = self.params.initial_velocity_sigma_m_s**2
        self.kf.P = p
        self.last_update_t = t
        self.misses = 0
        self.gate_rejects = 0

    def _predict(self, dt: float) -> None:
        while dt > 1e-12:
            h = min(dt, self.params.max_dt_s)
            self.kf.predict(F=transition(h), Q=process_noise(h, self.params))
            dt -= h

    def mahalanobis2(self, z: np.ndarray, r: np.ndarray) -> float:
        """Squared Mahalanobis distance of a measurement to the current prediction."""
        innovation = np.asarray(z, dtype=float) - self.kf.H @ self.kf.x
        s = self.kf.H @ self.kf.P @ self.kf.H.T + r
        return float(innovation @ np.linalg.solve(s, innovation))

    def step(self, t: float, z: np.ndarray | None = None, r: np.ndarray | None = None) -> TrackState | None:
        """Advance to stamp ``t`` [s] and fuse measurement ``z`` = (x, y) [m] with covariance ``r`` (2x2).

        Returns the new state, or None when there is no track (nothing seen
        yet, or just reset) or ``t`` is older than the previous step.
        """
        if not math.isfinite(t) or (self.t is not None and t < self.t):
            return None
        if z is not None:
            z = np.asarray(z, dtype=float).reshape(2)
            r = np.asarray(r, dtype=float).reshape(2, 2)
            if not (np.all(np.isfinite(z)) and np.all(np.isfinite(r))):
                z = None
        dt = 0.0 if self.t is None else t - self.t
        self.t = t
        if (self.kf is not None and self.last_update_t is not None
                and t - self.last_update_t > self.params.reset_after_s):
            self.reset()
        reinit = gated = updated = False
        if self.kf is None:
            if z is None:
                return None
            self._initialise(t, z, r)
            reinit = updated = True
        else:
            self._predict(dt)
            if z is not None:
                if self.mahalanobis2(z, r) <= self.params.gate_chi2:
                    self.kf.update(z, R=r)
                    self.last_update_t = t
                    self.misses = 0
                    self.gate_rejects = 0
                    updated = True
                else:
                    gated = True
                    self.gate_rejects += 1
                    if self.gate_rejects >= self.params.max_gate_rejects:
                        self._initialise(t, z, r)
                        reinit = updated = True
                        gated = False
            if not updated:
                self.misses += 1
        x = self.kf.x
        return TrackState(t=t, x=float(x[0]), y=float(x[1]), vx=float(x[2]), vy=float(x[3]),
                          covariance=np.array(self.kf.P, dtype=float), valid=self.misses < self.params.max_misses,
                          updated=updated, gated=gated, reinitialised=reinit)
