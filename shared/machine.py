"""What machine a figure was measured on, and how loaded it was.

Every figure the project publishes (eval, bench, trials) carries this next to it, so that a number read later
says on what hardware and under what load it was taken.

>>> info = machine_info()
>>> sorted(info) == ["code", "cores", "cpu", "load_avg", "memory_gib", "platform", "python", "utc"]
True
>>> len(info["load_avg"]) == 3 and info["cores"] >= 1
True
"""

from __future__ import annotations

import os
import platform
import sys
import time


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _memory_gib() -> float | None:
    try:
        return round(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30, 1)
    except (ValueError, OSError, AttributeError):
        return None


def load_avg() -> list[float]:
    """The 1, 5 and 15 minute load averages (runnable processes; compare with the core count)."""
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except OSError:
        return [float("nan")] * 3


def code_version() -> str | None:
    """The repository's commit (``git describe --always --dirty``: short hash, ``-dirty`` with uncommitted changes),
    or None outside a git checkout: which code a figure was measured on."""
    import subprocess
    from pathlib import Path

    try:
        out = subprocess.run(["git", "describe", "--always", "--dirty"], cwd=Path(__file__).resolve().parent,
                             capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    if out.returncode != 0:
        return None
    return out.stdout.strip() or None


def machine_info() -> dict:
    """CPU model, cores, memory, load averages, Python, the UTC time and the code's commit, as a JSON-able dict."""
    return {
        "code": code_version(),
        "cpu": _cpu_model(),
        "cores": os.cpu_count() or 1,
        "memory_gib": _memory_gib(),
        "load_avg": load_avg(),
        "python": sys.version.split()[0],
        "platform": platform.platform(terse=True),
        "utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }


def describe(info: dict) -> str:
    """One line for a table's caption.

    >>> describe({"cpu": "X", "cores": 2, "memory_gib": 24.0, "load_avg": [1.0, 2.0, 3.0], "utc": "T"})
    '2 cores (X), 24.0 GiB, load average 1.00 / 2.00 / 3.00 (1/5/15 min) at T'
    """
    la = info.get("load_avg") or [float("nan")] * 3
    return (f"{info.get('cores')} cores ({info.get('cpu')}), {info.get('memory_gib')} GiB, "
            f"load average {la[0]:.2f} / {la[1]:.2f} / {la[2]:.2f} (1/5/15 min) at {info.get('utc')}")
