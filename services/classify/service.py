"""``waggle classify``: the gesture shape classifier, as a CLI and as a service.

Three modes, one entry point (:func:`main`)::

    waggle classify FILE [--method robust|paper] [--config FILE]   # one trace file -> one JSON line
    waggle classify calibrate [--out FILE] [--seed N] [--trials N]  # fit the config from simulated traces
    waggle classify --robot ID [--method ...] [--classifier-config FILE] [zenoh flags]   # the service

The service subscribes ``keys.gesture_trace(robot)`` (GestureTrace, a
bounded queue: every gesture counts) and publishes ``keys.shape(robot)``
(Classification, which carries the trace on to the decoder).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

from services.classify.classifier import METHODS, ClassifierConfig, classify, load_config
from services.classify.trace_io import TraceFileError, read_trace
from shared import keys
from shared.args import ArgumentParser
from shared.messages import Classification, GestureTrace
from shared.service import Service, Transport, run_service, service_parser

NAME = "classify"
#: [s] how far outside [t_start, t_end] a trace's samples may lie: the tracker starts a trace with the last still
#: sample before the motion (services.track.segment.SegmentParams.lead_sample_s, 3 s); anything farther is garbage
LEAD_SLACK_S = 5.0


def trace_problem(trace: GestureTrace) -> str | None:
    """Why a (decoded, type-valid) trace must not be classified, or None."""
    if not all(math.isfinite(v) for v in trace.t + trace.x + trace.y):
        return "non-finite sample"
    if trace.t and (trace.t[0] < trace.t_start - LEAD_SLACK_S or trace.t[-1] > trace.t_end + LEAD_SLACK_S):
        return "samples outside [t_start, t_end]"
    return None


class ClassifyService(Service):
    """Classify each gesture trace and publish the result (thin wrapper over :func:`classify`)."""

    def __init__(self, transport: Transport, robot: str, config: ClassifierConfig, method: str = "robust",
                 worker: str | None = None) -> None:
        super().__init__(transport, robot, NAME, worker)
        self.config = config
        self.method = method
        self.traces = self.queue(keys.gesture_trace(robot), GestureTrace, maxlen=8, drives_clock=True)

    def handle(self, trace: GestureTrace) -> Classification | None:
        """Classify one trace; returns the published message (None if rejected)."""
        problem = trace_problem(trace)
        if problem:
            self.reject("bad GestureTrace", problem)
            return None
        result = classify(trace.t, trace.x, trace.y, self.config, self.method)
        msg = Classification(shape=result.shape, confidence=float(result.confidence), extent=float(result.extent),
                             method=result.method, trace=trace, stamp=trace.stamp,
                             reason=result.reason[:200])
        self.publish(keys.shape(self.robot), msg)
        self.processed += 1
        self.log.info("gesture %.1f-%.1f s: %s (confidence %.2f)%s", trace.t_start, trace.t_end, result.shape,
                      result.confidence, f": {result.reason}" if result.reason else "")
        return msg

    def step(self) -> None:
        for trace in self.traces.drain():
            self.handle(trace)


def _file_main(argv: list[str]) -> int:
    parser = ArgumentParser(prog="waggle classify",
                                     description="classify one gesture trace file (CSV t,x,y or JSON lines)",
                                     epilog="other modes: `waggle classify calibrate --help`, "
                                            "`waggle classify --robot ID` (the service)")
    parser.add_argument("file", help="trace file: CSV with header t,x,y (s, m) or JSON lines {t, x, y}")
    parser.add_argument("--method", choices=METHODS, default="robust", help="classifier (default robust)")
    parser.add_argument("--config", default=None, help="classifier config (default: the shipped, calibrated one)")
    args = parser.parse_args(argv)
    try:
        config = load_config(args.config)
    except (OSError, ValueError) as exc:
        print(f"waggle classify: bad config {args.config}: {exc}", file=sys.stderr)
        return 2
    try:
        t, x, y = read_trace(args.file)
    except TraceFileError as exc:
        print(f"waggle classify: {args.file}: {exc}", file=sys.stderr)
        return 2
    result = classify(t, x, y, config, args.method)
    print(json.dumps(result.to_json()))
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The service's flags (``waggle classify --robot ID``)."""
    parser = service_parser(NAME, "classify gesture traces into triangle / square / circle / unknown")
    parser.add_argument("--method", choices=METHODS, default="robust", help="classifier (default robust)")
    parser.add_argument("--classifier-config", default=None, help="classifier config (default: the shipped one)")
    return parser


def build(transport: Transport, args: argparse.Namespace) -> ClassifyService:
    """The service for parsed flags (``waggle classify`` runs it over zenoh, ``waggle trials`` in-process)."""
    return ClassifyService(transport, args.robot, load_config(args.classifier_config), args.method, args.worker)


def _service_main(argv: list[str]) -> int:
    return run_service(argv, build_parser(), build)


def main(argv: list[str] | None = None) -> int:
    """Dispatch: ``calibrate ...``, the service (``--robot``/``WAGGLE_ROBOT`` without a file), or one file."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "calibrate":
        from services.classify.calibrate import main as calibrate_main

        return calibrate_main(argv[1:])
    service_flags = ("--robot", "--connect", "--listen", "--zenoh-config", "--no-multicast", "--classifier-config")
    positional = [a for a in argv if not a.startswith("-")]
    if any(a.split("=")[0] in service_flags for a in argv) or (not positional and os.environ.get("WAGGLE_ROBOT")
                                                                and not {"-h", "--help"} & set(argv)):
        return _service_main(argv)
    return _file_main(argv)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
