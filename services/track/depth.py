"""The watched robot's distance from the depth pixels inside its detection box.

Two estimators share one interface, :func:`box_depth`:

``mean`` (the paper, §3.2.2)
    The mean of every nonzero depth pixel in the box. Background pixels
    (the floor and walls seen past the robot's sides) pull it far.
``robust`` (default)
    Keep the inner region of the box, drop zeros (stereo dropouts), NaNs
    and out-of-range values, histogram what is left and take the *nearest*
    well-populated mode: the robot is the nearest large surface in its own
    box, while floor and wall pixels lie behind it. The estimate is the
    median of the pixels in a slab from just before that mode to
    ``thickness_m`` behind it.

Depth images are optical-frame z (see :mod:`shared.camera`), ``uint16``
millimetres with 0 meaning "no reading" (``Image`` encoding ``depth_mm``);
float images in millimetres with NaN holes are accepted as well.

The noise model of an active-stereo camera (Intel RealSense D435,
:func:`d435_depth_rms_m`) lives here too: the simulator's synthetic frames
and the tracker's measurement noise both use it.

Examples
--------
>>> import numpy as np
>>> img = np.full((60, 80), 4000, dtype=np.uint16)      # a wall at 4 m
>>> img[20:50, 30:50] = 2000                             # the robot at 2 m
>>> img[25, 35] = 0                                      # a dropout
>>> est = box_depth(img, (28.0, 15.0, 52.0, 55.0))
>>> round(est.z_m, 3), est.method
(2.0, 'robust')
>>> round(box_depth(img, (28.0, 15.0, 52.0, 55.0), DepthParams(method="mean")).z_m, 2)
2.75
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

METHODS = ("robust", "mean")


class DepthUnavailable(ValueError):
    """No trustworthy depth in a box. ``reason`` is a short, stable counter name."""

    def __init__(self, reason: str, detail: str = "") -> None:
        super().__init__(f"{reason}: {detail}" if detail else reason)
        self.reason = reason


@dataclass(frozen=True)
class DepthParams:
    """Parameters of :func:`box_depth`."""

    method: str = "robust"  # "robust" (default) or "mean" (the paper)
    inner_fraction_x: float = 0.6  # robust: central fraction of the box width kept
    inner_fraction_y: float = 0.6  # robust: central fraction of the box height kept
    min_depth_m: float = 0.15  # readings nearer than this are invalid [m] (D435 min-Z is ~0.2 m)
    max_depth_m: float = 10.0  # readings farther than this are invalid [m]
    min_valid_pixels: int = 8  # fewer valid pixels than this -> no depth
    min_valid_fraction: float = 0.05  # ... or fewer than this fraction of the region
    bin_m: float = 0.03  # robust: histogram bin width at 0 m [m]
    bin_per_m: float = 0.025  # robust: extra bin width per metre of depth [m/m] (noise grows with z)
    min_mode_fraction: float = 0.12  # robust: the nearest mode must hold this share of the valid pixels
    thickness_m: float = 0.2  # robust: depth slab kept behind the mode [m]

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"depth method must be one of {METHODS}, not {self.method!r}")
        if not (0 < self.inner_fraction_x <= 1 and 0 < self.inner_fraction_y <= 1):
            raise ValueError("inner fractions must be in (0, 1]")
        if not 0 <= self.min_depth_m < self.max_depth_m:
            raise ValueError("need 0 <= min_depth_m < max_depth_m")


@dataclass(frozen=True)
class DepthEstimate:
    """The distance of one box's target.

    ``u_px``, ``v_px`` are the pixel the depth belongs to: the mean position
    of the pixels used (robust) or the box centre (mean).
    """

    z_m: float  # [m] optical depth of the target's visible surface
    u_px: float  # [px]
    v_px: float  # [px]
    n_pixels: int  # pixels the estimate used
    spread_m: float  # [m] robust spread (1.4826 * MAD) of those pixels
    method: str


@dataclass(frozen=True)
class D435Noise:
    """Depth noise of an active stereo camera: RMS(z) = z² s / (f b)."""

    subpixel_rms_px: float = 0.08  # s: disparity noise [px]
    baseline_m: float = 0.05  # b: stereo baseline [m]


def d435_depth_rms_m(z_m, focal_px: float, noise: D435Noise = D435Noise()):
    """RMS depth error [m] of a stereo camera at depth ``z_m`` [m].

    ``focal_px`` is the depth imager's focal length in pixels.

    >>> round(float(d435_depth_rms_m(2.0, 400.0)), 4)
    0.016
    """
    z = np.asarray(z_m, dtype=float)
    return z * z * noise.subpixel_rms_px / (focal_px * noise.baseline_m)


def clip_box(box, width: int, height: int) -> tuple[int, int, int, int]:
    """Integer pixel bounds ``(c0, r0, c1, r1)`` (end exclusive) of a box clipped to the image.

    Boxes follow the simulator's convention: ``x1`` is the first column,
    ``x2`` one past the last (pixel column i is centred on u = i).

    Raises :class:`DepthUnavailable` (``empty box``) when nothing is left.

    >>> clip_box((-5.0, 10.2, 20.0, 30.0), 16, 40)
    (0, 10, 16, 30)
    """
    x1, y1, x2, y2 = (float(b) for b in box)
    if not all(math.isfinite(b) for b in (x1, y1, x2, y2)):
        raise DepthUnavailable("empty box", "non-finite corners")
    c0, r0 = max(0, math.floor(x1)), max(0, math.floor(y1))
    c1, r1 = min(width, math.ceil(x2)), min(height, math.ceil(y2))
    if c1 <= c0 or r1 <= r0:
        raise DepthUnavailable("empty box", f"box {box} has no pixels in a {width}x{height} image")
    return c0, r0, c1, r1


def _inner(bounds: tuple[int, int, int, int], fx: float, fy: float) -> tuple[int, int, int, int]:
    c0, r0, c1, r1 = bounds
    w, h = c1 - c0, r1 - r0
    kw, kh = max(1, round(w * fx)), max(1, round(h * fy))
    cc, rr = c0 + (w - kw) // 2, r0 + (h - kh) // 2
    return cc, rr, cc + kw, rr + kh


def _valid_metres(region: np.ndarray, params: DepthParams) -> tuple[np.ndarray, np.ndarray]:
    """Depths [m] and a validity mask for a region of a millimetre image."""
    z = region.astype(float) * 1e-3
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(z) & (z >= params.min_depth_m) & (z <= params.max_depth_m)
    return z, ok


def nearest_mode_m(z_m: np.ndarray, params: DepthParams) -> float:
    """The centre [m] of the nearest histogram mode holding enough of the values.

    Bins widen with depth (``bin_m + bin_per_m * z``) like stereo noise does.
    Starting from the nearest bin whose 3-bin neighbourhood holds at least
    ``min_mode_fraction`` of the values, climb to the local maximum.

    >>> z = np.r_[np.full(40, 2.0), np.full(100, 3.5), [0.9]]   # speck, robot, wall
    >>> round(nearest_mode_m(z, DepthParams()), 1)
    2.0
    """
    z = np.sort(np.asarray(z_m, dtype=float))
    if z.size == 0:
        raise DepthUnavailable("no valid depth", "no values")
    width = params.bin_m + params.bin_per_m * float(np.median(z))
    edges = np.arange(z[0], z[-1] + width, width)
    if edges.size < 2:
        return float(np.median(z))
    counts, edges = np.histogram(z, bins=edges)
    near = np.convolve(counts, np.ones(3), mode="same")
    need = params.min_mode_fraction * z.size
    candidates = np.flatnonzero(near >= need)
    i = int(candidates[0]) if candidates.size else int(np.argmax(near))
    while i + 1 < counts.size and near[i + 1] >= near[i]:
        i += 1
    # the mode centre: the median of the values in the peak's 3-bin neighbourhood
    lo, hi = edges[max(0, i - 1)], edges[min(counts.size, i + 2)]
    sel = z[(z >= lo) & (z <= hi)]
    return float(np.median(sel)) if sel.size else float(0.5 * (edges[i] + edges[i + 1]))


def box_depth(depth_mm: np.ndarray, box, params: DepthParams = DepthParams()) -> DepthEstimate:
    """Estimate the optical depth [m] of the target inside ``box`` = (x1, y1, x2, y2) [px].

    Parameters
    ----------
    depth_mm : (H, W) array
        Depth image in millimetres (``uint16``, 0 = no reading; floats with
        NaN holes are accepted).
    box : sequence of 4 floats
        Detection box corners in pixels; it is clipped to the image.
    params : DepthParams
        ``method`` picks ``robust`` (default) or the paper's ``mean``.

    Returns
    -------
    DepthEstimate

    Raises
    ------
    DepthUnavailable
        ``empty box`` (no pixels inside the image), ``no valid depth``
        (too few valid pixels: all zero, NaN or out of range), ``bad depth image``.
    """
    img = np.asarray(depth_mm)
    if img.ndim != 2 or img.size == 0 or not (np.issubdtype(img.dtype, np.number)):
        raise DepthUnavailable("bad depth image", f"need a 2-D numeric array, got shape {img.shape} {img.dtype}")
    h, w = img.shape
    bounds = clip_box(box, w, h)
    if params.method == "robust":
        bounds = _inner(bounds, params.inner_fraction_x, params.inner_fraction_y)
    c0, r0, c1, r1 = bounds
    z, ok = _valid_metres(img[r0:r1, c0:c1], params)
    n_valid = int(ok.sum())
    if n_valid < params.min_valid_pixels or n_valid < params.min_valid_fraction * ok.size:
        raise DepthUnavailable("no valid depth", f"{n_valid} of {ok.size} pixels valid")
    rows, cols = np.nonzero(ok)
    values = z[ok]
    if params.method == "mean":
        keep = np.ones(values.size, dtype=bool)
        zhat = float(values.mean())
        u, v = 0.5 * (c0 + c1 - 1), 0.5 * (r0 + r1 - 1)
    else:
        mode = nearest_mode_m(values, params)
        width = params.bin_m + params.bin_per_m * mode
        keep = (values >= mode - 1.5 * width) & (values <= mode + params.thickness_m)
        zhat = float(np.median(values[keep]))
        # pixel column i has its centre at u = i (OpenCV's, and shared.camera's)
        u = float(c0 + cols[keep].mean())
        v = float(r0 + rows[keep].mean())
    used = values[keep]
    spread = float(1.4826 * np.median(np.abs(used - np.median(used))))
    return DepthEstimate(z_m=zhat, u_px=float(u), v_px=float(v), n_pixels=int(used.size), spread_m=spread,
                         method=params.method)
