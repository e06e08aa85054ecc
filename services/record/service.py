"""``waggle record --robot R --out FILE.mcap``: one robot's domain into a rosbag2 MCAP that Foxglove opens.

Inputs: every key of the robot's domain (``waggle/<robot>/**``), or those ``--keys`` names (zenoh key
expressions, e.g. ``'waggle/package/camera/**'``); with ``--truth``, the simulator's ground truth (``sim/**``)
instead, for the judge's view of a run. Output: the file, nothing on zenoh but the service's status.

Each message becomes the ROS 2 types of :mod:`shared.ros.mapping` (``/package/camera/color/image_raw``,
``/package/odom``, ``/tf``, ...), stamped in the robot's time (sim time in simulation). The cameras are JPEG
by default (``--compress jpeg|png|none``; depth is always lossless) and thinned to ``--image-hz`` colour and
``--depth-hz`` depth frames a second (defaults 2 and 0.5: a whole demo stays under 100 MB; 0 keeps every
frame, as a replay needs: ``--compress png --image-hz 0 --depth-hz 0``). The
subscriber callback only queues the payload (bounded: when writing falls behind, the oldest are dropped and
counted); decoding, conversion and writing happen in the service's loop. ``--duration S`` stops after S
seconds of the robot's time; SIGINT/SIGTERM stop it too, and the file is always finished and closed.
A message that does not decode is rejected and counted, as every service does; it is never written.
"""

from __future__ import annotations

import argparse
import collections
import math
import sys
import threading
import time

from services.record.recorder import BagRecorder
from shared import keys
from shared.messages import MessageError, decode_any
from shared.service import Service, Transport, run_service, service_parser

NAME = "record"
QUEUE = 512  # payloads waiting to be written
PROGRESS_S = 10.0  # [s] of wall time between progress lines
DEFAULT_IMAGE_HZ = 2.0  # [Hz] colour frames kept
DEFAULT_DEPTH_HZ = 0.5  # [Hz] depth frames kept (a simulated one is ~330 KB, noise to a compressor)


class RecordService(Service):
    """Queue what arrives on the subscribed keys; write it in :meth:`step` (see the module)."""

    def __init__(self, transport: Transport, robot: str, recorder: BagRecorder, patterns: list[str],
                 duration_s: float = math.inf, worker: str | None = None) -> None:
        super().__init__(transport, robot, NAME, worker)
        self.recorder = recorder
        self.duration_s = duration_s
        self._pending: collections.deque[tuple[str, bytes]] = collections.deque(maxlen=QUEUE)
        self._lock = threading.Lock()
        self._progress_at = time.monotonic()
        self._own_status = keys.status(robot, NAME, self.worker)
        for pattern in patterns:
            transport.subscribe(pattern, self._on_sample)

    def _on_sample(self, key: str, payload: bytes) -> None:
        with self._lock:
            if len(self._pending) == self._pending.maxlen:
                self.rejects["dropped (writing fell behind)"] += 1
            self._pending.append((str(key), bytes(payload)))
        self._wake.set()

    def step(self) -> None:
        with self._lock:
            batch = list(self._pending)
            self._pending.clear()
        for key, payload in batch:
            if key == self._own_status:
                continue
            try:
                msg = decode_any(payload)
            except MessageError as exc:
                self.reject("bad message", f"{key}: {exc}")
                continue
            if self.recorder.first_stamp is not None and msg.stamp - self.recorder.first_stamp > self.duration_s:
                self.stop()
                return
            try:
                self.recorder.add(key, msg)
            except ValueError as exc:  # a message the mapping cannot express (an image that does not encode)
                self.reject("not recordable", f"{key}: {exc}")
                continue
            self.processed += 1
        if time.monotonic() - self._progress_at >= PROGRESS_S:
            self._progress_at = time.monotonic()
            self.log.info("recording: %s", self.recorder.summary())

    def finish(self) -> None:
        """Write what is still queued and close the file (once)."""
        if self.recorder.closed:
            return
        self.step()
        self.recorder.close()
        self.log.info("recorded %s", self.recorder.summary())
        print(f"waggle record: {self.recorder.summary()}", flush=True)

    def run(self, idle_timeout_s: float = 0.05) -> None:
        try:
            super().run(idle_timeout_s)
        finally:
            self.finish()

    def close(self) -> None:
        self.finish()
        super().close()


def build_parser() -> argparse.ArgumentParser:
    """``waggle record --robot R --out FILE.mcap [--keys EXPR ...] [--duration S] [--compress ...]``."""
    parser = service_parser(NAME, "record one robot's domain into a rosbag2 MCAP file (Foxglove, rosbags)")
    parser.add_argument("--out", default=None, help="the .mcap file to write (or a folder: a rosbag2 bag)")
    parser.add_argument("--keys", nargs="+", default=None, metavar="EXPR",
                        help="zenoh key expressions to record (default: waggle/<robot>/**)")
    parser.add_argument("--truth", action="store_true", help="record the simulator's ground truth (sim/**)")
    parser.add_argument("--duration", type=float, default=math.inf, help="stop after S seconds of robot time")
    parser.add_argument("--compress", default="jpeg", choices=("jpeg", "png", "none"),
                        help="camera images (default jpeg; depth is always lossless)")
    parser.add_argument("--image-hz", type=float, default=DEFAULT_IMAGE_HZ,
                        help=f"colour frames kept per second (default {DEFAULT_IMAGE_HZ:g}; 0: every frame)")
    parser.add_argument("--depth-hz", type=float, default=DEFAULT_DEPTH_HZ,
                        help=f"depth frames kept per second (default {DEFAULT_DEPTH_HZ:g}; 0: every frame)")
    return parser


def build(transport: Transport, args: argparse.Namespace) -> RecordService:
    """The service for parsed flags (``waggle record`` over zenoh, the lock-step in-process)."""
    if not args.out:
        raise ValueError("--out: required (the .mcap file to write)")
    if not args.duration > 0:
        raise ValueError(f"--duration {args.duration}: expected seconds > 0")
    patterns = list(args.keys or [f"{keys.SIM_ROOT}/**" if args.truth else f"{keys.ROOT}/{args.robot}/**"])
    for pattern in patterns:
        try:
            import zenoh

            zenoh.KeyExpr(pattern)
        except Exception:  # noqa: BLE001 - zenoh's own error types differ by version
            raise ValueError(f"--keys {pattern!r}: not a zenoh key expression") from None
    recorder = BagRecorder(args.out, compress=args.compress, image_hz=args.image_hz, depth_hz=args.depth_hz)
    return RecordService(transport, args.robot, recorder, patterns, duration_s=args.duration, worker=args.worker)


def main(argv: list[str] | None = None) -> int:
    return run_service(argv, build_parser(), build)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
