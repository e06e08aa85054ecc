"""The decoded triangle against ground truth, for :class:`sim_bridge.mission.phases.MissionRunner`, which mixes
this class in (its judge, mission, intended goal and truth lookups): diagnostics of where a direction error came
from, never used to judge a phase.
"""

from __future__ import annotations

import math

import numpy as np

from shared.messages import Classification, Goal


class DecodeMeasure:
    """The first triangle's theta and r against truth (mixed into :class:`~sim_bridge.mission.phases.MissionRunner`)."""

    def _decode_measure(self, shape: Classification, goal: Goal) -> dict:
        """The decoded goal against ground truth: the theta and r the intended goal needed from where the
        package robot truly stood at the gesture's end, the theta the messenger truly drew (its true path over
        the gesture, in the package robot's true frame, fitted as the decoder fits), the decoded ones, and the
        goal's distance from the intended one [deg, m]. Fields it cannot compute are left out."""
        from services.decode.decoder import DecodeError, decode_arrays

        def deg(a: float) -> float:
            return math.degrees(math.remainder(a, 2 * math.pi))

        measure = {"theta_decoded_deg": deg(goal.theta_rad), "r_decoded_m": goal.r_m,
                   "goal_error_m": math.hypot(goal.x - self.intended[0], goal.y - self.intended[1])}
        trace = shape.trace
        truth, belief = self._truth_at(self.m.messenger, trace.t_start), self.judge.belief_at(self.m.messenger,
                                                                                            trace.t_start)
        if truth is not None and belief is not None:
            # its own localisation as it began to draw: the direction it drew is off by its yaw error plus
            # the bearing error its position error makes at the goal
            measure["messenger_position_error_m"] = math.dist(belief[:2], truth[:2])
            measure["messenger_yaw_error_deg"] = deg(belief[2] - truth[2])
        package = self._truth_at(self.m.package, trace.t_end)
        if package is None:
            return measure
        px, py, pyaw = package
        measure["theta_needed_deg"] = deg(math.atan2(self.intended[1] - py, self.intended[0] - px) - pyaw)
        measure["r_needed_m"] = math.hypot(self.intended[0] - px, self.intended[1] - py)
        with self.judge.seen.lock:
            messenger = [e for e in self.judge.seen.trails.get(self.m.messenger, [])
                         if trace.t_start <= e[0] <= trace.t_end]
        if len(messenger) >= 20:
            c, s_ = math.cos(pyaw), math.sin(pyaw)
            t = np.array([e[0] for e in messenger])
            dx, dy = np.array([e[1] - px for e in messenger]), np.array([e[2] - py for e in messenger])
            try:
                drawn = decode_arrays(t, c * dx + s_ * dy, -s_ * dx + c * dy, trace.t_start, trace.t_end)
                measure["theta_drawn_deg"] = deg(drawn.theta_rad)
            except DecodeError:
                pass
        return measure

    def _direction_budget(self, shape: Classification, goal: Goal) -> str:
        """Where a direction error came from (diagnostics, from ground truth; see :meth:`_decode_measure`)."""
        m = self.decode_measure or self._decode_measure(shape, goal)
        if "theta_drawn_deg" not in m:
            return "direction budget unknown"

        def deg(a: float) -> float:
            return math.remainder(a, 360.0)

        needed, drawn, decoded = m["theta_needed_deg"], m["theta_drawn_deg"], m["theta_decoded_deg"]
        own = (f"; the messenger believed itself {m['messenger_position_error_m']:.2f} m and "
               f"{m['messenger_yaw_error_deg']:+.1f} deg off" if "messenger_yaw_error_deg" in m else "")
        return (f"theta needed {needed:.1f}, drawn {drawn:.1f}, decoded {decoded:.1f} deg "
                f"(messenger {deg(drawn - needed):+.1f}, package robot {deg(decoded - drawn):+.1f}); "
                f"r needed {m['r_needed_m']:.2f} m{own}")
