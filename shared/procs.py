"""Stopping child processes: ask politely, wait, then kill.

One place for the "terminate, wait, kill what is left" sequence that the
supervisor, the benchmarks and the tests all need, so every caller gets the
same handling of a child that ignores SIGTERM or has already exited.
"""

from __future__ import annotations

import logging
import os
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


def cpu_seconds(pid: int) -> float | None:
    """User + system CPU time [s] a running process has used so far, from ``/proc/<pid>/stat`` (Linux); None
    where that cannot be read (another OS, a process that has gone).

    >>> import os
    >>> used = cpu_seconds(os.getpid())
    >>> used is None or used >= 0.0
    True
    """
    try:
        with open(f"/proc/{int(pid)}/stat", encoding="ascii", errors="replace") as fh:
            text = fh.read()
        # the command name (field 2) is in parentheses and may hold spaces: the fields after its last ')' start
        # with field 3 (state), so utime and stime (fields 14 and 15) are the 12th and 13th of them
        fields = text[text.rindex(")") + 2:].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None
