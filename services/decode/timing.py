"""Whether a triangle's duration T can be trusted: its start and end must not fall in a hole in the observations.

T carries the distance (r = code.decode(T)). The segmenter places the start
and the end of the motion by fitting hinges to the samples around them; when
frames were lost there (a starved detector, an occlusion), the true instant
can lie anywhere in the hole, and so can T. With the paper's code r grows by
0.28 m per second of T, so a 7 s hole at the end (seen on a loaded 2-core
machine) put the goal 1.6 m too far. A goal the package robot is not sure of
is worse than none: it would drive somewhere wrong, while no goal leaves it
watching for the shape again.

The rule: the hole's length, turned into distance by the code's own slope
dr/dT (:attr:`GestureCode.metres_per_second`), must stay within ``max_error_m``.

Examples
--------
>>> import numpy as np
>>> t = np.r_[np.arange(0.0, 10.0, 0.1), np.arange(17.0, 30.0, 0.1)]  # no frame from 9.9 s to 17 s
>>> round(hole_s(t, 12.0), 2), round(hole_s(t, 5.05), 2)
(7.1, 0.1)
>>> timing_problem(t, t_start=1.0, t_end=17.0, code=GestureCode(), max_error_m=0.3)   # motion ended at 13 s
'the end of its motion fell in a 7.1 s gap in the observations: r uncertain by up to 1.97 m'
"""

from __future__ import annotations

import math

import numpy as np

from shared.gesture_code import GestureCode


def hole_s(t, instant: float) -> float:
    """Length [s] of the gap in the sorted sample times ``t`` that ``instant`` falls in.

    Between two samples it is the time between them; before the first
    sample, from ``instant`` to it; after the last, from the last to
    ``instant``. A sample exactly at ``instant`` gives 0.
    """
    t = np.asarray(t, dtype=float)
    if t.size == 0:
        return math.inf
    i = int(np.searchsorted(t, instant, side="left"))
    if i < t.size and t[i] == instant:
        return 0.0
    if i == 0:
        return float(t[0] - instant)
    if i == t.size:
        return float(instant - t[-1])
    return float(t[i] - t[i - 1])


def timing_problem(t, t_start: float, t_end: float, code: GestureCode, max_error_m: float) -> str | None:
    """Why the trace's T cannot be trusted, or None.

    ``t_end`` is the segmenter's: the end of the motion plus the unseen last
    corner turn, (2π/3)/ω_δ of the code.
    """
    motion_end = t_end - code.turning_s / 3.0  # the last of the three corner turns is not seen
    slope = code.metres_per_second
    for what, instant in (("start", t_start), ("end of its motion", motion_end)):
        gap = hole_s(t, instant)
        error = gap * slope
        if error > max_error_m:
            return (f"the {what} fell in a {gap:.1f} s gap in the observations: "
                    f"r uncertain by up to {error:.2f} m")
    return None
