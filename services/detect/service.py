"""``waggle detect``: RGB frames in, :class:`~shared.messages.Detections` out.

Subscribes ``waggle/<robot>/camera/rgb`` and publishes
``waggle/<robot>/detect/detections`` with the source frame's ``frame_seq``
and stamp and this worker's id.

Scaling: run N of these for one robot (``waggle detect`` N times, or
``--scale detect=N``); they split the stream by ``frame_seq`` as described
in :mod:`services.detect.share` -- each frame has exactly one owner among
the live workers, and a worker that dies is dropped from the split when its
liveliness token goes (within a second). Each worker keeps a small bounded
buffer of raw frames; on each step it looks only at the frames it owns and
runs the newest (older own frames, if it fell behind, are counted as
``dropped own frame (overloaded)``).

Bad input never crashes it: an undecodable frame, an image the detector
cannot use, an inference failure, or a model file that does not load (the
service then runs without detections and counts every frame it owns under
``no model loaded``).
"""

from __future__ import annotations

import argparse
import collections
import threading
import time

from services.detect.backends import BACKENDS, Detector, ModelLoadError, make_detector
from services.detect.postprocess import InvalidImage, PostParams
from services.detect.share import FrameShare, peek_frame_seq
from shared import keys
from shared.messages import Detections, Image, MessageError, decode
from shared.service import Service, Transport, run_service, service_parser, unit_interval_arg

#: Raw frames buffered between steps (all workers' frames; ~0.3 s at 30 Hz).
RAW_BUFFER = 10


class DetectService(Service):
    """One detect worker. ``detector=None`` runs without a model (see ``load_error``)."""

    def __init__(self, transport: Transport, robot: str, detector: Detector | None, worker: str | None = None,
                 load_error: str = "", status_period_s: float = 1.0) -> None:
        super().__init__(transport, robot=robot, name="detect", worker=worker, status_period_s=status_period_s)
        self.detector = detector
        self.load_error = load_error
        self.share = FrameShare(self.worker)
        self.skipped_not_mine = 0
        self.last_infer_ms = 0.0
        self._raw: collections.deque[bytes] = collections.deque(maxlen=RAW_BUFFER)
        self._raw_lock = threading.Lock()
        self.rgb_key = keys.rgb(self.robot)
        self.out_key = keys.detections(self.robot)
        if detector is None:
            self.rejects["model load failed"] += 1
            self.log.error("running WITHOUT a detector: %s", load_error or "no model")
        transport.watch_alive(keys.alive_pattern(self.robot, "detect"), self.share.update)
        transport.subscribe(self.rgb_key, self._on_rgb)

    def _on_rgb(self, _key: str, payload: bytes) -> None:
        with self._raw_lock:
            if len(self._raw) == self._raw.maxlen:
                self.rejects["dropped raw frame (buffer full)"] += 1
            self._raw.append(payload)
        self._wake.set()

    def _take_own_newest(self) -> Image | None:
        """Decode and return the newest pending frame this worker owns; count the rest."""
        with self._raw_lock:
            pending = list(self._raw)
            self._raw.clear()
        chosen: tuple[int, bytes] | None = None
        for payload in pending:
            seq = peek_frame_seq(payload)
            if seq is None:  # header unreadable: a full decode says why, and counts it
                self._decode(payload)
                continue
            if not self.share.mine(seq):
                self.skipped_not_mine += 1
                continue
            if chosen is not None:
                self.rejects["dropped own frame (overloaded)"] += 1
            chosen = (seq, payload)
        if chosen is None:
            return None
        return self._decode(chosen[1])

    def _decode(self, payload: bytes) -> Image | None:
        try:
            msg = decode(payload, Image)
        except MessageError as exc:
            self.reject("bad Image", f"{self.rgb_key}: {exc}")
            return None
        if msg.encoding != "rgb8":
            self.reject("not an rgb8 image", f"encoding {msg.encoding!r}")
            return None
        self.clock.observe(msg.stamp)
        return msg

    def step(self) -> None:
        msg = self._take_own_newest()
        if msg is None:
            return
        if self.detector is None:
            self.reject("no model loaded", self.load_error)
            return
        rgb = msg.to_array()
        t0 = time.perf_counter()
        try:
            boxes = self.detector.detect(rgb)
        except InvalidImage as exc:
            self.reject("unusable image", str(exc))
            return
        except Exception as exc:  # noqa: BLE001 - a runtime failure of the model must not stop the robot
            self.reject("inference failed", f"{type(exc).__name__}: {exc}")
            return
        self.last_infer_ms = (time.perf_counter() - t0) * 1000.0
        self.processed += 1
        self.publish(self.out_key, Detections(stamp=msg.stamp, frame_seq=msg.frame_seq, frame_stamp=msg.stamp,
                                              width=rgb.shape[1], height=rgb.shape[0], boxes=boxes,
                                              worker=self.worker))


# --------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} must be >= 1")
    return value


def add_detector_arguments(parser: argparse.ArgumentParser) -> None:
    """Flags that choose and tune a backend (shared by ``waggle detect`` and ``waggle detector eval``)."""
    group = parser.add_argument_group("detector")
    group.add_argument("--backend", choices=BACKENDS, default="builtin", help="detector backend (default builtin)")
    group.add_argument("--model", help="model file: .onnx (onnx; builtin override) or Darknet .cfg (darknet)")
    group.add_argument("--weights", help="Darknet .weights (default: the .cfg path with .weights)")
    group.add_argument("--names", help="class names file, one per line (default: model metadata / builtin classes)")
    group.add_argument("--classes", help="comma-separated labels to keep (default: all)")
    group.add_argument("--conf", type=unit_interval_arg, default=0.4, help="confidence threshold (default 0.4)")
    group.add_argument("--iou", type=unit_interval_arg, default=0.45, help="NMS IoU threshold (default 0.45)")
    group.add_argument("--layout", choices=("auto", "v5", "v8"), default="auto",
                       help="ONNX output layout (default auto)")
    group.add_argument("--threads", type=_positive_int, default=1,
                       help="inference threads per worker (default 1: scale with more workers instead)")


def params_from_args(args: argparse.Namespace) -> PostParams:
    classes = tuple(c.strip() for c in args.classes.split(",") if c.strip()) if args.classes else None
    return PostParams(conf_threshold=args.conf, iou_threshold=args.iou, classes=classes)


def detector_from_args(args: argparse.Namespace) -> Detector:
    """Build the backend the flags ask for; raises ModelLoadError."""
    return make_detector(args.backend, model=args.model, weights=args.weights, names_file=args.names,
                         params=params_from_args(args), threads=args.threads, layout=args.layout)


def build_parser() -> argparse.ArgumentParser:
    parser = service_parser("detect", "Detect robots and people in a robot's RGB frames.")
    add_detector_arguments(parser)
    return parser


def build(transport: Transport, args: argparse.Namespace) -> DetectService:
    """The service for parsed flags (``waggle detect`` runs it over zenoh, ``waggle trials`` in-process)."""
    try:
        detector, error = detector_from_args(args), ""
    except ModelLoadError as exc:
        detector, error = None, str(exc)
    return DetectService(transport, args.robot, detector, worker=args.worker, load_error=error)


def main(argv: list[str] | None = None) -> int:
    return run_service(argv, build_parser(), build)
