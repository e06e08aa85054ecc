"""``waggle decode --robot ID``: triangle gestures -> map goals.

Subscribes ``keys.shape(robot)`` (Classification, a bounded queue) and, for
each triangle classified with at least ``--min-confidence``, decodes the
carried trace (:func:`services.decode.decoder.decode_trace`) and publishes a
``Goal`` on ``keys.goal(robot)``. Squares, circles, unknown shapes, low
confidence, traces that cannot be decoded and traces without an observer
map pose give no goal (an unknown shape causes no motion).

The distance code comes from the ``gesture_code:`` section of the robot
config (``--config``), the same file section the messenger reads.
"""

from __future__ import annotations

import argparse
import math
import sys

from services.decode.decoder import DURATION_METHODS, THETA_METHODS, DecodeError, DecodeParams, decode_trace
from shared import keys
from shared.gesture_code import GestureCode, load_gesture_code
from shared.messages import Classification, Goal
from shared.service import Service, Transport, run_service, service_parser

NAME = "decode"


class DecodeService(Service):
    """Decode triangle classifications into goals (thin wrapper over the pure decoder)."""

    def __init__(self, transport: Transport, robot: str, code: GestureCode, params: DecodeParams,
                 min_confidence: float = 0.7, worker: str | None = None) -> None:
        super().__init__(transport, robot, NAME, worker)
        self.code = code
        self.params = params
        self.min_confidence = min_confidence
        self.shapes = self.queue(keys.shape(robot), Classification, maxlen=8, drives_clock=True)

    def handle(self, msg: Classification) -> Goal | None:
        """Decode one classification; returns the published goal or None."""
        if msg.shape != "triangle":
            self.log.info("%s gesture: no goal", msg.shape)
            return None
        if msg.confidence < self.min_confidence:
            self.log.info("triangle with confidence %.2f < %.2f: no goal", msg.confidence, self.min_confidence)
            return None
        trace = msg.trace
        if not all(math.isfinite(v) for v in (trace.observer_x, trace.observer_y, trace.observer_yaw)):
            self.reject("no observer pose", "triangle trace without the observer's map pose")
            return None
        try:
            d = decode_trace(trace, self.code, self.params)
        except DecodeError as exc:
            self.reject("undecodable triangle", str(exc))
            return None
        goal = Goal(x=d.goal_x, y=d.goal_y, r_m=d.r_m, theta_rad=d.theta_rad, code=d.code, duration_s=d.duration_s,
                    stamp=msg.stamp)
        try:
            goal.validate()
        except ValueError as exc:
            self.reject("goal out of range", str(exc))
            return None
        self.publish(keys.goal(self.robot), goal)
        self.processed += 1
        self.log.info("goal r=%.2f m theta=%.1f deg (T=%.2f s, %s/%s) -> map (%.2f, %.2f)", d.r_m,
                      math.degrees(d.theta_rad), d.duration_s, d.theta_method, d.duration_method, d.goal_x, d.goal_y)
        return goal

    def step(self) -> None:
        for msg in self.shapes.drain():
            self.handle(msg)


def build_parser() -> argparse.ArgumentParser:
    """``waggle decode --robot ID [--theta-method paper|fit] [--duration-method segment|motion] ...``."""
    parser = service_parser(NAME, "decode triangle gestures into map goals")
    defaults = DecodeParams()
    parser.add_argument("--theta-method", choices=THETA_METHODS, default=defaults.theta_method,
                        help=f"direction estimator (default {defaults.theta_method}: the paper's eqs. 8-9, "
                             "the centroid a time average; paper: its point mean)")
    parser.add_argument("--duration-method", choices=DURATION_METHODS, default=defaults.duration_method,
                        help=f"duration estimator (default {defaults.duration_method})")
    parser.add_argument("--min-confidence", type=float, default=0.7, help="least classifier confidence (default 0.7)")
    return parser


def build(transport: Transport, args: argparse.Namespace) -> DecodeService:
    """The service for parsed flags (``waggle decode`` runs it over zenoh, ``waggle trials`` in-process)."""
    if not 0.0 <= args.min_confidence <= 1.0:
        raise ValueError("--min-confidence must be in [0, 1]")
    code = load_gesture_code(args.config)
    params = DecodeParams(theta_method=args.theta_method, duration_method=args.duration_method)
    return DecodeService(transport, args.robot, code, params, args.min_confidence, args.worker)


def main(argv: list[str] | None = None) -> int:
    return run_service(argv, build_parser(), build)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
