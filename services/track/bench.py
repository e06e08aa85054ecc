"""``waggle bench track``: frame-in to track-estimate-out latency through zenoh, between processes.

What is measured
----------------
This process plays camera *and* detector: at ``--rate`` Hz it publishes a
depth frame (``camera/depth``, 640x480 ``uint16`` by default) and the
Detections of the same ``frame_seq`` right after it, as a detect worker
would. ``waggle track`` runs as a separate process (started here, zenoh peer
on a loopback TCP endpoint, multicast off). The latency of a frame is the
wall time from just before its depth image is put on the wire to the
arrival here of the TrackEstimate stamped with that frame's stamp. It covers
both zenoh hops, decoding and validating the 600 kB depth image, the box
depth, ground plane and Kalman step, and the estimate's encoding.

It does NOT include detection: with a detector in the loop, add its
inference time (see ``waggle bench detect``), since track cannot start on a
frame before its detections exist.

Prints the median, 90th percentile and max over the measured frames.
"""

from __future__ import annotations

import argparse
import math
import os
import socket
import subprocess
import sys
import threading
import time

import numpy as np

from shared.args import ArgumentParser
from shared.procs import stop_process


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT, got {text!r}") from None
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise argparse.ArgumentTypeError(f"size {text!r} out of range")
    return w, h


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="waggle bench track", description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=300, help="frames measured after warm-up (default 300)")
    parser.add_argument("--warmup", type=int, default=30, help="frames sent before measuring (default 30)")
    parser.add_argument("--rate", type=float, default=30.0, help="frame rate [Hz] (default 30)")
    parser.add_argument("--size", type=_size, default=(640, 480), help="depth image WIDTHxHEIGHT (default 640x480)")
    args = parser.parse_args(argv)
    if args.frames < 10 or args.warmup < 0 or not 1.0 <= args.rate <= 200.0:
        parser.error("need --frames >= 10, --warmup >= 0 and 1 <= --rate <= 200")

    import zenoh

    from services.track.simulate import Scene, render_cylinder_depth
    from shared import keys
    from shared.camera import intrinsics_from_fov
    from shared.messages import Box, Detections, Image, TrackEstimate, decode, encode

    width, height = args.size
    info = intrinsics_from_fov(width, height, 69.0, mount_height_m=0.9, tilt_down_rad=math.radians(15.0),
                               has_depth=True)
    robot = "bench"
    print(f"rendering {min(30, args.frames)} synthetic {width}x{height} depth frames...", flush=True)
    rng = np.random.default_rng(0)
    bank = []
    for k in range(min(30, args.frames)):
        phase = 2.0 * math.pi * k / 30.0  # a smooth 0.13 m/s loop, so the bank repeats without a jump
        mm, _, box = render_cylinder_depth(info, (2.0 + 0.02 * math.cos(phase), 0.02 * math.sin(phase)), 0.075,
                                           0.2, Scene(), rng)
        bank.append((mm, box))

    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    env = dict(os.environ, WAGGLE_LOG_LEVEL="WARNING")
    proc = subprocess.Popen([sys.executable, "-m", "shared.cli", "track", "--robot", robot, "--listen", endpoint,
                             "--no-multicast"], env=env)
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("connect/endpoints", f'["{endpoint}"]')
    conf.insert_json5("scouting/multicast/enabled", "false")
    sent: dict[int, float] = {}
    latency_ms: dict[int, float] = {}
    lock = threading.Lock()
    period = 1.0 / args.rate

    def on_estimate(sample) -> None:
        arrived = time.perf_counter()
        est = decode(sample.payload.to_bytes(), TrackEstimate)
        seq = round(est.stamp * args.rate)
        with lock:
            if seq in sent and seq not in latency_ms:
                latency_ms[seq] = (arrived - sent[seq]) * 1e3

    try:
        with zenoh.open(conf) as session:
            session.declare_subscriber(keys.track_estimate(robot), on_estimate)
            depth_pub = session.declare_publisher(keys.depth(robot))
            det_pub = session.declare_publisher(keys.detections(robot))
            info_payload = encode(info)
            # wait until track is up and answering
            deadline = time.monotonic() + 30.0
            print(f"waiting for `waggle track` on {endpoint}...", flush=True)
            seq = 0
            first = total = -1
            next_t = time.perf_counter()
            ready = False
            while total < 0 or seq < total:
                if not ready:
                    with lock:
                        ready = bool(latency_ms)
                    if not ready and time.monotonic() > deadline:
                        print("waggle track did not answer within 30 s", file=sys.stderr)
                        return 1
                    if ready:
                        first, total = seq, seq + args.warmup + args.frames
                        next_t = time.perf_counter()
                        print(f"track answering; sending {total - first} frames at {args.rate:g} Hz", flush=True)
                mm, box = bank[seq % len(bank)]
                stamp = seq / args.rate
                depth_payload = encode(Image.from_array(mm, "depth_mm", frame_seq=seq, stamp=stamp))
                det_payload = encode(Detections(frame_seq=seq, frame_stamp=stamp, width=width, height=height,
                                                boxes=[Box(label="messenger", score=0.9, x1=box[0], y1=box[1],
                                                           x2=box[2], y2=box[3])], worker="bench", stamp=stamp))
                if seq % 30 == 0:
                    session.put(keys.camera_info(robot), info_payload)
                with lock:
                    sent[seq] = time.perf_counter()
                depth_pub.put(depth_payload)
                det_pub.put(det_payload)
                if not ready:  # warm-up pacing until the service answers; do not count these
                    time.sleep(period)
                    seq += 1
                    continue
                seq += 1
                next_t += period
                delay = next_t - time.perf_counter()
                if delay > 0:
                    time.sleep(delay)
                else:
                    next_t = time.perf_counter()
            time.sleep(0.5)
    finally:
        stop_process(proc, grace_s=5.0)

    measured_from = first + args.warmup
    vals = np.array([v for k, v in sorted(latency_ms.items()) if k >= measured_from])
    expected = total - measured_from
    if vals.size == 0:
        print("no estimates received in the measured window", file=sys.stderr)
        return 1
    print(f"track latency, {width}x{height} depth + detections at {args.rate:g} Hz, zenoh peer over loopback TCP, "
          f"separate processes: median {np.median(vals):.2f} ms, p90 {np.percentile(vals, 90):.2f} ms, "
          f"max {vals.max():.2f} ms ({vals.size}/{expected} frames answered)")
    print("(detection not included: this process publishes the detections with the frame)")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
