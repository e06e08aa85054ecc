"""``waggle up``'s command line: resolve a stack from compose.yaml and supervise it until signalled."""

from __future__ import annotations

import argparse
import logging
import os
import shlex
import signal
import sys
from collections.abc import Sequence

from shared.args import ArgumentParser
from shared.supervisor.compose_file import ComposeError, load_stack
from shared.supervisor.process import BackoffPolicy, Supervisor

log = logging.getLogger("waggle.up")


def _parse_scale(items: Sequence[str]) -> dict[str, int]:
    scale: dict[str, int] = {}
    for item in items:
        name, sep, count = item.partition("=")
        if not sep or not name or not count.isdigit():
            raise ComposeError(f"--scale expects SERVICE=N, got {item!r}")
        scale[name] = int(count)
    return scale


def build_parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(
        prog="waggle up",
        description="Run a robot's services (as defined in compose.yaml) as supervised local processes.")
    parser.add_argument("services", nargs="*", metavar="SERVICE", help="services to run (default: all of the robot's)")
    parser.add_argument("--robot", help="robot id; reads deploy/<robot>.env next to the compose file if present")
    parser.add_argument("--profile",
                        help="compose profile (default: COMPOSE_PROFILES of the env file, else the robot id)")
    parser.add_argument("--compose", metavar="FILE", help="compose file (default: $WAGGLE_COMPOSE or ./compose.yaml)")
    parser.add_argument("--env-file", metavar="FILE", help="env file (default: deploy/<robot>.env)")
    parser.add_argument("--scale", action="append", default=[], metavar="SERVICE=N", help="replicas of a service")
    parser.add_argument("--log-dir", metavar="DIR", help="write each process's output to DIR/<service>-<n>.log")
    parser.add_argument("--backoff-initial", type=float, default=0.5, metavar="S", help="first restart delay [s]")
    parser.add_argument("--backoff-max", type=float, default=30.0, metavar="S", help="longest restart delay [s]")
    parser.add_argument("--dry-run", action="store_true", help="print the commands and environment, run nothing")
    parser.add_argument("--log-level", default=os.environ.get("WAGGLE_LOG_LEVEL", "INFO"), help="logging level")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=getattr(logging, str(args.log_level).upper(), logging.INFO),
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    if not args.robot and not args.profile:
        print("waggle up: give --robot ID (or --profile NAME)", file=sys.stderr)
        return 2
    try:
        stack = load_stack(args.compose, robot=args.robot, names=args.services, profile=args.profile,
                           env_file=args.env_file, scale=_parse_scale(args.scale))
        backoff = BackoffPolicy(initial_s=args.backoff_initial, max_s=max(args.backoff_max, args.backoff_initial))
    except (ComposeError, ValueError) as exc:
        print(f"waggle up: {exc}", file=sys.stderr)
        return 2
    if args.dry_run:
        for spec in stack.services:
            env = " ".join(f"{k}={shlex.quote(v)}" for k, v in sorted(spec.environment.items()))
            print(f"{spec.name} x{spec.replicas} (restart {spec.restart}): {env} {shlex.join(spec.argv())}")
        return 0
    supervisor = Supervisor(stack.services, backoff=backoff, log_dir=args.log_dir)
    print(f"waggle up: profile {stack.profile}, robot {stack.robot or '-'}: "
          + ", ".join(f"{s.name}x{s.replicas}" for s in stack.services) + " (Ctrl-C stops)", file=sys.stderr)

    def on_signal(signum, _frame) -> None:
        log.info("signal %s: stopping all services", signal.Signals(signum).name)
        supervisor.request_stop(signum)

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        code = supervisor.run()
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    if supervisor.failure is not None:  # a usage or configuration error: stopped everything, exits 2
        print(f"waggle up: {supervisor.failure}", file=sys.stderr)
    return code

