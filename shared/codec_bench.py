"""Speed of the message codec: encode and decode [us] of the messages the robots pass most.

Run ``waggle bench messages`` (or ``python -m shared.codec_bench``). Every service decodes and validates
every message it takes, so this is paid on every scan, detection and landmark set; the figures are wall time
on whatever else the machine runs (the load average is printed with them).
"""

from __future__ import annotations

import math
import os
import sys
import time

from shared.args import ArgumentParser
from shared.messages import Box, Detections, LaserScan, Message, Odometry, PoseLandmarks, decode, encode


def examples() -> list[Message]:
    """A 360-beam scan, an odometry reading, three detections and a 33-landmark pose, as the sim sends them."""
    return [
        LaserScan(angle_min_rad=-math.pi, angle_increment_rad=2 * math.pi / 360, range_min_m=0.1, range_max_m=6.0,
                  ranges=[1.5 + 0.001 * i for i in range(360)], stamp=1.0),
        Odometry(x=1.0, y=2.0, yaw=0.3, linear=0.2, angular=0.1, stamp=3.0),
        Detections(frame_seq=3, frame_stamp=1.0, width=640, height=480, worker="a",
                   boxes=[Box(label="robot", score=0.9, x1=1.0, y1=2.0, x2=30.0, y2=40.0) for _ in range(3)]),
        PoseLandmarks(human="alice", points=[[0.5, 0.5, 0.0, 0.9] for _ in range(33)], width=640, height=480,
                      source="sim", stamp=1.0),
    ]


def time_codec(msg: Message, runs: int) -> tuple[float, float]:
    """Mean wall time [us] of ``runs`` encodes and of ``runs`` decodes of ``msg``."""
    payload = encode(msg)
    t0 = time.perf_counter()
    for _ in range(runs):
        encode(msg)
    t1 = time.perf_counter()
    for _ in range(runs):
        decode(payload, type(msg))
    t2 = time.perf_counter()
    return (t1 - t0) / runs * 1e6, (t2 - t1) / runs * 1e6


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="python -m shared.codec_bench", description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=2000, help="encodes and decodes per message (default 2000)")
    args = parser.parse_args(argv)
    load = os.getloadavg()[0]
    for msg in examples():
        enc, dec = time_codec(msg, max(1, args.runs))
        print(f"{type(msg).__name__:14s} {len(encode(msg)):6d} B  encode {enc:7.1f} us  decode {dec:7.1f} us")
    print(f"({args.runs} runs each; {os.cpu_count()} CPUs, load average {load:.2f})")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
