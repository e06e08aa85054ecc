"""Speed of the builtin detector: ms per 640x480 frame, and throughput with N worker processes.

``python -m sim_bridge.checks.detect_bench`` (``waggle bench detect``) prints

1. the median (and p90) time of ``BuiltinDetector.detect`` on 640x480
   simulator frames, everything included (letterbox, inference, decode, NMS),
   one process, ``--threads`` onnxruntime threads;
2. with ``--scaling``: frames/s processed by N ``waggle detect`` processes
   sharing one camera stream over zenoh on loopback (multicast off), for N =
   1 .. ``--max-workers`` (default: the CPU count). The camera publishes
   faster than the workers can keep up; the figure is Detections received
   per second in a steady window.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np

from services.detect.backends import BUILTIN_MODEL, BuiltinDetector
from services.detect.postprocess import PostParams
from shared.args import ArgumentParser
from shared.procs import stop_process


def bench_frames(n: int, seed: int) -> list[np.ndarray]:
    """Simulator frames if the renderer is there, else (said so) noise frames."""
    try:
        from sim_bridge.detector import scene_frames

        return [rgb for rgb, _ in scene_frames(n, seed)]
    except ImportError as exc:
        print(f"(simulator unavailable: {exc}; timing on noise frames)")
        rng = np.random.default_rng(seed)
        return [rng.integers(0, 256, (480, 640, 3), dtype=np.uint8) for _ in range(n)]


def time_detector(detector, frames: list[np.ndarray], repeats: int, warmup: int = 10) -> np.ndarray:
    """Per-call wall times [ms] of ``detector.detect`` cycling over ``frames``."""
    for k in range(warmup):
        detector.detect(frames[k % len(frames)])
    out = np.empty(repeats)
    for k in range(repeats):
        rgb = frames[k % len(frames)]
        t0 = time.perf_counter()
        detector.detect(rgb)
        out[k] = (time.perf_counter() - t0) * 1000.0
    return out


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def scaling(n_workers: int, frames: list[np.ndarray], seconds: float, rate_hz: float, threads: int) -> float:
    """Detections/s from ``n_workers`` detect processes fed at ``rate_hz`` over zenoh."""
    import zenoh

    from shared import keys
    from shared.messages import Image, encode
    from shared.zenoh_config import ZenohSettings

    robot = "bench"
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    session = zenoh.open(ZenohSettings(listen=[endpoint], multicast=False).to_config())
    stamps: list[float] = []
    lock = threading.Lock()

    def on_det(_sample) -> None:
        with lock:
            stamps.append(time.monotonic())

    sub = session.declare_subscriber(keys.detections(robot), on_det)
    pub = session.declare_publisher(keys.rgb(robot))
    env = dict(os.environ, WAGGLE_LOG_LEVEL="WARNING")
    procs = [subprocess.Popen([sys.executable, "-m", "shared.cli", "detect", "--robot", robot, "--worker", f"b{i}",
                               "--connect", endpoint, "--no-multicast", "--threads", str(threads)],
                              env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for i in range(n_workers)]
    try:
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:
            alive = session.liveliness().get(keys.alive_pattern(robot, "detect"), timeout=1.0)
            if sum(1 for r in alive if r.ok is not None) >= n_workers:
                break
            time.sleep(0.2)
        time.sleep(1.0)
        seq = 0
        t_end = time.monotonic() + seconds + 1.0
        t_measure = time.monotonic() + 1.0  # warm-up second
        next_t = time.monotonic()
        while time.monotonic() < t_end:
            rgb = frames[seq % len(frames)]
            pub.put(encode(Image.from_array(rgb, "rgb8", frame_seq=seq, stamp=seq / rate_hz)))
            seq += 1
            next_t += 1.0 / rate_hz
            time.sleep(max(0.0, next_t - time.monotonic()))
        time.sleep(0.3)
        with lock:
            window = [t for t in stamps if t_measure <= t <= t_end]
        return len(window) / seconds
    finally:
        for p in procs:
            p.send_signal(signal.SIGTERM)
        for p in procs:
            stop_process(p, grace_s=5.0, signum=None)
        sub.undeclare()
        pub.undeclare()
        session.close()


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="python -m sim_bridge.checks.detect_bench",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=300, help="timed calls (default 300)")
    parser.add_argument("--frames", type=int, default=30, help="distinct simulator frames to cycle over")
    parser.add_argument("--seed", type=int, default=777)
    parser.add_argument("--threads", type=int, default=1, help="onnxruntime intra-op threads (default 1)")
    parser.add_argument("--scaling", action="store_true", help="also measure N-process throughput over zenoh")
    parser.add_argument("--max-workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--seconds", type=float, default=5.0, help="measuring window per N (default 5)")
    parser.add_argument("--rate", type=float, default=600.0, help="camera rate for --scaling [Hz] (default 600)")
    parser.add_argument("--scaling-size", default="320x240",
                        help="frame size for --scaling (default 320x240: keeps loopback transport from being the "
                             "bottleneck)")
    args = parser.parse_args(None if argv is None else list(argv))
    if not BUILTIN_MODEL.is_file():
        print(f"no builtin model at {BUILTIN_MODEL}; run `waggle detector train` first", file=sys.stderr)
        return 2
    frames = bench_frames(args.frames, args.seed)
    detector = BuiltinDetector(params=PostParams(conf_threshold=0.4), threads=args.threads)
    ms = time_detector(detector, frames, args.repeats)
    print(f"builtin detector ({BUILTIN_MODEL.name}, input {detector.net_w}x{detector.net_h}, {args.threads} thread(s)) "
          f"on {frames[0].shape[1]}x{frames[0].shape[0]} frames: median {np.median(ms):.2f} ms/frame, "
          f"p90 {np.percentile(ms, 90):.2f} ms, min {ms.min():.2f} ms over {args.repeats} calls "
          f"({os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f})")
    if args.scaling:
        try:
            sw, sh = (int(v) for v in args.scaling_size.lower().split("x"))
        except ValueError:
            print(f"--scaling-size {args.scaling_size!r} is not WxH", file=sys.stderr)
            return 2
        import cv2

        small = [cv2.resize(f, (sw, sh), interpolation=cv2.INTER_AREA) for f in frames]
        for n in range(1, max(1, args.max_workers) + 1):
            fps = scaling(n, small, args.seconds, args.rate, args.threads)
            print(f"scaling: {n} detect process(es), camera {args.rate:.0f} Hz {sw}x{sh} over zenoh: "
                  f"{fps:.0f} frames/s processed (load average {os.getloadavg()[0]:.1f})", flush=True)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
