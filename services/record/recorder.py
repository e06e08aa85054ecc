"""Waggle messages into a rosbag2 MCAP file, as ROS 2 types (:mod:`shared.ros.mapping`), with ``rosbags``' writer.

:class:`BagRecorder` is the pure core of ``waggle record``: it takes (key, message) pairs, turns each into its
ROS 2 messages and writes them with their stamps (sim time) as the log time. It writes a rosbag2 bag
(``rosbags.rosbag2.Writer``, storage MCAP, version 8) and, for a ``.mcap`` path, keeps only the bag's one MCAP
file there: the file Foxglove, ``mcap`` and ``rosbags`` open.

Log times only ever go forward (a nanosecond past the last where a stamp is older or equal): a reader then
gives back the messages in the order they were published, which a replay into services needs (the RGB, depth
and odometry of one simulator tick share a stamp).

``image_hz`` thins the colour images and ``depth_hz`` the depth images (each other message is kept; 0 keeps
every frame): a simulated depth image is noise to a compressor (about 330 KB a frame as 16-bit PNG), so a
recording for looking at keeps few. The file's chunks are zstd-compressed (rosbags' storage compression,
which Foxglove and ``mcap`` read): odometry's zero covariances and the JSON strings shrink to a fraction.

Examples
--------
>>> import tempfile
>>> from pathlib import Path
>>> from shared.messages import Odometry
>>> with tempfile.TemporaryDirectory() as tmp:
...     rec = BagRecorder(Path(tmp) / "run.mcap")
...     _ = rec.add("waggle/package/base/odom", Odometry(x=1.0, stamp=0.5))
...     _ = rec.close()
...     (Path(tmp) / "run.mcap").is_file(), rec.messages, sorted(rec.topics)
(True, 2, ['/package/odom', '/tf'])
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

from shared.messages import Image, Message
from shared.ros.mapping import COMPRESSIONS, to_ros
from shared.ros.types import typestore


class BagRecorder:
    """Write waggle messages to ``path`` (``*.mcap``: one MCAP file; otherwise a rosbag2 bag directory)."""

    def __init__(self, path: str | Path, compress: str = "jpeg", image_hz: float = 0.0,
                 depth_hz: float | None = None) -> None:
        from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

        if compress not in COMPRESSIONS:
            raise ValueError(f"--compress {compress!r}: expected one of {', '.join(COMPRESSIONS)}")
        depth_hz = image_hz if depth_hz is None else depth_hz
        for flag, hz in (("--image-hz", image_hz), ("--depth-hz", depth_hz)):
            if not hz >= 0.0:
                raise ValueError(f"{flag} {hz}: expected >= 0 (0: every frame)")
        self.path = Path(path)
        if self.path.exists():
            raise ValueError(f"{self.path}: exists already (a recording is never overwritten)")
        if not self.path.parent.is_dir():
            raise ValueError(f"{self.path.parent}: no such folder")
        self.compress = compress
        self.periods_s = {"rgb8": 1.0 / image_hz if image_hz > 0 else 0.0,
                          "depth_mm": 1.0 / depth_hz if depth_hz > 0 else 0.0}
        self.single_file = self.path.suffix == ".mcap"
        self._tmp = Path(tempfile.mkdtemp(prefix=".record-", dir=self.path.parent)) if self.single_file else None
        self._bag = (self._tmp / self.path.stem) if self._tmp is not None else self.path
        self._writer = Writer(self._bag, version=8, storage_plugin=StoragePlugin.MCAP)
        self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self._writer.open()
        self._connections: dict[tuple[str, str], object] = {}
        self._last_image: dict[str, float] = {}  # key -> stamp of the last image kept [s]
        self._log_ns = -1
        self.messages = 0  # ROS messages written
        self.bytes = 0  # their serialised size
        self.first_stamp: float | None = None
        self.last_stamp: float | None = None
        self.topics: dict[str, int] = {}
        self.closed = False

    def add(self, key: str, msg: Message) -> int:
        """Record ``msg`` published on ``key``; the ROS messages written (0: a thinned camera frame)."""
        period = self.periods_s.get(msg.encoding, 0.0) if isinstance(msg, Image) else 0.0
        if period > 0:
            last = self._last_image.get(key)
            if last is not None and msg.stamp - last < period - 1e-6 and msg.stamp >= last:
                return 0
            self._last_image[key] = msg.stamp
        store = typestore()
        written = 0
        for ros in to_ros(key, msg, self.compress):
            conn = self._connections.get((ros.topic, ros.msgtype))
            if conn is None:
                conn = self._writer.add_connection(ros.topic, ros.msgtype, typestore=store)
                self._connections[(ros.topic, ros.msgtype)] = conn
            data = store.serialize_cdr(ros.msg, ros.msgtype)
            self._log_ns = max(int(round(max(0.0, msg.stamp) * 1e9)), self._log_ns + 1)
            self._writer.write(conn, self._log_ns, data)
            self.bytes += len(data)
            self.topics[ros.topic] = self.topics.get(ros.topic, 0) + 1
            written += 1
        self.messages += written
        self.first_stamp = msg.stamp if self.first_stamp is None else min(self.first_stamp, msg.stamp)
        self.last_stamp = msg.stamp if self.last_stamp is None else max(self.last_stamp, msg.stamp)
        return written

    @property
    def span_s(self) -> float:
        """Seconds of the robot's time the recording spans."""
        return 0.0 if self.first_stamp is None else self.last_stamp - self.first_stamp

    def close(self) -> Path:
        """Finish the file; its path."""
        if self.closed:
            return self.path
        self.closed = True
        self._writer.close()
        if self._tmp is not None:
            shutil.move(str(next(self._bag.glob("*.mcap"))), str(self.path))
            shutil.rmtree(self._tmp, ignore_errors=True)
        return self.path

    def summary(self) -> str:
        """One line: messages, size and size per minute of robot time."""
        mb = (self.path.stat().st_size if self.closed and self.path.is_file() else self.bytes) / 1e6
        per_min = mb / (self.span_s / 60.0) if self.span_s > 0 else float("nan")
        return (f"{self.messages} messages on {len(self.topics)} topics, {mb:.1f} MB over {self.span_s:.0f} s of "
                f"robot time ({per_min:.1f} MB per minute) -> {self.path}")
