"""``waggle eval``: the paper's experiment (Table 2) in the simulator, with the whole pipeline in-process.

Per case, one deterministic :class:`~sim_bridge.world.World` (pymunk) holds the
package robot (observer, standing still, localised at its spawn pose) and
the messenger, which stands ``distance_m`` in front of it facing it head-on.
Every control tick (the camera rate, 30 Hz sim time by default):

1. the messenger's shape controller reads the messenger's **noisy odometry**
   and commands a velocity (closed loop on odometry only; see
   :mod:`sim_bridge.eval_messenger`, a temporary adapter until
   ``services/dance`` lands);
2. the world steps;
3. the package robot's camera renders RGB-D (:mod:`sim_bridge.render`, with
   the D435 depth noise model unless noise is off);
4. detect (the builtin ONNX detector; ``--detector truth`` uses the
   renderer's ground-truth boxes instead, clearly labelled in the output),
   then :class:`services.track.pipeline.TrackPipeline` (box depth -> ground
   plane -> Kalman -> gesture segmentation -> GestureTrace);
5. each GestureTrace is classified (:mod:`services.classify`, robust and the
   paper's bands) and decoded (:mod:`services.decode.decoder`, the default
   triangle fit and the paper's eqs. 8-9 estimator) with the paper's code
   ``r = k·T`` (k = 0.278 m/s) unless ``--code full_range``.

Nothing in steps 1-5 reads ground truth (except ``--detector truth``,
which is an option for diagnosis, never the default). Ground truth is read
only afterwards, to score: intended θ and r, the intended map goal, and, as
diagnostics, the triangle the messenger really drew and the time it really
took.

Errors (direction cases): ``e_theta`` = decoded θ − intended θ, wrapped,
degrees; ``e_r`` = decoded r − intended r [m]; ``e_d`` = distance between
decoded and intended map goals [m]. Each is summarised as the true RMSE
sqrt(mean e²) and in the form printed in the paper's eqs. 10-11,
(1/N)·sqrt(Σe²) (:func:`shared.equations.paper_form_error`), each labelled.

Cases
-----
* 64 direction cases: 16 directions in [−150°, 150°] (20° apart, so ±30° are
  included) × v ∈ {0.05, 0.08, 0.1, 0.2} m/s; intended r = k·T(v) (eq. 1, 7),
  stand-off 2.5 m.
* Shape trials: ``--shape-trials`` (30) per shape (triangle, square,
  circle), random orientation, turning sense, speed (of the four) and
  stand-off distance U(1.5, 4) m.

``--quick`` runs 8 direction cases with the camera at 15 Hz and 4 trials per
shape at 10 Hz (see :func:`build_cases`). The messenger's controller always runs at
``control_hz`` (60 Hz), whatever the camera rate.

Camera: 424x240 at 30 Hz by default, a RealSense D435 mode (the depth
noise model uses that mode's focal length, so it is noisier per pixel than
640x480). The builtin detector's input is 320x256, so a 640x480 frame would
be shrunk further than a 424x240 one before detection; 424x240 costs about
half the CPU of 640x480 per frame and gave the same errors on a 6-case check
(``--camera 640x480`` to rerun it).
"""

from .cli import main
from .grid import (
    DEFAULT_ESTIMATOR,
    DEV_DIRECTIONS_DEG,
    DIRECTIONS_DEG,
    ESTIMATOR_TEXT,
    ESTIMATORS,
    OBSERVER_POSE,
    PAPER_TABLE2,
    SHAPES,
    SPEEDS,
    SPLITS,
    TARGETS,
    Case,
    EvalParams,
    build_cases,
    intended,
    scenario_for,
)
from .runner import params_for, run_cases
from .summary import format_table, json_safe, summarize, write_plots
from .trial import run_case, theta_from_vertices

__all__ = [
    "DEFAULT_ESTIMATOR", "DEV_DIRECTIONS_DEG", "DIRECTIONS_DEG", "SPLITS", "ESTIMATORS", "ESTIMATOR_TEXT",
    "OBSERVER_POSE", "PAPER_TABLE2", "SHAPES", "SPEEDS", "TARGETS", "Case", "EvalParams", "build_cases", "format_table",
    "intended", "json_safe", "main", "params_for", "run_case", "run_cases", "scenario_for", "summarize",
    "theta_from_vertices", "write_plots",
]
