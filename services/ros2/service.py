"""``waggle ros2 --robot R [--router tcp/127.0.0.1:7447] [--ros-domain 0] [--topics FILE]``: a ROS 2 robot as R.

A bridge between one robot's waggle domain and a ROS 2 robot running rmw_zenoh (ROS 2 Jazzy or later, a
TurtleBot 4 for instance): it joins the robot's zenoh router as a ROS 2 node (``waggle_<robot>``) and

* **in** (ROS 2 -> waggle): ``/camera/color/image_raw`` (``sensor_msgs/Image``, rgb8 or bgr8),
  ``/camera/depth/image_rect_raw`` (16UC1 millimetres or 32FC1 metres, aligned to colour),
  ``/camera/color/camera_info`` and ``/odom`` (``nav_msgs/Odometry``) become ``camera/rgb``,
  ``camera/depth``, ``camera/info`` and ``base/odom``;
* **out** (waggle -> ROS 2): ``base/cmd_vel`` becomes ``/cmd_vel`` (``geometry_msgs/Twist``, or
  ``TwistStamped`` for robots that take it: TurtleBot 4 on Jazzy, ``twist: stamped``).

Topic names and the Twist type come from ``--topics FILE`` (YAML: ``camera:``, ``depth:``, ``camera_info:``,
``odom:``, ``cmd_vel:``, ``twist: plain|stamped``): TurtleBot 2, 3 and 4 differ. The camera's mounting is the
robot's (``--mount-height``, ``--tilt-down``, ``--mount-x``), as for ``waggle camera realsense``. Keys,
attachments and liveliness tokens follow rmw_zenoh (:mod:`shared.ros.rmw_zenoh`), so ``ros2 topic list`` on
the robot shows the bridge's subscriptions and its ``/cmd_vel`` publisher. ROS stamps are the robot's clock;
they pass through unchanged. A sample that does not deserialise or convert is rejected and counted.
"""

from __future__ import annotations

import argparse
import collections
import os
import sys
import threading
import time
import uuid
from dataclasses import dataclass
from pathlib import Path

from services.camera.frames import add_mount_arguments, mount_from_args
from shared import keys
from shared.messages import CmdVel
from shared.ros import rmw_zenoh
from shared.ros.mapping import FromRos, to_ros
from shared.ros.types import typestore
from shared.service import Service, Transport, run_service, service_parser

NAME = "ros2"
NODE_ID = 0  # this session's one node
INBOX = 4  # samples kept per input topic (sensor streams: the newest matter)
CDR_ENCODING = "application/cdr"


@dataclass(frozen=True)
class Topics:
    """The ROS 2 topic names of the robot and the Twist type its base takes."""

    camera: str = "/camera/color/image_raw"
    depth: str = "/camera/depth/image_rect_raw"
    camera_info: str = "/camera/color/camera_info"
    odom: str = "/odom"
    cmd_vel: str = "/cmd_vel"
    twist: str = "plain"  # plain: geometry_msgs/Twist; stamped: geometry_msgs/TwistStamped

    @classmethod
    def load(cls, path: str | Path) -> Topics:
        """From a YAML file (missing fields keep their defaults); ValueError naming the file and field."""
        import yaml

        try:
            data = yaml.safe_load(Path(path).read_text()) or {}
        except (OSError, yaml.YAMLError) as exc:
            raise ValueError(f"{path}: {exc}") from None
        if not isinstance(data, dict):
            raise ValueError(f"{path}: expected a mapping of topic names")
        known = set(cls.__dataclass_fields__)
        for name, value in data.items():
            if name not in known:
                raise ValueError(f"{path}: field {name!r}: unknown (known: {', '.join(sorted(known))})")
            if not isinstance(value, str) or not value:
                raise ValueError(f"{path}: field {name!r}: expected a name, got {value!r}")
            if name != "twist" and not value.startswith("/"):
                raise ValueError(f"{path}: field {name!r}: {value!r} is not an absolute ROS name")
        if data.get("twist", "plain") not in ("plain", "stamped"):
            raise ValueError(f"{path}: field 'twist': expected plain or stamped")
        return cls(**data)

    def inputs(self) -> dict[str, tuple[str, str]]:
        """ROS topic -> (its type, the topic name :class:`FromRos` reads it as under ``/<robot>``)."""
        return {self.camera: ("sensor_msgs/msg/Image", "camera/color/image_raw"),
                self.depth: ("sensor_msgs/msg/Image", "camera/depth/image_rect_raw"),
                self.camera_info: ("sensor_msgs/msg/CameraInfo", "camera/color/camera_info"),
                self.odom: ("nav_msgs/msg/Odometry", "odom")}

    @property
    def twist_type(self) -> str:
        return "geometry_msgs/msg/TwistStamped" if self.twist == "stamped" else "geometry_msgs/msg/Twist"


