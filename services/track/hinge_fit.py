"""Hinge fits that time a gesture's start and end to a fraction of a frame, and the path length it covers.

The speed hysteresis of :mod:`services.track.segment` finds motion robustly but late; these pure functions then
fit the raw ground-plane measurements around each coarse time: constant position on one side of a hinge,
constant velocity on the other (:func:`fit_onset`, :func:`fit_stop`), or a whole run between two stills
(:func:`fit_ramp`), by exhaustive search of the hinge times.

Examples
--------
>>> import numpy as np
>>> t = np.arange(0, 6, 1 / 30)
>>> x = np.where(t < 2.0, 0.0, 0.05 * (t - 2.0))
>>> round(fit_onset(t, x, np.zeros_like(t), 0.0, 6.0), 2)
2.0
"""

from __future__ import annotations

import math

import numpy as np


def path_length_m(t, x, y, sample_s: float = 0.5) -> float:
    """Length [m] of the polyline through the points taken every ``sample_s`` [s] (and the last one).

    Summing every 30 Hz step would add up the measurement jitter of a
    still target; sampling coarsely keeps the length of the actual motion.

    >>> t = np.arange(0, 10.01, 0.1)
    >>> round(path_length_m(t, 0.1 * t, np.zeros_like(t)), 6)
    1.0
    """
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        return 0.0
    idx = [0]
    for i in range(1, t.size):
        if t[i] - t[idx[-1]] >= sample_s - 1e-9:
            idx.append(i)
    if idx[-1] != t.size - 1:
        idx.append(t.size - 1)
    px, py = np.asarray(x, float)[idx], np.asarray(y, float)[idx]
    return float(np.hypot(np.diff(px), np.diff(py)).sum())


def fit_onset(t, x, y, t_lo: float, t_hi: float, step_s: float = 0.002, min_side: int = 3) -> float:
    """Hinge time [s] of a track that is still before it and moves at constant velocity after it.

    Least squares over the samples with ``t_lo <= t <= t_hi``: for each
    candidate hinge τ the model p(t) = p₀ + w·max(0, t − τ) is linear in
    (p₀, w) for x and y; the τ with the smallest summed squared residual
    wins. Returns NaN with too few samples.
    """
    t = np.asarray(t, dtype=float)
    sel = (t >= t_lo) & (t <= t_hi)
    ts, xs, ys = t[sel], np.asarray(x, float)[sel], np.asarray(y, float)[sel]
    if ts.size < 2 * min_side:
        return math.nan
    lo, hi = ts[min_side - 1], ts[-min_side]
    if hi <= lo:
        return math.nan
    taus = np.arange(lo, hi + step_s, step_s)
    r = np.maximum(0.0, ts[None, :] - taus[:, None])  # (M, N)
    r_mean = r.mean(axis=1, keepdims=True)
    rc = r - r_mean
    var_r = (rc * rc).sum(axis=1)
    sse = np.zeros(taus.size)
    for p in (xs, ys):
        pc = p - p.mean()
        cov = rc @ pc
        with np.errstate(divide="ignore", invalid="ignore"):
            explained = np.where(var_r > 1e-15, cov * cov / var_r, 0.0)
        sse += (pc * pc).sum() - explained
    return float(taus[int(np.argmin(sse))])


def fit_stop(t, x, y, t_lo: float, t_hi: float, step_s: float = 0.002, min_side: int = 3) -> float:
    """Hinge time [s] of a track that moves at constant velocity before it and is still after it."""
    t = np.asarray(t, dtype=float)
    rev = slice(None, None, -1)
    tau = fit_onset(-t[rev], np.asarray(x, float)[rev], np.asarray(y, float)[rev], -t_hi, -t_lo, step_s, min_side)
    return -tau


