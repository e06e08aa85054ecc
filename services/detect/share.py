"""How N detect workers on one camera split its frames (pure logic, no I/O).

Semantics
---------
* Membership is the set of live detect workers of the robot, from the
  liveliness tokens ``waggle/<robot>/alive/detect/<worker>``; a worker always
  counts itself.
* With the live worker ids sorted, ``members[k]`` owns every frame with
  ``frame_seq % N == k``. Every frame therefore has exactly one owner, and a
  worker only ever looks at the frames it owns.
* When a worker's token goes (it stopped, or its zenoh session died), the
  others recompute the split as soon as the liveliness drop arrives; from
  then on its frames go to the survivors.
* Exactly-once holds while membership is stable and every worker keeps up
  with its share (``camera rate / N`` per worker). Two documented exceptions:
  (1) during a membership change, until every worker has seen it (the
  liveliness propagation time, milliseconds on one host), a frame may be
  processed by two workers or by none; consumers key results by
  ``frame_seq`` (track does) so a duplicate is harmless; (2) an overloaded
  worker keeps only the newest of its own pending frames (sensor streams
  are latest-value) and counts the others as dropped -- it never takes
  another worker's frame.

Examples
--------
>>> share = FrameShare("w1")
>>> share.update("waggle/r1/alive/detect/w0", True)
>>> share.members, share.mine(0), share.mine(1)
(('w0', 'w1'), False, True)
>>> share.update("waggle/r1/alive/detect/w0", False)
>>> share.members, share.mine(0)
(('w1',), True)
"""

from __future__ import annotations

import threading

import msgpack

from shared import keys


class FrameShare:
    """Thread-safe membership of the detect workers of one robot, and frame ownership."""

    def __init__(self, me: str) -> None:
        self.me = me
        self._others: set[str] = set()
        self._lock = threading.Lock()
        self._members: tuple[str, ...] = (me,)
        self.changes = 0

    def update(self, alive_key: str, alive: bool) -> None:
        """Apply one liveliness sample (``alive`` False: the token went away)."""
        try:
            _, service, worker = keys.parse_alive(alive_key)
        except ValueError:
            return
        if service != "detect" or worker == self.me:
            return
        with self._lock:
            before = self._members
            if alive:
                self._others.add(worker)
            else:
                self._others.discard(worker)
            self._members = tuple(sorted(self._others | {self.me}))
            if self._members != before:
                self.changes += 1

    @property
    def members(self) -> tuple[str, ...]:
        """Live worker ids, sorted (always includes this worker)."""
        with self._lock:
            return self._members

    def owner(self, frame_seq: int) -> str:
        members = self.members
        return members[frame_seq % len(members)]

    def mine(self, frame_seq: int) -> bool:
        return self.owner(frame_seq) == self.me


def peek_frame_seq(payload: bytes) -> int | None:
    """The ``frame_seq`` of an encoded :class:`~shared.messages.Image`, without copying its pixels.

    Returns None when the payload is not a msgpack map with an integer
    ``frame_seq >= 0`` (the full decode then rejects it properly).

    >>> from shared.messages import Image, encode
    >>> import numpy as np
    >>> peek_frame_seq(encode(Image.from_array(np.zeros((2, 2, 3), np.uint8), "rgb8", frame_seq=7)))
    7
    >>> peek_frame_seq(b"junk") is None
    True
    """
    try:
        unpacker = msgpack.Unpacker(raw=False, strict_map_key=True)
        unpacker.feed(payload)
        for _ in range(unpacker.read_map_header()):
            key = unpacker.unpack()
            if key == "frame_seq":
                value = unpacker.unpack()
                return value if isinstance(value, int) and not isinstance(value, bool) and value >= 0 else None
            unpacker.skip()
    except Exception:  # msgpack raises several unrelated types on junk
        return None
    return None
