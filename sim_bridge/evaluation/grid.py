"""The evaluation's grid: settings, cases and the world of one case (the paper's section 4.1 experiment).

Two grids with disjoint seeds and directions: ``report`` is the published one (the paper's 16 directions in
[-150, 150] deg, seed 0); ``development`` (8 other directions, seed 1) is where defaults and thresholds are
chosen, so that no choice is made on the cases it is then scored on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from shared import equations
from shared.gesture_code import GestureCode
from shared.vocabulary import SHAPES  # the shapes scored (grid.SHAPES)

SPEEDS = (0.05, 0.08, 0.1, 0.2)  # [m/s] the paper's
DIRECTIONS_DEG = tuple(float(d) for d in np.linspace(-150.0, 150.0, 16))  # 20° apart: includes ±30°
#: Development directions: even multiples of 20 deg, none of them in DIRECTIONS_DEG (odd multiples of 10 deg).
DEV_DIRECTIONS_DEG = tuple(float(d) for d in np.linspace(-140.0, 140.0, 8))
#: grid name -> (seed, directions [deg]). Defaults are chosen on "development" and reported on "report".
SPLITS: dict[str, tuple[int, tuple[float, ...]]] = {"report": (0, DIRECTIONS_DEG),
                                                    "development": (1, DEV_DIRECTIONS_DEG)}
#: direction/distance estimators scored: the paper's eqs. 8-9 + segmenter T, the same with a time-average centroid
#: (the decoder's default), the triangle fit, and a candidate
ESTIMATORS = ("fit", "paper", "timed", "vertices")
DEFAULT_ESTIMATOR = "timed"
ESTIMATOR_TEXT = {"fit": "triangle fit (ends median, area centroid) and motion-timed T",
                  "paper": "the paper's eqs. 8-9 (5+5 end points, point mean) and the segmenter's T",
                  "timed": "decoder default: the paper's eqs. 8-9 with the centroid the path's time average, and "
                           "the segmenter's T",
                  "vertices": "candidate: theta from the three fitted corners, T as the fit"}
PAPER_TABLE2 = {  # constants quoted from the paper (Table 2, simulation column): NOT results
    "per_speed": {"0.05": (5.295, 0.391), "0.08": (6.378, 0.371), "0.1": (7.621, 0.343), "0.2": (8.542, 0.292)},
    "average": (6.959, 0.349),
    "e_r_sim": "~0", "e_r_exp_m": 1.006,
    "shape_accuracy_sim": 0.90, "shape_accuracy_exp": 0.933,
}
TARGETS = {"shape_accuracy": 0.99, "theta_deg": 2.5, "r_m": 0.10, "d_m": 0.30}
OBSERVER_POSE = (3.0, 3.0, 0.0)  # package robot in the builtin testbed: x [m], y [m], yaw [rad]


@dataclass(frozen=True)
class EvalParams:
    """Settings of one evaluation run (units in the names)."""

    noise: str = "default"  # "default" | "off": sensor (depth/RGB) and odometry noise
    detector: str = "builtin"  # "builtin" (ONNX) | "truth" (renderer ground-truth boxes; diagnosis only)
    rate_hz: float = 30.0  # [Hz] camera rate, sim time
    control_hz: float = 60.0  # [Hz] messenger control rate (a multiple of rate_hz is best), sim time
    width: int = 424  # [px] package robot camera: a D435 mode, and the builtin detector's input is 320x256
    height: int = 240  # [px]
    code: str = "paper"  # gesture distance code
    standoff_m: float = 2.5  # [m] direction cases
    max_wait_s: float = 15.0  # [s] after the drawing ends, wait this long for a gesture
    model: str | None = None  # builtin detector override (.onnx path)

    def __post_init__(self) -> None:
        if self.noise not in ("default", "off"):
            raise ValueError(f"noise must be default or off, not {self.noise!r}")
        if self.detector not in ("builtin", "truth"):
            raise ValueError(f"detector must be builtin or truth, not {self.detector!r}")
        if not 5.0 <= self.rate_hz <= 60.0:
            raise ValueError("rate_hz must lie in [5, 60]")


@dataclass(frozen=True)
class Case:
    """One trial."""

    index: int
    kind: str  # "direction" | "shape"
    shape: str
    theta_deg: float  # triangle: direction (observer frame); square/circle: first heading offset
    speed_m_s: float  # [m/s]
    distance_m: float  # [m] stand-off
    ccw: bool  # square/circle turning sense (triangle: from the plan)
    seed: int




def build_cases(seed: int = 0, quick: bool = False, shape_trials: int = 30, standoff_m: float = 2.5,
                directions_deg: tuple[float, ...] | None = None, speeds: tuple[float, ...] | None = None) -> list[Case]:
    """The direction cases then the shape trials, each with its own seed derived from ``seed``.

    ``quick``: directions (−150, −30, 30, 90) × speeds (0.1, 0.2) and ``shape_trials`` (default 4 there)
    per shape at 0.2 m/s.
    """
    if directions_deg is None:
        directions_deg = (-150.0, -30.0, 30.0, 90.0) if quick else DIRECTIONS_DEG
    if speeds is None:
        speeds = (0.1, 0.2) if quick else SPEEDS
    seeds = np.random.SeedSequence([int(seed), 20221]).generate_state(4096)
    cases: list[Case] = []
    for v in speeds:
        for d in directions_deg:
            i = len(cases)
            cases.append(Case(i, "direction", "triangle", float(d), float(v), float(standoff_m), True, int(seeds[i])))
    rng = np.random.default_rng([int(seed), 7])
    for _ in range(shape_trials):
        for shape in SHAPES:
            i = len(cases)
            theta = float(rng.uniform(-180.0, 180.0))
            v = 0.2 if quick else float(rng.choice(SPEEDS))
            dist = float(rng.uniform(1.5, 4.0))
            ccw = bool(rng.random() < 0.5)
            cases.append(Case(i, "shape", shape, theta, v, dist, ccw, int(seeds[i % 4096])))
    return cases


def scenario_for(case: Case, params: EvalParams) -> dict[str, Any]:
    """The world of one case: observer and messenger in the builtin testbed."""
    ox, oy, oyaw = OBSERVER_POSE
    mx, my = ox + case.distance_m * math.cos(oyaw), oy + case.distance_m * math.sin(oyaw)
    sc: dict[str, Any] = {
        "name": f"eval-{case.index}",
        "seed": int(case.seed % (2**31)),
        "map": "builtin:testbed",
        "physics_hz": 4.0 * _control_hz(params),  # whole physics steps per control tick
        "robots": [
            {"name": "package", "kind": "package", "pose": [ox, oy, math.degrees(oyaw)],
             "camera": {"width": params.width, "height": params.height, "rate_hz": params.rate_hz}},
            {"name": "messenger", "kind": "messenger", "pose": [mx, my, math.degrees(oyaw) + 180.0]},
        ],
    }
    if params.noise == "off":
        sc["odometry"] = {"scale_error": 0.0, "heading_drift_deg_per_m": 0.0, "turn_scale_error": 0.0,
                          "slip_std": 0.0, "noise_dist_m_per_sqrt_m": 0.0, "noise_yaw_deg_per_sqrt_m": 0.0,
                          "noise_yaw_deg_per_sqrt_rad": 0.0}
        sc["render"] = {"depth_noise": False, "edge_dropout": 0.0, "rgb_noise_std": 0.0}
    return sc


def _control_hz(params: EvalParams) -> float:
    """The control rate rounded to a whole multiple of the camera rate [Hz]."""
    return params.rate_hz * max(1, round(params.control_hz / params.rate_hz))


def intended(case: Case, code: GestureCode) -> tuple[float, float]:
    """Intended (r [m], θ [rad]) of a direction case: r = code.decode(T(v)) so the messenger drives at v."""
    t = float(equations.triangle_duration_s(case.speed_m_s))
    return code.decode(t), math.radians(case.theta_deg)