class Ros2Bridge(Service):
    """The robot's waggle domain on ``transport``; the ROS 2 side on ``ros_session`` (a zenoh session)."""

    def __init__(self, transport: Transport, robot: str, ros_session, topics: Topics, domain: int,
                 mount: tuple[float, float, float], worker: str | None = None) -> None:
        super().__init__(transport, robot, NAME, worker)
        self.ros, self.topics, self.domain = ros_session, topics, int(domain)
        self.node = f"waggle_{robot.replace('-', '_')}"
        self.convert = FromRos(has_depth={robot})
        self.convert.mounts[robot] = mount
        self._ros_pending: dict[str, collections.deque] = {}
        self._lock = threading.Lock()
        self._gid = uuid.uuid4().bytes
        self._ros_seq = 0
        zid = str(ros_session.info.zid())
        self._tokens = [ros_session.liveliness().declare_token(rmw_zenoh.node_token(self.domain, zid, NODE_ID, "/",
                                                                                     self.node))]
        self._subs = []
        entity = 1
        for topic, (msgtype, _) in topics.inputs().items():
            self._ros_pending[topic] = collections.deque(maxlen=INBOX)
            self._subs.append(ros_session.declare_subscriber(rmw_zenoh.data_key(self.domain, topic, msgtype),
                                                             self._on_ros(topic)))
            self._tokens.append(ros_session.liveliness().declare_token(rmw_zenoh.endpoint_token(
                "MS", self.domain, zid, NODE_ID, entity, "/", self.node, topic, msgtype)))
            entity += 1
        self._cmd_key = rmw_zenoh.data_key(self.domain, topics.cmd_vel, topics.twist_type)
        self._tokens.append(ros_session.liveliness().declare_token(rmw_zenoh.endpoint_token(
            "MP", self.domain, zid, NODE_ID, entity, "/", self.node, topics.cmd_vel, topics.twist_type)))
        self.cmd_in = self.queue(keys.cmd_vel(robot), CmdVel, maxlen=16)
        self.ros_in = 0
        self.ros_out = 0

    def _on_ros(self, topic: str):
        def on_sample(sample) -> None:  # a zenoh thread: queue only
            with self._lock:
                self._ros_pending[topic].append(bytes(sample.payload.to_bytes()))
            self._wake.set()
        return on_sample

    def step(self) -> None:
        store = typestore()
        with self._lock:
            batches = {topic: list(q) for topic, q in self._ros_pending.items()}
            for q in self._ros_pending.values():
                q.clear()
        inputs = self.topics.inputs()
        for topic, payloads in batches.items():
            msgtype, canonical = inputs[topic]
            for raw in payloads:
                try:
                    ros = store.deserialize_cdr(raw, msgtype)
                    converted = self.convert.convert(f"/{self.robot}/{canonical}", msgtype, ros)
                except Exception as exc:  # noqa: BLE001 - CDR and conversion raise many types on bad input
                    self.reject(f"bad {msgtype}", f"{topic}: {type(exc).__name__}: {exc}")
                    continue
                for key, msg in converted:
                    self.publish(key, msg)
                    self.ros_in += 1
        for cmd in self.cmd_in.drain():
            self._send_cmd(cmd, store)

    def _send_cmd(self, cmd: CmdVel, store) -> None:
        (stamped,) = to_ros(keys.cmd_vel(self.robot), cmd)
        msg = stamped.msg if self.topics.twist == "stamped" else stamped.msg.twist
        payload = bytes(store.serialize_cdr(msg, self.topics.twist_type))
        att = rmw_zenoh.attachment(self._ros_seq, time.time_ns(), self._gid)
        self.ros.put(self._cmd_key, payload, encoding=CDR_ENCODING, attachment=att)
        self._ros_seq += 1
        self.ros_out += 1
        self.processed += 1

    def close(self) -> None:
        for handle in self._subs + self._tokens:
            try:
                handle.undeclare()
            except Exception:  # noqa: BLE001 - closing anyway
                pass
        try:
            self.ros.close()
        finally:
            super().close()

    def run(self, idle_timeout_s: float = 0.05) -> None:
        try:
            super().run(idle_timeout_s)
        finally:
            self.close()


def build_parser() -> argparse.ArgumentParser:
    p = service_parser(NAME, "a ROS 2 robot (rmw_zenoh) as this robot's camera, odometry and base")
    env = os.environ.get
    p.add_argument("--router", default=env("WAGGLE_ROS2_ROUTER", "tcp/127.0.0.1:7447"),
                   help="the ROS 2 robot's zenoh router (env WAGGLE_ROS2_ROUTER; default tcp/127.0.0.1:7447)")
    p.add_argument("--ros-domain", type=int, default=int(env("ROS_DOMAIN_ID", "0")),
                   help="ROS_DOMAIN_ID of the robot (default env ROS_DOMAIN_ID or 0)")
    p.add_argument("--topics", default=env("WAGGLE_ROS2_TOPICS"), metavar="FILE",
                   help="YAML of the robot's topic names and twist type (default: a RealSense on a TurtleBot)")
    add_mount_arguments(p)
    return p


def open_ros_session(router: str):
    """A zenoh session to the ROS 2 robot's router (peer that connects to it, as rmw_zenoh's nodes do)."""
    import zenoh

    from shared.zenoh_config import ZenohSettings

    if not router.startswith(("tcp/", "udp/", "tls/", "quic/", "unixsock-stream/")):
        raise ValueError(f"--router {router!r}: expected a zenoh endpoint such as tcp/127.0.0.1:7447")
    settings = ZenohSettings(mode="peer", connect=[router], listen=["tcp/127.0.0.1:0"], multicast=False)
    return zenoh.open(settings.to_config())


def build(transport: Transport, args: argparse.Namespace) -> Ros2Bridge:
    topics = Topics.load(args.topics) if args.topics else Topics()
    if not 0 <= args.ros_domain <= 232:
        raise ValueError(f"--ros-domain {args.ros_domain}: expected 0-232")
    mount = mount_from_args(args)
    ros = open_ros_session(args.router)
    return Ros2Bridge(transport, args.robot, ros, topics, args.ros_domain,
                      (mount.x_m, mount.height_m, mount.tilt_down_rad), worker=args.worker)


def main(argv: list[str] | None = None) -> int:
    return run_service(argv, build_parser(), build)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
