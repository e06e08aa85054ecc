"""The debounce of the pose service: a per-frame label counts once it has held for long enough of message stamps.

:class:`Debouncer` turns the classifier's per-frame labels (:mod:`services.pose.vocabulary`) into commands,
on message stamps, never the wall clock: a pose counts after :attr:`DebounceParams.hold_s` (the stop after its
own, shorter hold), brief "unknown" frames do not break a hold, and a held pose repeats its command once a
second.
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class DebounceParams:
    """Settings of :class:`Debouncer`."""

    hold_s: float = 0.5  # [s] of stamps a label must hold before it counts
    # [s] the same for the emergency stop, shorter: a robot must halt within 0.5 s of her arms reaching the pose
    # (None: hold_s). Chosen on development seeds by python -m sim_bridge.checks.stop_hold: the longest of 0.2,
    # 0.25, 0.3 and 0.5 s whose every latency stayed within 0.5 s, with no false stop in 90 transitions between
    # the other poses (docs/pose/stop_hold_development.json); its figures on the report seeds are in
    # docs/pose/stop_hold_report.json.
    stop_hold_s: float | None = 0.2
    max_gap_s: float = 0.5  # [s] a longer silence between frames restarts the hold (the stream stalled)
    repeat_s: float = 1.0  # [s] while the pose is held, repeat the command this often (lost-message safety)
    max_dropout_s: float = 0.2  # [s] "unknown" frames (noise, brief occlusion) this short do not break a hold
    window: int = 64  # frames kept for the confidence mean and the payloads (bounded memory)


@dataclass
class Held:
    """A label that has held long enough: emitted by :meth:`Debouncer.update`."""

    label: str
    since: float  # [s] stamp of its first frame
    held_s: float  # [s]
    frames: int
    confidence: float  # mean per-frame confidence over the hold
    # per-frame extras (targets, positions) of the last frames, oldest first
    payloads: list = field(default_factory=list)
    first: bool = True  # True on the first emission of this hold


class Debouncer:
    """Turns per-frame labels into commands that held for ``hold_s`` of message stamps.

    Any frame with a different label restarts the hold; so does a gap longer
    than ``max_gap_s`` between stamps. Frames labelled ``dropout`` ("unknown":
    the arms could not be read) for at most ``max_dropout_s`` since the last
    agreeing frame are skipped instead (they neither count nor break the hold). Labels in ``quiet`` ("neutral",
    "unknown") are tracked but never emitted. A stamp older than the last one
    is refused (returns None and counts in :attr:`out_of_order`).

    Examples
    --------
    >>> deb = Debouncer(DebounceParams(hold_s=0.5, stop_hold_s=None))  # the stop's own hold is shorter
    >>> [deb.update(t, "stop") is not None for t in (0.0, 0.2, 0.4, 0.5, 0.6)]
    [False, False, False, True, False]
    >>> deb.update(0.7, "neutral") is None, deb.update(0.8, "stop") is None
    (True, True)
    >>> deb.update(0.9, "unknown") is None, deb.update(1.3, "stop").held_s  # a 0.1 s dropout does not reset
    (True, 0.5)
    """

    def __init__(self, params: DebounceParams = DebounceParams(), quiet: tuple[str, ...] = ("neutral", "unknown"),
                 dropout: str = "unknown") -> None:
        self.params = params
        self.quiet = quiet
        self.dropout = dropout
        self.last_agree = 0.0
        self.label: str | None = None
        self.since = 0.0
        self.last_stamp: float | None = None
        self.last_emit: float | None = None
        self.frames = 0
        self.confidences: collections.deque[float] = collections.deque(maxlen=params.window)
        self.payloads: collections.deque = collections.deque(maxlen=params.window)
        self.out_of_order = 0

    def reset(self) -> None:
        self.label = None
        self.last_emit = None
        self.frames = 0
        self.confidences.clear()
        self.payloads.clear()

    def update(self, stamp: float, label: str, confidence: float = 1.0, payload=None) -> Held | None:
        """Feed one frame; return a :class:`Held` when ``label`` has held ``hold_s`` (and on each repeat)."""
        if not math.isfinite(stamp) or (self.last_stamp is not None and stamp < self.last_stamp):
            self.out_of_order += 1
            return None
        if self.last_stamp is not None and stamp - self.last_stamp > self.params.max_gap_s:
            self.reset()
        self.last_stamp = stamp
        if (label == self.dropout and self.label is not None and self.label != label
                and stamp - self.last_agree <= self.params.max_dropout_s):
            return None
        if label != self.label:
            self.reset()
            self.label, self.since = label, stamp
        self.last_agree = stamp
        self.frames += 1
        self.confidences.append(float(confidence))
        self.payloads.append(payload)
        held = stamp - self.since
        stop_hold = self.params.stop_hold_s
        need = stop_hold if label == "stop" and stop_hold is not None else self.params.hold_s
        if label in self.quiet or held < need - 1e-9:
            return None
        first = self.last_emit is None
        if not first and stamp - self.last_emit < self.params.repeat_s - 1e-9:
            return None
        self.last_emit = stamp
        return Held(label=label, since=self.since, held_s=held, frames=self.frames,
                    confidence=float(np.mean(self.confidences)), payloads=list(self.payloads), first=first)
