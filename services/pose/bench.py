"""MediaPipe pose speed on 640x480 RGB: ``python -m services.pose.bench [--frames N] [--warmup N]``.

Runs the MediaPipe backend (model_complexity 1, the model shipped in the
mediapipe 0.10.14 wheel) on a real photograph (scikit-image's astronaut,
resized to 640x480) and prints frames per second for video mode (tracking
between frames, what the service runs) and for still-image mode (a full
detection every frame), plus the classifier's own cost per frame.
Target: at least 15 frames/s in video mode. Exit code 1 if it misses it.
"""

from __future__ import annotations

import os
import platform
import sys
import time

import numpy as np

from shared.args import ArgumentParser

TARGET_FPS = 15.0


def _photo_640x480() -> np.ndarray:
    import cv2
    from skimage import data

    return np.ascontiguousarray(cv2.resize(data.astronaut(), (640, 480), interpolation=cv2.INTER_AREA))


def _time_backend(static: bool, image: np.ndarray, frames: int, warmup: int) -> tuple[float, int]:
    from services.pose.backends import MediaPipeBackend

    found = 0
    with MediaPipeBackend(static_image_mode=static) as backend:
        for i in range(warmup):
            backend.process(image, stamp=i / 30)
        start = time.perf_counter()
        for i in range(frames):
            found += backend.process(image, stamp=(warmup + i) / 30) is not None
        elapsed = time.perf_counter() - start
    return frames / elapsed, found


def _time_classifier(frames: int) -> float:
    from services.pose.reader import CommandReader
    from services.pose.skeleton import human_landmarks
    from shared.camera import intrinsics_from_fov

    info = intrinsics_from_fov(640, 480, 69.0, mount_height_m=1.0)
    lm = human_landmarks("point_left", 3.0, 0.0, np.pi, (0.0, 0.0, 0.0), info)
    reader = CommandReader()
    start = time.perf_counter()
    for i in range(frames):
        lm.stamp = i / 30
        reader.update(lm, info, (0.0, 0.0, 0.0))
    return (time.perf_counter() - start) / frames * 1000.0


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="python -m services.pose.bench", description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=150, help="timed frames per mode (default 150)")
    parser.add_argument("--warmup", type=int, default=10, help="untimed frames first (default 10)")
    args = parser.parse_args(argv)
    if args.frames < 1 or args.warmup < 0:
        print("bench: --frames must be >= 1 and --warmup >= 0", file=sys.stderr)
        return 2
    from services.pose.backends import INSTALL_HINT, mediapipe_available

    if not mediapipe_available():
        print(f"bench: mediapipe is not installed: {INSTALL_HINT}", file=sys.stderr)
        return 2
    image = _photo_640x480()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}, "
          f"load average {load:.1f} at start (other processes share the cores)")
    print(f"image: skimage astronaut resized to {image.shape[1]}x{image.shape[0]}; "
          f"{args.frames} timed frames after {args.warmup} warm-up")
    video_fps, video_found = _time_backend(False, image, args.frames, args.warmup)
    print(f"mediapipe video mode (service): {video_fps:.1f} frames/s, "
          f"person found in {video_found}/{args.frames}", flush=True)
    still_fps, still_found = _time_backend(True, image, args.frames, args.warmup)
    print(f"mediapipe still-image mode:     {still_fps:.1f} frames/s, "
          f"person found in {still_found}/{args.frames}", flush=True)
    print(f"classify + locate + debounce:   {_time_classifier(1000):.3f} ms/frame")
    ok = video_fps >= TARGET_FPS
    print(f"target >= {TARGET_FPS:.0f} frames/s (video mode): {'met' if ok else 'MISSED'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
