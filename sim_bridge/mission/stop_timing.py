"""How fast a robot obeys the human's stop: two latencies from stamps the robot itself wrote (pure).

The clock starts when the human's arms *reach* the stop pose: the judge orders the body switch at sim time
``t_order`` (its newest truth stamp, which is at most one truth period behind the world) and the simulator
blends the limbs into the new pose over ``blend_s``, so the arms are there at ``t_order + blend_s``. Then

* **command latency** = stamp of the robot's first debounced ``stop`` (``pose/command``) - that moment;
* **zero-speed latency** = stamp of the first ``cmd_vel`` from which every command is zero - the ``stop``'s
  stamp (0 when the robot was not being driven at all).

Both stamps are the robot's sim clock (its newest sensor stamp), so neither figure depends on how fast the
machine ran the simulation. Targets (issue: stop, measured): command <= 0.5 s, zero speed <= 0.1 s.

Examples
--------
>>> t = stop_timing(t_order=10.0, blend_s=0.5, stop_stamps=[10.8, 10.9],
...                 cmd_vels=[(10.7, 0.3, 0.0), (10.85, 0.3, 0.1), (10.9, 0.0, 0.0), (11.0, 0.0, 0.0)])
>>> round(t.command_s, 3), round(t.zero_s, 3), t.met
(0.3, 0.1, True)
>>> stop_timing(10.0, 0.5, stop_stamps=[], cmd_vels=[]).heard
False
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

COMMAND_TARGET_S = 0.5  # [s] arms in the stop pose -> debounced stop command
ZERO_TARGET_S = 0.1  # [s] stop command -> zero commanded speed
ZERO_EPS = 1e-6  # [m/s], [rad/s] a command this small is zero


@dataclass(frozen=True)
class StopTiming:
    """One robot's two latencies [s]; NaN where it never heard the stop or never stopped commanding motion."""

    command_s: float
    zero_s: float

    @property
    def heard(self) -> bool:
        return not math.isnan(self.command_s)

    @property
    def met(self) -> bool:
        return (self.heard and self.command_s <= COMMAND_TARGET_S
                and not math.isnan(self.zero_s) and self.zero_s <= ZERO_TARGET_S)

    def as_dict(self) -> dict:
        def r(v: float) -> float | None:
            return None if math.isnan(v) else round(v, 3)

        return {"command_s": r(self.command_s), "zero_s": r(self.zero_s), "heard": self.heard, "met": self.met,
                "targets_s": {"command": COMMAND_TARGET_S, "zero": ZERO_TARGET_S}}


def stop_timing(t_order: float, blend_s: float, stop_stamps: Iterable[float],
                cmd_vels: Sequence[tuple[float, float, float]]) -> StopTiming:
    """Latencies of one robot (see the module docstring).

    Parameters
    ----------
    t_order : float
        Sim time [s] the judge ordered the stop pose.
    blend_s : float
        The simulator's body-pose blend [s].
    stop_stamps : iterable of float
        Stamps [s] of the robot's ``stop`` human commands.
    cmd_vels : sequence of (stamp [s], linear [m/s], angular [rad/s])
        The robot's velocity commands, in any order.
    """
    t_pose = t_order + blend_s
    heard = sorted(s for s in stop_stamps if s >= t_order)
    if not heard:
        return StopTiming(math.nan, math.nan)
    t_cmd = heard[0]
    after = sorted(c for c in cmd_vels if c[0] >= t_cmd - 1e-9)
    moving_before = [c for c in sorted(cmd_vels) if c[0] < t_cmd]
    was_driven = bool(moving_before) and _moving(moving_before[-1])
    if not after:  # nothing commanded since: at rest if it was, else unknown (never seen to stop)
        return StopTiming(t_cmd - t_pose, math.nan if was_driven else 0.0)
    last_moving = max((i for i, c in enumerate(after) if _moving(c)), default=-1)
    if last_moving == len(after) - 1:
        return StopTiming(t_cmd - t_pose, math.nan)  # still commanding motion at the end of the record
    if last_moving < 0:
        zero_s = (after[0][0] - t_cmd) if was_driven else 0.0
    else:
        zero_s = after[last_moving + 1][0] - t_cmd
    return StopTiming(t_cmd - t_pose, max(0.0, zero_s))


def _moving(cmd: tuple[float, float, float]) -> bool:
    return abs(cmd[1]) > ZERO_EPS or abs(cmd[2]) > ZERO_EPS
