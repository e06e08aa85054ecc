"""Reading gesture trace files: CSV with a ``t,x,y`` header, or JSON lines.

Every problem raises :class:`TraceFileError` with a one-line message that
names it (and the line), which the CLI prints before exiting with code 2.

Formats
-------
CSV
    A header naming at least the columns ``t``, ``x``, ``y`` (seconds,
    metres; any order, extra columns ignored), then one sample per row.
JSON lines
    One object per line with numeric ``t``, ``x``, ``y``.

Time must be non-decreasing; every value finite.

Examples
--------
>>> import io
>>> read_trace_text("t,x,y\\n0,1,2\\n0.1,1.1,2\\n")[0].tolist()
[0.0, 0.1]
>>> read_trace_text('{"t": 0, "x": 1, "y": 2}\\n{"t": 1, "x": 1, "y": 3}\\n')[2].tolist()
[2.0, 3.0]
>>> read_trace_text("0,1,2\\n")
Traceback (most recent call last):
...
services.classify.trace_io.TraceFileError: line 1: missing header: expected columns t,x,y, got '0,1,2'
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np

#: Largest trace accepted (as the GestureTrace message).
MAX_SAMPLES = 100_000
MAX_FILE_BYTES = 32 * 1024 * 1024


class TraceFileError(ValueError):
    """A malformed trace file; the message is one line."""


def _number(value, line: int, name: str) -> float:
    if isinstance(value, bool):
        raise TraceFileError(f"line {line}: {name} is not a number ({value!r})")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise TraceFileError(f"line {line}: {name} is not a number ({str(value)[:40]!r})") from None
    if not math.isfinite(v):
        raise TraceFileError(f"line {line}: {name} is not finite ({str(value)[:40]!r})")
    return v


def _check(t: list[float], lines: list[int]) -> None:
    if not t:
        raise TraceFileError("no samples")
    if len(t) > MAX_SAMPLES:
        raise TraceFileError(f"too many samples ({len(t)} > {MAX_SAMPLES})")
    for i in range(1, len(t)):
        if t[i] < t[i - 1]:
            raise TraceFileError(f"line {lines[i]}: t is not sorted ({t[i]} after {t[i - 1]})")


def _read_jsonl(text: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t, x, y, lines = [], [], [], []
    for n, raw in enumerate(text.splitlines(), start=1):
        if not raw.strip():
            continue
        try:
            obj = json.loads(raw)
        except json.JSONDecodeError as exc:
            raise TraceFileError(f"line {n}: not valid JSON ({exc.msg})") from None
        if not isinstance(obj, dict):
            raise TraceFileError(f"line {n}: expected an object with t, x, y")
        for key in ("t", "x", "y"):
            if key not in obj:
                raise TraceFileError(f"line {n}: missing {key!r}")
        t.append(_number(obj["t"], n, "t"))
        x.append(_number(obj["x"], n, "x"))
        y.append(_number(obj["y"], n, "y"))
        lines.append(n)
    _check(t, lines)
    return np.array(t), np.array(x), np.array(y)


def _read_csv(text: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rows = csv.reader(io.StringIO(text))
    header, header_line = None, 0
    for n, row in enumerate(rows, start=1):
        if row and any(cell.strip() for cell in row):
            header, header_line = [c.strip().lower() for c in row], n
            break
    if header is None:
        raise TraceFileError("empty file")
    missing = [c for c in ("t", "x", "y") if c not in header]
    if missing:
        raise TraceFileError(f"line {header_line}: missing header: expected columns t,x,y, "
                             f"got {','.join(header)[:60]!r}")
    it, ix, iy = header.index("t"), header.index("x"), header.index("y")
    t, x, y, lines = [], [], [], []
    for n, row in enumerate(rows, start=header_line + 1):
        if not row or not any(cell.strip() for cell in row):
            continue
        if len(row) != len(header):
            raise TraceFileError(f"line {n}: expected {len(header)} columns, got {len(row)}")
        t.append(_number(row[it].strip(), n, "t"))
        x.append(_number(row[ix].strip(), n, "x"))
        y.append(_number(row[iy].strip(), n, "y"))
        lines.append(n)
    _check(t, lines)
    return np.array(t), np.array(x), np.array(y)


def read_trace_text(text: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Parse trace text (format sniffed from the first non-blank character)."""
    stripped = text.lstrip()
    if not stripped:
        raise TraceFileError("empty file")
    if stripped.startswith("{"):
        return _read_jsonl(text)
    return _read_csv(text)


def read_trace(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read a trace file into arrays t [s], x [m], y [m]; raise TraceFileError."""
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise TraceFileError(f"file too large ({size} bytes)")
        data = path.read_bytes()
    except OSError as exc:
        raise TraceFileError(f"cannot read: {exc.strerror or exc}") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise TraceFileError("not a text file (invalid UTF-8)") from None
    return read_trace_text(text)


def write_trace_csv(path: str | Path, t, x, y) -> None:
    """Write a trace as CSV with the ``t,x,y`` header."""
    with open(path, "w", encoding="utf-8", newline="") as handle:
        handle.write("t,x,y\n")
        for a, b, c in zip(t, x, y, strict=True):
            handle.write(f"{float(a):.4f},{float(b):.5f},{float(c):.5f}\n")