def fit_ramp(t, x, y, tau1_range: tuple[float, float], tau2_range: tuple[float, float],
             step_s: float = 0.002, coarse_step_s: float = 0.05, drift: bool = False) -> tuple[float, float]:
    """Start and stop [s] of one straight run between two still periods.

    Model: p(t) = p₀ + w·clip(t − τ₁, 0, τ₂ − τ₁) for x and y: still, a constant
    velocity ramp, still again. Both still levels pin the ramp, so its ends
    are found more precisely than by a one-sided hinge. With ``drift`` the
    still parts may creep linearly (+ d₁·min(t − τ₁, 0) + d₂·max(t − τ₂, 0)):
    a box-shaped robot turning in place seems to move by a centimetre or two
    as its near face changes, which at 0.05 m/s would shift a constant-level
    hinge by tenths of a second. Exhaustive search over (τ₁, τ₂) on a coarse
    grid, then on finer grids around the best pair down to ``step_s``. Pass all samples of the
    window (still, ramp, still); returns (NaN, NaN) when there are too few.
    """
    t = np.asarray(t, dtype=float)
    pts = np.vstack([np.asarray(x, float), np.asarray(y, float)])  # (2, N)
    if t.size < 10:
        return math.nan, math.nan
    scale = max(1.0, float(np.ptp(t)))
    ridge = 1e-9 * t.size

    def best(taus1: np.ndarray, taus2: np.ndarray) -> tuple[float, float, float]:
        top = (math.inf, math.nan, math.nan)
        total = float((pts * pts).sum())
        for tau1 in taus1:
            t2 = taus2[taus2 > tau1 + 1e-6]
            if t2.size == 0:
                continue
            ramp = np.clip(t[None, :] - tau1, 0.0, (t2 - tau1)[:, None])  # (M, N)
            cols = [np.ones_like(ramp), ramp]
            if drift:
                cols.append(np.broadcast_to(np.minimum(t - tau1, 0.0)[None, :], ramp.shape) / scale)
                cols.append(np.maximum(t[None, :] - t2[:, None], 0.0) / scale)
            design = np.stack(cols, axis=-1)  # (M, N, K)
            gram = np.einsum("mnk,mnl->mkl", design, design) + ridge * np.eye(design.shape[-1])
            rhs = np.einsum("mnk,cn->mkc", design, pts)  # (M, K, 2)
            coef = np.linalg.solve(gram, rhs)
            sse = total - np.einsum("mkc,mkc->m", rhs, coef)
            k = int(np.argmin(sse))
            if sse[k] < top[0]:
                top = (float(sse[k]), float(tau1), float(t2[k]))
        return top

    g1 = np.arange(tau1_range[0], tau1_range[1] + coarse_step_s, coarse_step_s)
    g2 = np.arange(tau2_range[0], tau2_range[1] + coarse_step_s, coarse_step_s)
    _, a, b = best(g1, g2)
    if not math.isfinite(a):
        return math.nan, math.nan
    # refine around the best pair, a decade of resolution at a time, down to step_s
    span = coarse_step_s
    while span > step_s * 1.001:
        fine = max(step_s, span / 5.0)
        f1 = np.arange(a - span, a + span + fine / 2, fine)
        f2 = np.arange(b - span, b + span + fine / 2, fine)
        _, a, b = best(f1, f2)
        span = fine
    return a, b


def whiten(x: np.ndarray, y: np.ndarray, covs: list[tuple[float, float, float]]) -> tuple[np.ndarray, np.ndarray]:
    """Map points by L⁻¹ (mean covariance = L Lᵀ) so their noise is isotropic; identity without covariances.

    The still–ramp–still model is preserved by any linear map, and after
    whitening an unweighted least-squares fit is the maximum-likelihood one.
    """
    if not covs:
        return x, y
    xx, xy, yy = np.mean(np.array(covs), axis=0)
    try:
        chol = np.linalg.cholesky(np.array([[xx, xy], [xy, yy]]))
    except np.linalg.LinAlgError:
        return x, y
    w = np.linalg.solve(chol, np.vstack([x, y]))
    return w[0], w[1]
