"""shared.procs.stop_process with real child processes: the polite path, the kill path, an exited child."""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
import time

from shared.procs import stop_process

# Each child installs its SIGTERM handling, then says "ready": signalling it earlier would test nothing.
IGNORES_SIGTERM = ("import signal, time; signal.signal(signal.SIGTERM, signal.SIG_IGN); "
                   "print('ready', flush=True); time.sleep(60)")
EXITS_7_ON_SIGTERM = ("import signal, sys, time; signal.signal(signal.SIGTERM, lambda *_: sys.exit(7)); "
                      "print('ready', flush=True); time.sleep(60)")


def _start(code: str) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "ready"
    return proc


def test_a_child_that_exits_on_sigterm_is_not_killed(caplog):
    proc = _start(EXITS_7_ON_SIGTERM)
    caplog.set_level(logging.WARNING, logger="waggle.procs")
    t0 = time.monotonic()
    try:
        code = stop_process(proc, grace_s=10.0)
    finally:
        proc.kill()
        proc.wait()
        proc.stdout.close()
    assert code == 7  # its own exit code: it ran its handler, no SIGKILL
    assert time.monotonic() - t0 < 5.0
    assert "killing" not in caplog.text


def test_a_child_that_ignores_sigterm_is_killed_after_the_grace_period(caplog):
    proc = _start(IGNORES_SIGTERM)
    caplog.set_level(logging.WARNING, logger="waggle.procs")
    t0 = time.monotonic()
    try:
        code = stop_process(proc, grace_s=0.5, name="stubborn")
    finally:
        proc.kill()
        proc.wait()
        proc.stdout.close()
    elapsed = time.monotonic() - t0
    assert code == -signal.SIGKILL
    assert 0.5 <= elapsed < 5.0  # it waited out the grace period, then the kill was prompt
    assert "stubborn did not stop within 0.5 s; killing it" in caplog.text


def test_without_a_signal_it_only_waits_then_kills():
    """signum=None: the caller already signalled; a child that ignored it is still killed."""
    proc = _start(IGNORES_SIGTERM)
    proc.send_signal(signal.SIGTERM)
    try:
        code = stop_process(proc, grace_s=0.2, signum=None)
    finally:
        proc.kill()
        proc.wait()
        proc.stdout.close()
    assert code == -signal.SIGKILL


def test_an_exited_child_is_reaped_with_its_exit_code():
    proc = subprocess.Popen([sys.executable, "-c", "raise SystemExit(3)"])
    os.waitid(os.P_PID, proc.pid, os.WEXITED | os.WNOWAIT)  # until it has exited, leaving it to be reaped
    assert stop_process(proc, grace_s=0.0) == 3


def test_cpu_seconds_reads_what_a_busy_child_has_used():
    from shared.procs import cpu_seconds

    busy = subprocess.Popen([sys.executable, "-c", "import time\nt = time.process_time()\n"
                             "while time.process_time() - t < 0.6: pass\ntime.sleep(30)"])
    try:
        used = None
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline:
            used = cpu_seconds(busy.pid)
            if used is not None and used >= 0.6:
                break
            time.sleep(0.1)
        assert used is not None and 0.6 <= used < 5.0
    finally:
        busy.kill()
        busy.wait()
    assert cpu_seconds(busy.pid) is None  # gone
