"""``waggle replay FILE.mcap [--rate N] [--loop] [--robot NEW] [--all]``: a recording back onto zenoh.

Reads a ``waggle record`` file (:mod:`services.replay.player`) and publishes its messages with their timing:
the gaps between stamps, divided by ``--rate`` (default 1; 0: as fast as possible). By default it publishes
the robot's inputs only (camera, odometry, scan, localisation frame, clock), so that fresh services
(``waggle up``, or single ones: detect, track, classify, decode) recompute the rest and a field failure can be
debugged offline; ``--all`` publishes everything recorded except ``cmd_vel``, ``--with-cmd-vel`` that too
(it drives a robot that listens). ``--robot NEW`` publishes under another robot id. ``--loop`` plays it again
and again, each round's stamps after the last (services see time move on, never back). Zenoh flags as every
service takes them (``--connect``, ``--listen``, ``--mode``, env ``WAGGLE_*``).
"""

from __future__ import annotations

import argparse
import logging
import sys
import time

from services.replay.player import RecordingError, groups, read_recording, rename, select
from shared.args import ArgumentParser
from shared.messages import encode
from shared.zenoh_config import add_zenoh_arguments, settings_from_args

log = logging.getLogger("waggle.replay")
LOOP_GAP_S = 0.1  # [s] of stamps between the end of one round and the start of the next
# [s] of wall time between opening the session and the first message: zenoh's routes to the subscribers
# already running are set up in that time (published before, the first messages would go nowhere)
ROUTES_S = 1.0


def build_parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog="waggle replay", description="publish a waggle record file back onto zenoh")
    p.add_argument("file", help="the .mcap file (or rosbag2 folder) waggle record wrote")
    p.add_argument("--rate", type=float, default=1.0, help="playback speed (default 1; 0: as fast as possible)")
    p.add_argument("--loop", action="store_true", help="play it again and again (until Ctrl-C)")
    p.add_argument("--robot", default=None, help="publish under this robot id instead of the recorded one")
    p.add_argument("--all", action="store_true", help="publish everything recorded, not only the robot's inputs")
    p.add_argument("--with-cmd-vel", action="store_true", help="also publish the recorded cmd_vel (drives a robot)")
    p.add_argument("--log-level", default="INFO", help="logging level (default INFO)")
    add_zenoh_arguments(p)
    return p


def plan(items, everything: bool, with_cmd_vel: bool, robot: str | None) -> list:
    """What a replay publishes, in order (see the module)."""
    chosen = select(items, everything=everything or with_cmd_vel)
    if not with_cmd_vel:
        chosen = [it for it in chosen if not it[1].endswith("/base/cmd_vel")]
    return rename(chosen, robot) if robot else chosen


def play(publish, items, rate: float, rounds: int | None = 1, sleep=time.sleep, clock=time.monotonic) -> int:
    """Publish ``items`` through ``publish(key, payload)`` paced at ``rate``; ``rounds`` None loops forever.

    Returns the messages published. Each later round's stamps are shifted past the previous round's last.
    """
    import dataclasses

    if not items:
        return 0
    span = items[-1][0] - items[0][0]
    sent, shift, n = 0, 0.0, 0
    while rounds is None or n < rounds:
        start_wall, first = clock(), items[0][0]
        for group in groups(items):
            if rate > 0:
                wait = (group[0][0] - first) / rate - (clock() - start_wall)
                if wait > 0:
                    sleep(wait)
            for stamp, key, msg in group:
                out = dataclasses.replace(msg, stamp=stamp + shift) if shift else msg
                publish(key, encode(out))
                sent += 1
        n += 1
        shift += span + LOOP_GAP_S
    return sent


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=getattr(logging, str(args.log_level).upper(), logging.INFO),
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    if not args.rate >= 0:
        print(f"waggle replay: --rate {args.rate}: expected >= 0", file=sys.stderr)
        return 2
    try:
        items = plan(read_recording(args.file), args.all, args.with_cmd_vel, args.robot)
        settings = settings_from_args(args)
    except (RecordingError, ValueError) as exc:
        print(f"waggle replay: {exc}", file=sys.stderr)
        return 2
    if not items:
        print(f"waggle replay: {args.file}: nothing to publish (use --all for everything recorded)", file=sys.stderr)
        return 2
    print(f"waggle replay: {len(items)} messages, {items[-1][0] - items[0][0]:.1f} s of robot time, "
          f"rate {args.rate:g}x{', looping' if args.loop else ''}", flush=True)
    from shared.service import ZenohTransport, open_session

    with open_session(settings) as session:
        transport = ZenohTransport(session)
        time.sleep(ROUTES_S)
        try:
            sent = play(transport.publish, items, args.rate, rounds=None if args.loop else 1)
        except KeyboardInterrupt:
            print("waggle replay: stopped", file=sys.stderr)
            return 130
        finally:
            transport.close()
    print(f"waggle replay: published {sent} messages", flush=True)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
