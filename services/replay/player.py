"""A recording (``waggle record``'s rosbag2 MCAP) back as waggle messages, in the order they were published.

:func:`read_recording` opens the file with ``rosbags``' ``AnyReader`` and turns each ROS 2 message back into
waggle's (:class:`shared.ros.mapping.FromRos`). :func:`select` keeps what a replay publishes: by default a
robot's *inputs* (its cameras, odometry, scan, its localisation frame and its clock), so that fresh services
downstream recompute everything else; never its ``cmd_vel`` unless asked for (a recording must not drive a
robot by surprise). :func:`groups` cuts the stream at each new stamp: one simulator tick's RGB, depth and
odometry go out together, as the simulator sent them.

Examples
--------
>>> from shared.messages import Odometry
>>> items = [(0.1, "waggle/a/base/odom", Odometry(stamp=0.1)), (0.1, "waggle/a/camera/rgb", None),
...          (0.2, "waggle/a/base/cmd_vel", None), (0.2, "waggle/a/plan/state", None)]
>>> [k for _, k, _ in select(items)]
['waggle/a/base/odom', 'waggle/a/camera/rgb']
>>> [len(g) for g in groups(items)]
[2, 2]
>>> rename(items[:1], "b")[0][1], rename(items[:1], "b")[0][2].stamp
('waggle/b/base/odom', 0.1)
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Iterator
from pathlib import Path

from shared import keys
from shared.messages import Message
from shared.ros.mapping import FromRos
from shared.ros.types import typestore

Item = tuple[float, str, Message]  # (stamp [s], waggle key, message)

#: what a replay publishes by default: (service, topic) of a robot's inputs
INPUTS = ("camera/rgb", "camera/depth", "camera/info", "base/odom", "base/scan", "localize/map_to_odom",
          "clock/sim")


class RecordingError(ValueError):
    """A file that is not a readable recording (one line, naming the file)."""


def read_recording(path: str | Path) -> list[Item]:
    """Every waggle message of the recording at ``path``, in log-time order (the order of publishing)."""
    from rosbags.highlevel import AnyReader

    path = Path(path)
    if not path.exists():
        raise RecordingError(f"{path}: no such file")
    store = typestore()
    try:
        with AnyReader([path], default_typestore=store) as reader:
            topics = [c.topic for c in reader.connections]
            robots = sorted({t.split("/")[1] for t in topics if t.count("/") >= 2 and not t.startswith("/truth/")})
            convert = FromRos(has_depth={t.split("/")[1] for t in topics if "/camera/depth/" in t},
                              clock_robot=robots[0] if len(robots) == 1 else None)
            out: list[Item] = []
            for conn, _log_ns, raw in reader.messages():
                ros = reader.deserialize(raw, conn.msgtype)
                for key, msg in convert.convert(conn.topic, conn.msgtype, ros):
                    out.append((msg.stamp, key, msg))
    except RecordingError:
        raise
    except Exception as exc:  # rosbags and mcap raise their own types for a broken or foreign file
        raise RecordingError(f"{path}: not a readable recording ({type(exc).__name__}: {exc})") from None
    return out


def select(items: Iterable[Item], everything: bool = False) -> list[Item]:
    """The items a replay publishes: a robot's inputs (:data:`INPUTS`), or ``everything`` recorded."""
    if everything:
        return list(items)
    out = []
    for item in items:
        parts = item[1].split("/")
        if parts[0] == keys.ROOT and len(parts) >= 4 and "/".join(parts[2:4]) in INPUTS:
            out.append(item)
    return out


def rename(items: Iterable[Item], robot: str) -> list[Item]:
    """The items with their robot renamed to ``robot`` (``waggle replay --robot NEW``)."""
    keys.validate_robot_id(robot)
    out = []
    for stamp, key, msg in items:
        parts = key.split("/")
        if parts[0] == keys.ROOT and len(parts) >= 3:
            key = "/".join([parts[0], robot, *parts[2:]])
            if msg is not None and getattr(msg, "name", None) == parts[1]:
                msg = dataclasses.replace(msg, name=robot)
        out.append((stamp, key, msg))
    return out


def groups(items: Iterable[Item]) -> Iterator[list[Item]]:
    """Consecutive items that share a stamp (one simulator tick's sensor data)."""
    group: list[Item] = []
    for item in items:
        if group and item[0] != group[-1][0]:
            yield group
            group = []
        group.append(item)
    if group:
        yield group
