"""The judge's verdict on a phase that failed (raised by the phases, the human's walks and the runners)."""

from __future__ import annotations


class DemoError(RuntimeError):
    """A phase that did not do what was expected: which phase, expected, seen."""

    def __init__(self, phase: str, expected: str, seen: str) -> None:
        super().__init__(f"phase {phase!r} failed: expected {expected}; saw {seen}")
        self.phase, self.expected, self.seen = phase, expected, seen
