"""Stopping child processes: ask politely, wait, then kill.

One place for the "terminate, wait, kill what is left" sequence that the
supervisor, the benchmarks and the tests all need, so every caller gets the
same handling of a child that ignores SIGTERM or has already exited.
"""

from __future__ import annotations

import logging
import signal
import subprocess

log = logging.getLogger("waggle.procs")


def stop_process(proc: subprocess.Popen, grace_s: float = 5.0, signum: int | None = signal.SIGTERM,
                 kill_wait_s: float | None = 5.0, name: str | None = None) -> int | None:
    """Stop ``proc``: send ``signum``, wait up to ``grace_s``, then SIGKILL it and wait again.

    A process that has already exited is only reaped.

    Parameters
    ----------
    proc : subprocess.Popen
        The child to stop.
    grace_s : float
        How long it may take to exit after ``signum`` [s].
    signum : int or None
        The polite signal (default SIGTERM). None sends nothing: the caller
        has already signalled it (e.g. several children at once, so that they
        shut down in parallel) and only the wait and the kill are left.
    kill_wait_s : float or None
        How long to wait for it to die after SIGKILL [s]; None waits for ever.
    name : str, optional
        What to call it in the warning logged when it has to be killed
        (default: its pid).

    Returns
    -------
    int or None
        Its exit code (negative: the signal that ended it), or None if it was
        still running ``kill_wait_s`` after the SIGKILL (in uninterruptible
        sleep, say).
    """
    if signum is not None:
        proc.send_signal(signum)  # a no-op once the child has been reaped
    try:
        return proc.wait(timeout=max(0.0, grace_s))
    except subprocess.TimeoutExpired:
        if signum is None:  # the caller's signal went out earlier: grace_s is what was left of its wait
            log.warning("%s did not stop in time; killing it", name or f"pid {proc.pid}")
        else:
            log.warning("%s did not stop within %.1f s; killing it", name or f"pid {proc.pid}", grace_s)
    proc.kill()
    try:
        return proc.wait(timeout=kill_wait_s)
    except subprocess.TimeoutExpired:
        log.error("%s is still running %.1f s after SIGKILL", name or f"pid {proc.pid}", kill_wait_s)
        return None
