"""``waggle sim SCENARIO``: run the simulator bridge for a scenario.

SCENARIO is a scenario file (see :mod:`sim_bridge.scenario`) or the name of a
shipped one (``testbed``, ``depot``: ``sim_bridge/scenarios/<name>.yaml``).

Examples::

    waggle sim testbed                         # 1x real time, zenoh domains on 127.0.0.1:7450.. (+7550 truth)
    waggle sim depot --rate max --duration 20 --in-process --png out/depot.png
    waggle sim testbed --rate 2 --video out/run.mp4 --dump-frames out/frames --dump-every 30

A robot's services join its domain with ``--connect <endpoint> --no-multicast``;
the endpoints are printed at start. Exit codes: 0 done, 2 bad input (one line on
stderr naming the problem), 1 runtime failure (e.g. a port in use).
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
from pathlib import Path

from shared.args import ArgumentParser
from sim_bridge.bridge import DEFAULT_BASE_PORT, TRUTH_DOMAIN, Bridge, CoreParams, SimCore, domain_endpoints


def _rate(text: str) -> float:
    if text.strip().lower() in ("max", "0", "inf"):
        return 0.0
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--rate {text!r}: expected a positive number or 'max'") from None
    if not (value > 0 and value < 1e6):
        raise argparse.ArgumentTypeError(f"--rate {text!r}: expected a positive number or 'max'")
    return value


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, not {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, not {text!r}")
    return value


def _endpoint(text: str) -> tuple[str, str]:
    name, sep, ep = text.partition("=")
    if not sep or not name or not ep.startswith(("tcp/", "udp/", "unixsock-stream/")):
        raise argparse.ArgumentTypeError(f"--endpoint {text!r}: expected ROBOT=tcp/127.0.0.1:PORT")
    return name, ep


def build_parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog="waggle sim", description="Run the pymunk simulator bridge for a scenario.",
                                epilog="Shipped scenarios: testbed, depot. Ground truth is published in the 'sim' "
                                       "domain only.")
    p.add_argument("scenario", help="scenario file, or the name of a shipped scenario (testbed, depot)")
    p.add_argument("--seed", type=int, help="override the scenario's seed")
    p.add_argument("--rate", type=_rate, default=1.0, metavar="1|N|max",
                   help="real-time factor: sim seconds per wall second, or 'max' (default 1)")
    p.add_argument("--duration", type=_positive, metavar="S",
                   help="stop after S seconds of sim time (default: run until signalled)")
    p.add_argument("--base-port", type=int, default=DEFAULT_BASE_PORT,
                   help=f"robot i listens on tcp/127.0.0.1:<base+i>, truth on <base+100> (default {DEFAULT_BASE_PORT})")
    p.add_argument("--endpoint", type=_endpoint, action="append", default=[], metavar="ROBOT=EP",
                   help="override one domain's listen endpoint (ROBOT may be 'sim' for ground truth)")
    p.add_argument("--in-process", action="store_true",
                   help="no zenoh: run the world alone (with --duration, for PNG/video)")
    p.add_argument("--no-camera", action="store_true", help="do not render cameras (odometry, clock, truth only)")
    p.add_argument("--cameras", metavar="ROBOTS",
                   help="comma-separated robots whose cameras are rendered (default all)")
    p.add_argument("--no-truth", action="store_true", help="do not publish ground truth")
    p.add_argument("--png", metavar="FILE", help="write a top-view PNG of the world at the end")
    p.add_argument("--video", metavar="FILE", help="record the top view as .mp4 or .gif")
    p.add_argument("--dump-frames", metavar="DIR", help="write camera frames as PNG into DIR")
    p.add_argument("--dump-every", type=int, default=30, metavar="N", help="dump every N-th camera frame (default 30)")
    p.add_argument("--check", action="store_true", help="validate the scenario, print the domains and exit")
    p.add_argument("--log-level", default=os.environ.get("WAGGLE_LOG_LEVEL", "INFO"))
    return p


def resolve_scenario_path(arg: str) -> Path:
    from sim_bridge.scenario import example_path

    p = Path(arg)
    if p.is_file():
        return p
    shipped = example_path(arg)
    if shipped.is_file() and os.sep not in arg:
        return shipped
    return p


def main(argv: list[str] | None = None) -> int:
    from shared.maps import MapError
    from sim_bridge.scenario import ScenarioError, load_scenario
    from sim_bridge.world import World

    parser = build_parser()
    args = parser.parse_args(argv)
    import cv2

    cv2.setNumThreads(1)  # the render loop is one thread; don't fight the robot's services for the cores
    logging.basicConfig(level=getattr(logging, str(args.log_level).upper(), logging.INFO),
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    if args.dump_every < 1:
        print("waggle sim: --dump-every must be >= 1", file=sys.stderr)
        return 2
    if args.seed is not None and args.seed < 0:
        print("waggle sim: --seed must be >= 0", file=sys.stderr)
        return 2
    if args.video and Path(args.video).suffix.lower() not in (".mp4", ".gif"):
        print(f"waggle sim: --video {args.video!r}: must end in .mp4 or .gif", file=sys.stderr)
        return 2
    try:
        scenario = load_scenario(resolve_scenario_path(args.scenario))
        world = World.from_scenario(scenario, seed=args.seed)
    except (ScenarioError, MapError) as exc:
        print(f"waggle sim: {exc}", file=sys.stderr)
        return 2
    robots = world.robot_names
    if not 1 <= args.base_port <= 65535 - 100:
        print(f"waggle sim: --base-port {args.base_port}: must lie in [1, 65435] (truth goes on base + 100)",
              file=sys.stderr)
        return 2
    overrides = dict(args.endpoint)
    unknown = sorted(set(overrides) - set(robots) - {TRUTH_DOMAIN})
    if unknown:
        print(f"waggle sim: --endpoint {unknown[0]!r}: no such robot in the scenario (robots: {', '.join(robots)})",
              file=sys.stderr)
        return 2
    cams = None
    if args.cameras:
        cams = tuple(c.strip() for c in args.cameras.split(",") if c.strip())
        bad = [c for c in cams if c not in robots]
        if bad:
            print(f"waggle sim: --cameras {bad[0]!r}: no such robot", file=sys.stderr)
            return 2
    endpoints = domain_endpoints(robots, args.base_port, overrides)
    print(f"waggle sim: scenario {scenario.name!r} ({scenario.source}), seed {world.seed}, "
          f"rate {'max' if args.rate == 0 else f'{args.rate:g}x'}")
    if not args.in_process:
        for domain, ep in endpoints.items():
            what = ("ground truth (evaluation only)" if domain == TRUTH_DOMAIN
                    else f"robot {domain} ({world.robot_kind(domain)})")
            print(f"  domain {domain:<12} {ep:<24} {what}: join with --connect {ep} --no-multicast")
    if args.check:
        return 0
    if args.in_process and args.duration is None:
        print("waggle sim: --in-process needs --duration", file=sys.stderr)
        return 2

    core = SimCore(world, CoreParams(cameras=not args.no_camera, camera_robots=cams, truth=not args.no_truth))
    recorder = view = None
    if args.png or args.video:
        from sim_bridge.topview import RunRecorder, TopView

        view = TopView(world.static)
        if args.video:
            recorder = RunRecorder(view, every_s=0.2)
    dumped: dict[str, int] = {}

    def on_tick(c: SimCore) -> None:
        if recorder is not None:
            recorder.maybe_add(c.world)
        if args.dump_frames:
            from sim_bridge.topview import save_camera_frame

            for robot, n in c.frames.items():
                if n and n != dumped.get(robot) and n % args.dump_every == 1 and robot in c.last_frames:
                    dumped[robot] = n
                    save_camera_frame(args.dump_frames, robot, n, c.last_frames[robot])

    sessions = {}
    try:
        if args.in_process:
            from shared.service import InProcessBus

            transports = {d: InProcessBus().transport() for d in endpoints}
        else:
            from shared.service import ZenohTransport
            from sim_bridge.bridge import open_domain_sessions

            try:
                sessions = open_domain_sessions(endpoints)
            except Exception as exc:  # zenoh raises its own error types
                print(f"waggle sim: cannot open the zenoh domains ({exc}); is another bridge using the ports?",
                      file=sys.stderr)
                return 1
            transports = {d: ZenohTransport(s) for d, s in sessions.items()}
        bridge = Bridge(core, transports, rate=args.rate)
        from shared.service import install_stop_handlers

        install_stop_handlers(bridge.stop)
        try:
            bridge.run(duration_s=args.duration, on_tick=on_tick)
        finally:
            bridge.close()
    finally:
        for s in sessions.values():
            s.close()
    print(f"waggle sim: stopped at t = {world.time:.2f} s; {bridge.stats.published} messages, "
          f"{bridge.stats.commands} commands; counters {({r: dict(world.counters(r)) for r in robots})}")
    if args.png:
        from sim_bridge.topview import save_png

        print(f"waggle sim: top view -> {save_png(args.png, view.draw(world))}")
    if recorder is not None and recorder.frames:
        print(f"waggle sim: video ({len(recorder.frames)} frames) -> {recorder.write(args.video)}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
