"""``waggle status``: the live services of each robot, with their reject counters.

Liveliness tokens say who is alive; the services' periodic
:class:`~shared.messages.ServiceStatus` messages give the counters. Given
several ``--connect`` endpoints, one session is opened per endpoint, so that
looking at two robots' domains never bridges them.
"""

from __future__ import annotations

import json
import sys
import threading
import time

from shared import keys
from shared.args import ArgumentParser
from shared.messages import MessageError, ServiceStatus, decode
from shared.service import ZenohTransport, open_session
from shared.zenoh_config import ZenohSettings, add_zenoh_arguments, settings_from_args


def collect(transport, wait_s: float) -> tuple[list[tuple[str, str, str]], dict[tuple[str, str, str], ServiceStatus]]:
    """Live (robot, service, worker) triples and their latest status, gathered for up to ``wait_s``.

    Peers connected through a common one learn of each other by gossip, which takes a moment, so
    liveliness is watched over the window (not asked once), for at least half of it.
    """
    statuses: dict[tuple[str, str, str], ServiceStatus] = {}
    live: set[tuple[str, str, str]] = set()
    lock = threading.Lock()

    def on_status(_key: str, payload: bytes) -> None:
        try:
            msg = decode(payload, ServiceStatus)
        except MessageError:
            return
        with lock:
            statuses[(msg.robot, msg.service, msg.worker)] = msg

    def on_alive(key: str, alive: bool) -> None:
        try:
            triple = keys.parse_alive(key)
        except ValueError:
            return
        with lock:
            (live.add if alive else live.discard)(triple)

    transport.subscribe(keys.STATUS_ALL, on_status)
    transport.watch_alive(keys.ALIVE_ALL, on_alive)
    started = time.monotonic()
    for key in transport.alive(keys.ALIVE_ALL, timeout_s=min(wait_s, 1.0)):
        on_alive(key, True)
    while time.monotonic() - started < wait_s:
        with lock:
            complete = bool(live) and all(t in statuses for t in live)
        if complete and time.monotonic() - started >= wait_s / 2:
            break
        time.sleep(0.05)
    with lock:
        return sorted(live), dict(statuses)


def format_table(live, statuses) -> str:
    if not live:
        return "no live waggle services found"
    rows = [("ROBOT", "SERVICE", "WORKER", "PROCESSED", "UPTIME_S", "REJECTED")]
    for triple in live:
        st = statuses.get(triple)
        if st is None:
            rows.append((*triple, "?", "?", "(no status yet)"))
            continue
        rejected = ", ".join(f"{k}={v}" for k, v in sorted(st.rejected.items())) or "0"
        rows.append((*triple, str(st.processed), f"{st.uptime_s:.0f}", rejected))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]) - 1)]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(r[:-1], widths, strict=True)) + "  " + r[-1] for r in rows)


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="waggle status", description=__doc__.splitlines()[0])
    parser.add_argument("--wait", type=float, default=2.0, help="seconds to wait for status messages [s]")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    add_zenoh_arguments(parser)
    args = parser.parse_args(argv)
    base = settings_from_args(args)
    endpoints = base.connect or [None]
    live_all, status_all = [], {}
    for endpoint in endpoints:
        settings = ZenohSettings(base.mode, [endpoint] if endpoint else [], base.listen, base.multicast,
                                 base.config_file)
        try:
            with open_session(settings) as session:
                transport = ZenohTransport(session)
                live, statuses = collect(transport, args.wait)
                transport.close()
        except Exception as exc:  # zenoh raises ZError for unreachable endpoints
            print(f"waggle status: cannot open zenoh session ({endpoint or 'scouting'}): {exc}", file=sys.stderr)
            return 2
        live_all += live
        status_all.update(statuses)
    live_all = sorted(set(live_all))
    if args.json:
        out = [{"robot": r, "service": s, "worker": w,
                "processed": getattr(status_all.get((r, s, w)), "processed", None),
                "rejected": getattr(status_all.get((r, s, w)), "rejected", None)} for r, s, w in live_all]
        print(json.dumps(out))
    else:
        print(format_table(live_all, status_all))
    return 0
