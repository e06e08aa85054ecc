"""``waggle camera realsense --robot R``: an Intel RealSense as the robot's camera (rgb, depth and info).

The real-robot counterpart of the simulator's camera: colour and depth at ``--width`` x ``--height`` and
``--fps`` through ``pyrealsense2`` (the ``realsense`` extra: ``pip install 'waggle[realsense]'``; Linux also
needs the system's ``libusb-1.0``), depth aligned to colour, converted by :mod:`services.camera.frames`. The
mounting comes from flags (env ``WAGGLE_CAMERA_*``), as the robot is built: ``--mount-height`` [m],
``--tilt-down`` [deg], ``--mount-x`` [m]. Stamps are the frames' own capture times [s] (the host clock the
camera's global time domain follows, the same clock as the robot's odometry on one computer).

Without the library, or with no camera plugged in, it exits 2 with one line saying which.
"""

from __future__ import annotations

import argparse
import sys

from services.camera.frames import Intrinsics, Mount, add_mount_arguments, mount_from_args, to_messages
from shared import keys
from shared.service import Service, Transport, run_service, service_parser

NAME = "camera"


class RealSenseUnavailable(RuntimeError):
    """No usable RealSense: the library cannot load, or no device answers."""


def open_realsense(width: int, height: int, fps: int, serial: str | None = None):
    """Start a colour + depth pipeline; (pipeline, align, depth scale [m per unit]) or RealSenseUnavailable."""
    try:
        import pyrealsense2 as rs
    except ImportError as exc:  # not installed, or its libusb is missing
        raise RealSenseUnavailable(f"cannot load pyrealsense2 ({exc}); install the extra: pip install "
                                   "'waggle[realsense]' (and the system's libusb-1.0)") from None
    devices = rs.context().query_devices()
    if len(devices) == 0:
        raise RealSenseUnavailable("no RealSense device found (is it plugged in, and is USB passed through?)")
    config = rs.config()
    if serial:
        config.enable_device(serial)
    config.enable_stream(rs.stream.color, width, height, rs.format.rgb8, fps)
    config.enable_stream(rs.stream.depth, width, height, rs.format.z16, fps)
    pipeline = rs.pipeline()
    try:
        profile = pipeline.start(config)
    except RuntimeError as exc:
        raise RealSenseUnavailable(f"the RealSense refused {width}x{height} at {fps} Hz: {exc}") from None
    scale = profile.get_device().first_depth_sensor().get_depth_scale()
    return pipeline, rs.align(rs.stream.color), float(scale)


class CameraService(Service):
    """Publish each aligned frame pair (polled: the loop never blocks on the camera)."""

    def __init__(self, transport: Transport, robot: str, pipeline, align, depth_scale_m: float, mount: Mount,
                 worker: str | None = None) -> None:
        super().__init__(transport, robot, NAME, worker)
        self.pipeline, self.align, self.depth_scale_m, self.mount = pipeline, align, depth_scale_m, mount
        self.frame_seq = 0

    def step(self) -> None:
        import numpy as np

        frames = self.pipeline.poll_for_frames()
        if not frames:
            return
        frames = self.align.process(frames)
        colour, depth = frames.get_color_frame(), frames.get_depth_frame()
        if not colour or not depth:
            self.reject("incomplete frame", "colour or depth missing after alignment")
            return
        intr = colour.profile.as_video_stream_profile().intrinsics
        self.frame_seq += 1
        msgs = to_messages(np.asanyarray(colour.get_data()), np.asanyarray(depth.get_data()), self.depth_scale_m,
                           Intrinsics(intr.width, intr.height, intr.fx, intr.fy, intr.ppx, intr.ppy), self.mount,
                           stamp=colour.get_timestamp() / 1000.0, frame_seq=self.frame_seq)
        self.publish(keys.rgb(self.robot), msgs.rgb)
        self.publish(keys.depth(self.robot), msgs.depth)
        self.publish(keys.camera_info(self.robot), msgs.info)
        self.processed += 1

    def close(self) -> None:
        try:
            self.pipeline.stop()
        finally:
            super().close()


def build_parser() -> argparse.ArgumentParser:
    p = service_parser("camera realsense", "an Intel RealSense as the robot's camera/rgb, camera/depth, camera/info")
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--fps", type=int, default=15, help="frames per second (default 15, as the simulator's)")
    p.add_argument("--serial", default=None, help="the device's serial number (default: the first found)")
    add_mount_arguments(p)
    return p


def _check(args: argparse.Namespace) -> None:
    if not (16 <= args.width <= 4096 and 16 <= args.height <= 4096 and 1 <= args.fps <= 120):
        raise ValueError(f"--width {args.width} --height {args.height} --fps {args.fps}: out of range")


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] != "realsense":
        print("waggle camera: expected `waggle camera realsense --robot R [...]` (the only camera so far)",
              file=sys.stderr)
        return 2
    parser = build_parser()
    args = parser.parse_args(argv[1:])
    try:
        _check(args)
        mount = mount_from_args(args)
        device = open_realsense(args.width, args.height, args.fps, args.serial)
    except (ValueError, RealSenseUnavailable) as exc:
        print(f"waggle camera realsense: {exc}", file=sys.stderr)
        return 2
    return run_service(argv[1:], parser, lambda t, a: CameraService(t, a.robot, *device, mount, a.worker))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
