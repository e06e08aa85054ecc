"""Two real `waggle` services in separate processes, as zenoh peers on 127.0.0.1 with
multicast off: a trace goes in, classify passes its result to decode, a goal comes out.
`waggle status` lists both with their reject counters, and SIGTERM stops each within 1 s.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from shared import keys
from shared.messages import GestureTrace, Goal, decode, encode
from shared.procs import stop_process
from shared.service import ZenohTransport, open_session
from shared.zenoh_config import ZenohSettings

ROBOT = "pkg1"


def waggle_cmd() -> list[str]:
    exe = Path(sys.executable).with_name("waggle")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "shared.cli"]


def triangle_trace(theta_rad: float, duration_s: float) -> GestureTrace:
    """A clean triangle whose start vertex points at theta from its centroid (observer frame)."""
    angles = theta_rad + np.radians([0.0, 120.0, 240.0])
    corners = np.stack([np.cos(angles), np.sin(angles)], axis=1) * 0.23 + np.array([2.0, 0.0])
    pts = []
    for i in range(3):
        a, b = corners[i], corners[(i + 1) % 3]
        pts += [a + (b - a) * s for s in np.linspace(0, 1, 60, endpoint=False)]
    pts.append(corners[0])
    pts = np.array(pts)
    t = np.linspace(0.0, duration_s, len(pts))
    return GestureTrace(t=t.tolist(), x=pts[:, 0].tolist(), y=pts[:, 1].tolist(), t_start=0.0, t_end=duration_s,
                        observer_x=1.0, observer_y=1.0, observer_yaw=0.0, stamp=duration_s)


def wait_for(predicate, timeout_s: float, what: str):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.1)
    pytest.fail(f"timed out after {timeout_s} s waiting for {what}")


@pytest.fixture
def two_services(free_port):
    endpoint = f"tcp/127.0.0.1:{free_port}"
    env = dict(os.environ, WAGGLE_LOG_LEVEL="WARNING")
    procs = [
        subprocess.Popen([*waggle_cmd(), "classify", "--robot", ROBOT, "--worker", "c0", "--listen", endpoint,
                          "--no-multicast"], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True),
        subprocess.Popen([*waggle_cmd(), "decode", "--robot", ROBOT, "--worker", "d0", "--connect", endpoint,
                          "--no-multicast"], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True),
    ]
    try:
        yield endpoint, procs
    finally:
        for p in procs:
            stop_process(p, grace_s=5.0)


def test_two_services_pass_a_message_and_report_status(two_services):
    endpoint, procs = two_services
    with open_session(ZenohSettings(connect=[endpoint], multicast=False)) as session:
        transport = ZenohTransport(session)
        wait_for(lambda: len(transport.alive(keys.alive_pattern(ROBOT), timeout_s=0.5)) == 2, 30.0,
                 "both services' liveliness tokens")
        goals = []
        transport.subscribe(keys.goal(ROBOT), lambda k, p: goals.append(decode(p, Goal)))
        time.sleep(0.3)  # let the subscription propagate to the peers
        # one malformed trace first: it must be counted, not crash the service
        transport.publish(keys.gesture_trace(ROBOT), b"\x93not a trace")
        transport.publish(keys.gesture_trace(ROBOT), encode(triangle_trace(math.radians(60.0), 24.0)))
        goal = wait_for(lambda: goals[-1] if goals else None, 15.0, "a decoded goal")
        assert math.degrees(goal.theta_rad) == pytest.approx(60.0, abs=3.0)
        assert goal.r_m > 0

        status = subprocess.run([*waggle_cmd(), "status", "--connect", endpoint, "--no-multicast", "--wait", "3"],
                                capture_output=True, text=True, timeout=60)
        assert status.returncode == 0, status.stderr
        lines = status.stdout.splitlines()
        assert lines[0].split()[:3] == ["ROBOT", "SERVICE", "WORKER"]
        rows = {(ln.split()[1], ln.split()[2]): ln for ln in lines[1:]}
        assert ("classify", "c0") in rows and ("decode", "d0") in rows, status.stdout
        assert "bad GestureTrace=1" in rows[("classify", "c0")]
        transport.close()

    for p in procs:
        assert p.poll() is None, p.stdout.read()
        p.send_signal(signal.SIGTERM)
    for p in procs:
        started = time.monotonic()
        p.wait(timeout=5)
        assert time.monotonic() - started <= 1.0, "service took longer than 1 s to stop after SIGTERM"
        assert p.returncode == 0
