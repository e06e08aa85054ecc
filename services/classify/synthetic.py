"""Simulated gesture traces: the messenger's drawn path, seen by the package robot.

Used to calibrate the classifier (``waggle classify calibrate``) and by the
tests of classify and decode. It models, in this order:

1. **the messenger's motion** (§3.1): turn-in-place and straight/arc
   primitives at the commanded rates, so the trace has the paper's timing
   (eq. 1) and its dwell at the corners;
2. **odometry-like drift**: the messenger closes its loops on wheel
   odometry, so it *believes* it drew the perfect shape; the real path
   differs by a wheel-scale error per primitive, a corner-turn error and a
   heading random walk along each side;
3. **the observer's sensing**: samples at ``rate_hz`` with timestamp jitter,
   RGB-D depth noise along the line of sight growing with range squared
   (σ = depth_sigma_m_at_1m·range²), lateral noise, dropouts (gaps of
   0.3–2 s where the detector lost the robot) and rare outliers.

Everything is in the observer's frame (x forward, y left, metres), as the
track service publishes it.

Examples
--------
>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> tr = synth_trace("triangle", rng, noise=NoiseModel.off(), theta_rad=0.5, speed_m_s=0.1)
>>> round(tr.duration_s, 6)                      # eq. 1: 3·0.4/0.1 + 12
24.0
>>> bool(len(tr.t) > 300), tr.shape
(True, 'triangle')
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from shared import equations
from shared.gesture_code import triangle_plan
from shared.vocabulary import SHAPES


@dataclass(frozen=True)
class ShapeSpec:
    """The messenger's gesture shapes (paper §3.1; circle and square of comparable size).

    Parameters
    ----------
    side_m : float
        Triangle and square side [m] (paper: 0.4 m).
    circle_radius_m : float
        Circle radius [m]; 0.2 m gives a 0.4 m wide circle, like the other shapes.
    corner_rate_rad_s : float
        Corner turn rate [rad/s] (30°/s).
    align_rate_rad_s : float
        Initial alignment turn rate [rad/s] (15°/s).
    """

    side_m: float = equations.SIDE_M  # [m]
    circle_radius_m: float = 0.2  # [m]
    corner_rate_rad_s: float = equations.CORNER_RATE_RAD_S  # [rad/s]
    align_rate_rad_s: float = equations.ALIGN_RATE_RAD_S  # [rad/s]


@dataclass(frozen=True)
class NoiseModel:
    """Drift and sensing noise; :meth:`off` gives a perfect trace.

    Parameters
    ----------
    scale_sigma : float
        Relative wheel-scale error per primitive (length and turn angle).
    heading_walk_rad_sqrt_m : float
        Heading random walk along straight and arc motion [rad/√m].
    depth_sigma_m_at_1m : float
        Depth noise at 1 m [m]; it grows with range² (structured-light / stereo RGB-D).
    lateral_sigma_m : float
        Noise across the line of sight [m].
    rate_hz : float
        Observer sample rate [Hz].
    time_jitter_s : float
        Timestamp jitter [s].
    dropout_per_s : float
        Rate of detector dropouts [1/s]; each loses 0.3–2 s of samples.
    outlier_prob : float
        Probability that a sample is an outlier.
    outlier_sigma_m : float
        Size of outliers [m].
    bias_sigma_m : float
        A slowly varying bias of the range (the tracker's lag and depth wobble) [m].
    """

    scale_sigma: float = 0.02
    heading_walk_rad_sqrt_m: float = 0.03  # [rad/sqrt(m)]
    depth_sigma_m_at_1m: float = 0.006  # [m]
    lateral_sigma_m: float = 0.008  # [m]
    rate_hz: float = 15.0  # [Hz]
    time_jitter_s: float = 0.004  # [s]
    dropout_per_s: float = 0.04  # [1/s]
    outlier_prob: float = 0.01
    outlier_sigma_m: float = 0.25  # [m]
    bias_sigma_m: float = 0.01  # [m]

    @classmethod
    def off(cls, rate_hz: float = 15.0) -> NoiseModel:
        """No drift, no noise, no dropouts (the algorithmic error alone)."""
        return cls(0.0, 0.0, 0.0, 0.0, rate_hz, 0.0, 0.0, 0.0, 0.0, 0.0)

    def scaled(self, factor: float) -> NoiseModel:
        """Every noise amplitude times ``factor`` (rates of events too); sample rate unchanged."""
        values = {f.name: getattr(self, f.name) * factor for f in dataclasses.fields(self) if f.name != "rate_hz"}
        return dataclasses.replace(self, **values)


@dataclass
class SynthTrace:
    """One simulated observation of a gesture, with its ground truth."""

    shape: str
    t: np.ndarray  # [s]
    x: np.ndarray  # [m] observer frame
    y: np.ndarray  # [m]
    true_x: np.ndarray  # [m] the real path at the sample times
    true_y: np.ndarray  # [m]
    theta_rad: float = math.nan  # intended vertex direction (triangles)
    true_theta_rad: float = math.nan  # vertex direction of the triangle actually drawn
    duration_s: float = 0.0  # [s] intended duration T (eq. 1), alignment turn excluded
    t_gesture_start: float = 0.0  # [s] end of the alignment turn
    t_gesture_end: float = 0.0  # [s] end of the last corner turn
    speed_m_s: float = 0.0  # [m/s]
    ccw: bool = True
    info: dict = field(default_factory=dict)


# --------------------------------------------------------------------------
# Motion
# --------------------------------------------------------------------------


def _primitives(shape: str, spec: ShapeSpec, speed: float, ccw: bool) -> list[tuple[str, float, float]]:
    """The shape as ("line", length, speed) / ("turn", angle, rate) / ("arc", angle, radius) steps."""
    sign = 1.0 if ccw else -1.0
    if shape == "triangle":
        out = []
        for _ in range(3):
            out += [("line", spec.side_m, speed), ("turn", sign * 2 * math.pi / 3, spec.corner_rate_rad_s)]
        return out
    if shape == "square":
        out = []
        for _ in range(4):
            out += [("line", spec.side_m, speed), ("turn", sign * math.pi / 2, spec.corner_rate_rad_s)]
        return out
    if shape == "circle":
        return [("arc", sign * 2 * math.pi, spec.circle_radius_m)]
    raise ValueError(f"unknown shape {shape!r}")


def _integrate(prims, x0, y0, h0, speed, dt, rng, noise: NoiseModel, t0=0.0):
    """Sample the real path of a primitive list at ``dt``; returns t, x, y, headings-at-line-starts."""
    ts, xs, ys = [t0], [x0], [y0]
    x, y, h, t = x0, y0, h0, t0
    line_headings = []
    for kind, a, b in prims:
        scale = 1.0 + (rng.normal(0.0, noise.scale_sigma) if noise.scale_sigma > 0 else 0.0)
        if kind == "turn":
            duration = abs(a) / b
            n = max(1, int(math.ceil(duration / dt)))
            h += a * scale
            for _ in range(n):
                t += duration / n
                ts.append(t), xs.append(x), ys.append(y)
            continue
        if kind == "line":
            length, v = a * scale, b
            omega = 0.0
            duration = a / v
        else:  # arc: the odometry believes it turned |a| on radius b at `speed`
            length = abs(a) * b * scale
            v = speed
            duration = abs(a) * b / v
            omega = a * scale / duration
        line_headings.append(h)
        n = max(1, int(math.ceil(duration / dt)))
        step = length / n
        walk = noise.heading_walk_rad_sqrt_m * math.sqrt(step)
        for _ in range(n):
            h += omega * duration / n + (rng.normal(0.0, walk) if walk > 0 else 0.0)
            x += step * math.cos(h)
            y += step * math.sin(h)
            t += duration / n
            ts.append(t), xs.append(x), ys.append(y)
    return np.array(ts), np.array(xs), np.array(ys), line_headings, t


def synth_trace(
    shape: str,
    rng: np.random.Generator,
    noise: NoiseModel | None = None,
    spec: ShapeSpec | None = None,
    theta_rad: float | None = None,
    speed_m_s: float = 0.1,
    range_m: float | None = None,
    bearing_rad: float | None = None,
    rotation_rad: float | None = None,
    pad_s: tuple[float, float] | None = None,
) -> SynthTrace:
    """Simulate one gesture and its observation.

    Parameters
    ----------
    shape : {"triangle", "square", "circle"}
    rng : numpy.random.Generator
    noise : NoiseModel, optional
        Default noise if None.
    spec : ShapeSpec, optional
    theta_rad : float, optional
        Triangle: the direction to tell, observer frame [rad]; random if None.
    speed_m_s : float
        Side (or circle) speed [m/s].
    range_m, bearing_rad : float, optional
        Where the messenger stands, from the observer [m], [rad]; random in
        1.5–4 m and ±20° if None.
    rotation_rad : float, optional
        Square/circle: initial turn before drawing [rad] (random if None),
        so the shape appears at any orientation.
    pad_s : (float, float), optional
        Seconds of standing still observed before the alignment turn and after
        the gesture; random 0–1.5 s each if None.

    Returns
    -------
    SynthTrace
    """
    noise = NoiseModel() if noise is None else noise
    spec = ShapeSpec() if spec is None else spec
    if shape not in SHAPES:
        raise ValueError(f"unknown shape {shape!r}")
    rng_range = float(rng.uniform(1.5, 4.0)) if range_m is None else float(range_m)
    bearing = float(rng.uniform(-0.35, 0.35)) if bearing_rad is None else float(bearing_rad)
    pads = (float(rng.uniform(0, 1.5)), float(rng.uniform(0, 1.5))) if pad_s is None else pad_s
    x0, y0 = rng_range * math.cos(bearing), rng_range * math.sin(bearing)
    h_face = bearing + math.pi  # facing the observer head-on
    if shape == "triangle":
        theta = float(rng.uniform(-math.pi, math.pi)) if theta_rad is None else float(theta_rad)
        alpha, ccw = triangle_plan(theta, h_face)
    else:
        theta = math.nan
        alpha = float(rng.uniform(-math.pi, math.pi)) if rotation_rad is None else float(rotation_rad)
        ccw = bool(rng.integers(0, 2))
    dt = 0.01  # [s] integration step
    # standing still, then the alignment turn
    t = pads[0]
    pre_t = np.linspace(0.0, pads[0], max(2, int(pads[0] / dt)))
    align = [("turn", alpha, spec.align_rate_rad_s)] if abs(alpha) > 1e-9 else []
    ta, xa, ya, _, t = _integrate(align, x0, y0, h_face, speed_m_s, dt, rng, noise, t0=t) if align else (
        np.array([t]), np.array([x0]), np.array([y0]), [], t)
    h_after = h_face + alpha * (1.0 + (rng.normal(0, noise.scale_sigma) if noise.scale_sigma > 0 else 0.0))
    t_start = t
    tg, xg, yg, line_headings, t_end = _integrate(_primitives(shape, spec, speed_m_s, ccw), x0, y0, h_after,
                                                   speed_m_s, dt, rng, noise, t0=t_start)
    post_t = np.linspace(t_end, t_end + pads[1], max(2, int(pads[1] / dt)))
    t_all = np.concatenate([pre_t, ta[1:], tg[1:], post_t[1:]])
    x_all = np.concatenate([np.full(pre_t.size, x0), xa[1:], xg[1:], np.full(post_t.size - 1, xg[-1])])
    y_all = np.concatenate([np.full(pre_t.size, y0), ya[1:], yg[1:], np.full(post_t.size - 1, yg[-1])])

    # observation
    period = 1.0 / noise.rate_hz
    t_obs = np.arange(t_all[0], t_all[-1], period)
    if noise.time_jitter_s > 0:
        t_obs = np.sort(t_obs + rng.normal(0.0, noise.time_jitter_s, t_obs.size))
        t_obs = np.clip(t_obs, t_all[0], t_all[-1])
    tx = np.interp(t_obs, t_all, x_all)
    ty = np.interp(t_obs, t_all, y_all)
    rng_obs = np.hypot(tx, ty)
    ux, uy = tx / rng_obs, ty / rng_obs  # line of sight
    n = t_obs.size
    radial = rng.normal(0.0, 1.0, n) * noise.depth_sigma_m_at_1m * rng_obs**2
    if noise.bias_sigma_m > 0:  # slowly varying range bias: AR(1) with a 2 s correlation time
        rho = math.exp(-period / 2.0)
        kicks = rng.normal(0.0, noise.bias_sigma_m * math.sqrt(1.0 - rho * rho), n)
        bias = np.empty(n)
        bias[0] = rng.normal(0.0, noise.bias_sigma_m)
        for i in range(1, n):
            bias[i] = rho * bias[i - 1] + kicks[i]
        radial += bias
    lateral = rng.normal(0.0, noise.lateral_sigma_m, n) if noise.lateral_sigma_m > 0 else np.zeros(n)
    ox = tx + radial * ux - lateral * uy
    oy = ty + radial * uy + lateral * ux
    if noise.outlier_prob > 0:
        bad = rng.random(n) < noise.outlier_prob
        ox[bad] += rng.normal(0.0, noise.outlier_sigma_m, bad.sum()) * ux[bad]
        oy[bad] += rng.normal(0.0, noise.outlier_sigma_m, bad.sum()) * uy[bad]
    keep = np.ones(n, dtype=bool)
    if noise.dropout_per_s > 0:
        span = t_obs[-1] - t_obs[0]
        for _ in range(rng.poisson(noise.dropout_per_s * span)):
            start = rng.uniform(t_obs[0] + 1.0, t_obs[-1] - 1.0) if span > 2 else t_obs[0]
            keep &= ~((t_obs >= start) & (t_obs < start + rng.uniform(0.3, 2.0)))
    true_theta = math.nan
    if shape == "triangle":
        # vertex direction of the triangle actually drawn: from the centroid of its three corners
        corners = _corner_points(tg, xg, yg, t_start, speed_m_s, spec)
        cx, cy = corners[:, 0].mean(), corners[:, 1].mean()
        true_theta = math.atan2(y0 - cy, x0 - cx)
    duration = (float(equations.triangle_duration_s(speed_m_s, spec.side_m, spec.corner_rate_rad_s))
                if shape == "triangle" else t_end - t_start)
    return SynthTrace(shape=shape, t=t_obs[keep], x=ox[keep], y=oy[keep], true_x=tx[keep], true_y=ty[keep],
                      theta_rad=theta, true_theta_rad=true_theta, duration_s=duration,
                      t_gesture_start=t_start, t_gesture_end=t_end, speed_m_s=speed_m_s, ccw=ccw,
                      info={"range_m": rng_range, "bearing_rad": bearing, "alpha_rad": alpha})


def _corner_points(t, x, y, t_start, speed, spec: ShapeSpec) -> np.ndarray:
    """The three drawn corners of a triangle: the positions at the start of each in-place turn."""
    moving = np.hypot(np.diff(x), np.diff(y)) > 1e-9
    # a corner is where motion stops
    stops = np.flatnonzero(moving[:-1] & ~moving[1:]) + 1
    pts = [(x[i], y[i]) for i in stops[:3]]
    while len(pts) < 3:
        pts.append((x[-1], y[-1]))
    return np.array(pts)
