"""The one mapping between waggle's messages and ROS 2 types, both ways (``waggle record``, ``waggle replay``).

A waggle key ``waggle/<robot>/<service>/<topic>`` becomes ROS topics under ``/<robot>``, named the ROS way:

==========================  ============================================  ==========================================
waggle key                  ROS 2 topic                                   ROS 2 type
==========================  ============================================  ==========================================
``camera/rgb``              ``/<r>/camera/color/image_raw``                ``sensor_msgs/Image`` (rgb8), or
                            (``.../image_raw/compressed``)                ``sensor_msgs/CompressedImage`` (jpeg, png)
``camera/depth``            ``/<r>/camera/depth/image_rect_raw``           ``sensor_msgs/Image`` (16UC1, mm), or
                            (``.../image_rect_raw/compressed``)           ``CompressedImage`` (16-bit png: lossless)
``camera/info``             ``/<r>/camera/color/camera_info``              ``sensor_msgs/CameraInfo``, and the mount
                                                                          as ``/tf_static`` base_link -> camera_link
``base/odom``               ``/<r>/odom``                                  ``nav_msgs/Odometry`` (and ``/tf`` odom ->
                                                                          base_link, for Foxglove's 3D panel)
``base/scan``               ``/<r>/scan``                                  ``sensor_msgs/LaserScan``
``base/cmd_vel``            ``/<r>/cmd_vel``                               ``geometry_msgs/TwistStamped``
``localize/map_to_odom``    ``/tf``                                        ``tf2_msgs/TFMessage`` map -> <r>/odom
``detect/detections``       ``/<r>/detect/detections``                     ``vision_msgs/Detection2DArray``, and
                            ``/<r>/detect/annotations``                    ``foxglove_msgs/ImageAnnotations``
``track/gesture``, ``decode/goal``, ``track/estimate``: also markers on ``/<r>/viz/...`` (``visualization_msgs/
MarkerArray``, map frame) for the top view
``clock/sim``               ``/clock``                                     ``rosgraph_msgs/Clock``
anything else               ``/<r>/<service>/<topic>``                     ``std_msgs/String``: the message as JSON
==========================  ============================================  ==========================================

The JSON strings carry ``_t`` (the waggle type), so every message comes back whole; a standard type carries
what it has a field for: a CmdVel's ``emergency`` flag, an Image's or Detections' ``frame_seq`` (RGB and depth
of one frame share a stamp: :class:`FromRos` numbers frames by stamp again), Detections' image size and
worker, and a Clock's rate do not survive; a LaserScan's values come back as float32.
Ground truth (``sim/...``, the truth domain) maps the same way under ``/truth``.

Examples
--------
>>> from shared.messages import Odometry
>>> [(m.topic, m.msgtype) for m in to_ros("waggle/package/base/odom", Odometry(x=1.0, yaw=0.5, stamp=2.0))]
[('/package/odom', 'nav_msgs/msg/Odometry'), ('/tf', 'tf2_msgs/msg/TFMessage')]
>>> back = FromRos().convert("/package/odom", "nav_msgs/msg/Odometry", to_ros("waggle/package/base/odom",
...                          Odometry(x=1.0, yaw=0.5, stamp=2.0))[0].msg)
>>> back[0][0], round(back[0][1].yaw, 6), back[0][1].stamp
('waggle/package/base/odom', 0.5, 2.0)
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from shared import keys
from shared.messages import (
    Box,
    CameraInfo,
    Clock,
    CmdVel,
    Detections,
    Image,
    LaserScan,
    Message,
    Odometry,
    Pose2D,
    message_types,
)
from shared.ros.types import header, stamp_of, time_msg, typestore

COMPRESSIONS = ("jpeg", "png", "none")
JPEG_QUALITY = 80


@dataclass(frozen=True)
class RosMessage:
    """One ROS 2 message to write: its topic, type name (``pkg/msg/Name``) and the rosbags message object."""

    topic: str
    msgtype: str
    msg: Any


def split_key(key: str) -> tuple[str, str]:
    """(``/<robot>`` or ``/truth``, the rest of the key) for a waggle or sim key.

    >>> split_key("waggle/package/camera/rgb"), split_key("sim/truth/poses")
    (('/package', 'camera/rgb'), ('/truth', 'truth/poses'))
    """
    parts = key.split("/")
    if parts[0] == keys.ROOT and len(parts) >= 3:
        return "/" + parts[1], "/".join(parts[2:])
    if parts[0] == keys.SIM_ROOT and len(parts) >= 2:
        return "/truth", "/".join(parts[1:])
    raise ValueError(f"not a waggle key: {key!r}")


def _t(name: str):
    return typestore().types[name]


def _quaternion(yaw: float, pitch: float = 0.0):
    # yaw about z, then pitch about the new y (a camera tilted down: positive pitch, REP-103)
    cy, sy, cp, sp = math.cos(yaw / 2), math.sin(yaw / 2), math.cos(pitch / 2), math.sin(pitch / 2)
    return _t("geometry_msgs/msg/Quaternion")(x=-sy * sp, y=cy * sp, z=sy * cp, w=cy * cp)


def _yaw(q) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def _pitch(q) -> float:
    return math.asin(max(-1.0, min(1.0, 2.0 * (q.w * q.y - q.z * q.x))))


def _transform(stamp: float, parent: str, child: str, x: float, y: float, z: float, yaw: float, pitch: float = 0.0):
    v3 = _t("geometry_msgs/msg/Vector3")(x=float(x), y=float(y), z=float(z))
    tf = _t("geometry_msgs/msg/Transform")(translation=v3, rotation=_quaternion(yaw, pitch))
    return _t("geometry_msgs/msg/TransformStamped")(header=header(stamp, parent), child_frame_id=child, transform=tf)


def _json_string(msg: Message) -> Any:
    # NaN (an unknown map pose) is written as JSON's common NaN extension, which Python reads back
    body = {"_t": type(msg).__name__, **dataclasses.asdict(msg)}
    return _t("std_msgs/msg/String")(data=json.dumps(body, allow_nan=True))


def _pose(x: float, y: float, yaw: float):
    point = _t("geometry_msgs/msg/Point")(x=float(x), y=float(y), z=0.0)
    return _t("geometry_msgs/msg/Pose")(position=point, orientation=_quaternion(yaw))


def _image(prefix: str, img: Image, compress: str) -> RosMessage:
    depth = img.encoding == "depth_mm"
    topic = f"{prefix}/camera/depth/image_rect_raw" if depth else f"{prefix}/camera/color/image_raw"
    frame = f"{prefix[1:]}/camera_optical_frame"
    array = img.to_array()
    if compress == "none":
        h, w = array.shape[:2]
        return RosMessage(topic, "sensor_msgs/msg/Image", _t("sensor_msgs/msg/Image")(
            header=header(img.stamp, frame), height=h, width=w, encoding="16UC1" if depth else "rgb8",
            is_bigendian=0, step=w * (2 if depth else 3), data=np.frombuffer(array.tobytes(), np.uint8)))
    import cv2

    if depth or compress == "png":  # depth stays lossless whatever is asked: JPEG would move the ranges
        ok, buf = cv2.imencode(".png", array if depth else cv2.cvtColor(array, cv2.COLOR_RGB2BGR))
        fmt = "png"
    else:
        ok, buf = cv2.imencode(".jpg", cv2.cvtColor(array, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
        fmt = "jpeg"
    if not ok:
        raise ValueError(f"{topic}: the image could not be encoded as {fmt}")
    return RosMessage(topic + "/compressed", "sensor_msgs/msg/CompressedImage", _t("sensor_msgs/msg/CompressedImage")(
        header=header(img.stamp, frame), format=fmt, data=np.asarray(buf, np.uint8).ravel()))


def _markers(prefix: str, name: str, stamp: float, kind: int, points, rgba, scale: float) -> RosMessage:
    colour = _t("std_msgs/msg/ColorRGBA")(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])
    m = _t("visualization_msgs/msg/Marker")(
        header=header(stamp, "map"), ns=f"{prefix[1:]}/{name}", id=0, type=kind, action=0, pose=_pose(0, 0, 0),
        scale=_t("geometry_msgs/msg/Vector3")(x=scale, y=scale, z=scale), color=colour,
        lifetime=_t("builtin_interfaces/msg/Duration")(sec=0, nanosec=0), frame_locked=False,
        points=[_t("geometry_msgs/msg/Point")(x=float(x), y=float(y), z=0.05) for x, y in points], colors=[],
        texture_resource="", texture=_t("sensor_msgs/msg/CompressedImage")(
            header=header(0.0, ""), format="", data=np.zeros(0, np.uint8)),
        uv_coordinates=[], text="", mesh_resource="", mesh_file=_t("visualization_msgs/msg/MeshFile")(
            filename="", data=np.zeros(0, np.uint8)), mesh_use_embedded_materials=False)
    return RosMessage(f"{prefix}/viz/{name}", "visualization_msgs/msg/MarkerArray",
                      _t("visualization_msgs/msg/MarkerArray")(markers=[m]))


LINE_STRIP, SPHERE_LIST = 4, 7  # visualization_msgs/Marker types


def _detections(prefix: str, msg: Detections) -> list[RosMessage]:
    frame = f"{prefix[1:]}/camera_optical_frame"
    dets = []
    for b in msg.boxes:
        hyp = _t("vision_msgs/msg/ObjectHypothesisWithPose")(
            hypothesis=_t("vision_msgs/msg/ObjectHypothesis")(class_id=b.label, score=float(b.score)),
            pose=_t("geometry_msgs/msg/PoseWithCovariance")(pose=_pose(0, 0, 0), covariance=np.zeros(36)))
        centre = _t("vision_msgs/msg/Pose2D")(position=_t("vision_msgs/msg/Point2D")(
            x=0.5 * (b.x1 + b.x2), y=0.5 * (b.y1 + b.y2)), theta=0.0)
        dets.append(_t("vision_msgs/msg/Detection2D")(
            header=header(msg.frame_stamp, frame), results=[hyp],
            bbox=_t("vision_msgs/msg/BoundingBox2D")(center=centre, size_x=b.x2 - b.x1, size_y=b.y2 - b.y1),
            id=str(b.track_id) if b.track_id >= 0 else ""))
    # the array is stamped when the detector answered, each detection with its frame's stamp
    out = [RosMessage(f"{prefix}/detect/detections", "vision_msgs/msg/Detection2DArray",
                      _t("vision_msgs/msg/Detection2DArray")(header=header(msg.stamp, frame), detections=dets))]
    # what Foxglove's image panel draws on the camera: each box as a closed outline, labelled
    when = time_msg(msg.frame_stamp)
    green, clear = _t("foxglove_msgs/msg/Color")(r=0.1, g=0.9, b=0.2, a=1.0), _t("foxglove_msgs/msg/Color")(
        r=0.0, g=0.0, b=0.0, a=0.0)
    p2 = _t("foxglove_msgs/msg/Point2")
    outlines = [_t("foxglove_msgs/msg/PointsAnnotation")(
        timestamp=when, type=2, points=[p2(x=b.x1, y=b.y1), p2(x=b.x2, y=b.y1), p2(x=b.x2, y=b.y2), p2(x=b.x1, y=b.y2)],
        outline_color=green, outline_colors=[], fill_color=clear, thickness=2.0) for b in msg.boxes]
    texts = [_t("foxglove_msgs/msg/TextAnnotation")(
        timestamp=when, position=p2(x=b.x1, y=max(0.0, b.y1 - 4.0)), text=f"{b.label} {b.score:.2f}", font_size=14.0,
        text_color=green, background_color=_t("foxglove_msgs/msg/Color")(r=0.0, g=0.0, b=0.0, a=0.6))
        for b in msg.boxes]
    out.append(RosMessage(f"{prefix}/detect/annotations", "foxglove_msgs/msg/ImageAnnotations",
                          _t("foxglove_msgs/msg/ImageAnnotations")(circles=[], points=outlines, texts=texts)))
    return out


def to_ros(key: str, msg: Message, compress: str = "jpeg") -> list[RosMessage]:
    """The ROS 2 messages that stand for ``msg`` published on ``key`` (see the module's table)."""
    if compress not in COMPRESSIONS:
        raise ValueError(f"compress {compress!r}: expected one of {', '.join(COMPRESSIONS)}")
    prefix, rest = split_key(key)
    robot = prefix[1:]
    if isinstance(msg, Image) and rest in ("camera/rgb", "camera/depth"):
        return [_image(prefix, msg, compress)]
    if isinstance(msg, CameraInfo) and rest == "camera/info":
        k = np.array([msg.fx, 0.0, msg.cx, 0.0, msg.fy, msg.cy, 0.0, 0.0, 1.0])
        p = np.array([msg.fx, 0.0, msg.cx, 0.0, 0.0, msg.fy, msg.cy, 0.0, 0.0, 0.0, 1.0, 0.0])
        roi = _t("sensor_msgs/msg/RegionOfInterest")(x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
        info = _t("sensor_msgs/msg/CameraInfo")(
            header=header(msg.stamp, f"{robot}/camera_optical_frame"), height=msg.height, width=msg.width,
            distortion_model="plumb_bob", d=np.zeros(5), k=k, r=np.eye(3).ravel(), p=p, binning_x=0, binning_y=0,
            roi=roi)
        mount = _transform(msg.stamp, f"{robot}/base_link", f"{robot}/camera_link", msg.mount_x_m, 0.0,
                           msg.mount_height_m, 0.0, msg.tilt_down_rad)
        # the mount first: the info read back takes it from there
        return [RosMessage("/tf_static", "tf2_msgs/msg/TFMessage", _t("tf2_msgs/msg/TFMessage")(transforms=[mount])),
                RosMessage(f"{prefix}/camera/color/camera_info", "sensor_msgs/msg/CameraInfo", info)]
    if isinstance(msg, Odometry) and rest == "base/odom":
        cov = np.zeros(36)
        twist = _t("geometry_msgs/msg/Twist")(linear=_t("geometry_msgs/msg/Vector3")(x=msg.linear, y=0.0, z=0.0),
                                              angular=_t("geometry_msgs/msg/Vector3")(x=0.0, y=0.0, z=msg.angular))
        odom = _t("nav_msgs/msg/Odometry")(
            header=header(msg.stamp, f"{robot}/odom"), child_frame_id=f"{robot}/base_link",
            pose=_t("geometry_msgs/msg/PoseWithCovariance")(pose=_pose(msg.x, msg.y, msg.yaw), covariance=cov),
            twist=_t("geometry_msgs/msg/TwistWithCovariance")(twist=twist, covariance=cov))
        tf = _transform(msg.stamp, f"{robot}/odom", f"{robot}/base_link", msg.x, msg.y, 0.0, msg.yaw)
        return [RosMessage(f"{prefix}/odom", "nav_msgs/msg/Odometry", odom),
                RosMessage("/tf", "tf2_msgs/msg/TFMessage", _t("tf2_msgs/msg/TFMessage")(transforms=[tf]))]
    if isinstance(msg, LaserScan) and rest == "base/scan":
        n = len(msg.ranges)
        scan = _t("sensor_msgs/msg/LaserScan")(
            header=header(msg.stamp, f"{robot}/base_link"), angle_min=msg.angle_min_rad,
            angle_max=msg.angle_min_rad + msg.angle_increment_rad * max(0, n - 1),
            angle_increment=msg.angle_increment_rad,
            time_increment=0.0, scan_time=0.0, range_min=msg.range_min_m, range_max=msg.range_max_m,
            ranges=np.asarray(msg.ranges, np.float32), intensities=np.zeros(0, np.float32))
        return [RosMessage(f"{prefix}/scan", "sensor_msgs/msg/LaserScan", scan)]
    if isinstance(msg, CmdVel) and rest == "base/cmd_vel":
        twist = _t("geometry_msgs/msg/Twist")(linear=_t("geometry_msgs/msg/Vector3")(x=msg.linear, y=0.0, z=0.0),
                                              angular=_t("geometry_msgs/msg/Vector3")(x=0.0, y=0.0, z=msg.angular))
        return [RosMessage(f"{prefix}/cmd_vel", "geometry_msgs/msg/TwistStamped", _t("geometry_msgs/msg/TwistStamped")(
            header=header(msg.stamp, f"{robot}/base_link"), twist=twist))]
    if isinstance(msg, Pose2D) and rest == "localize/map_to_odom":
        tf = _transform(msg.stamp, "map", f"{robot}/odom", msg.x, msg.y, 0.0, msg.yaw)
        return [RosMessage("/tf", "tf2_msgs/msg/TFMessage", _t("tf2_msgs/msg/TFMessage")(transforms=[tf]))]
    if isinstance(msg, Detections) and rest == "detect/detections":
        return _detections(prefix, msg)
    if isinstance(msg, Clock) and rest == "clock/sim":
        clock = _t("rosgraph_msgs/msg/Clock")(clock=time_msg(msg.stamp))
        return [RosMessage("/clock", "rosgraph_msgs/msg/Clock", clock)]
    out = [RosMessage(f"{prefix}/{rest}", "std_msgs/msg/String", _json_string(msg))]
    out += _viz(prefix, rest, msg)
    return out


def _viz(prefix: str, rest: str, msg: Message) -> list[RosMessage]:
    """Top-view markers (map frame) for the gesture trace, the decoded goal and the tracked robot."""
    name = type(msg).__name__
    if name == "GestureTrace" and msg.x and all(map(math.isfinite, (msg.observer_x, msg.observer_y,
                                                                   msg.observer_yaw))):
        c, s = math.cos(msg.observer_yaw), math.sin(msg.observer_yaw)
        pts = [(msg.observer_x + c * x - s * y, msg.observer_y + s * x + c * y)
               for x, y in zip(msg.x, msg.y, strict=True)]
        return [_markers(prefix, "gesture", msg.stamp, LINE_STRIP, pts, (1.0, 0.6, 0.0, 1.0), 0.03)]
    if name == "Goal":
        return [_markers(prefix, "goal", msg.stamp, SPHERE_LIST, [(msg.x, msg.y)], (0.9, 0.1, 0.1, 1.0), 0.3)]
    if name == "TrackEstimate" and math.isfinite(msg.map_x) and math.isfinite(msg.map_y):
        return [_markers(prefix, "track", msg.stamp, SPHERE_LIST, [(msg.map_x, msg.map_y)], (0.2, 0.4, 1.0, 1.0), 0.2)]
    if name == "SimPoses" and rest == "truth/poses":
        pts = [(p.x, p.y) for p in msg.poses if "/" not in p.name]
        return [_markers(prefix, "poses", msg.stamp, SPHERE_LIST, pts, (0.5, 0.5, 0.5, 1.0), 0.35)]
    return []


class FromRos:
    """ROS 2 messages back to waggle ones (``waggle replay``): the inverse of :func:`to_ros` for what carries
    a robot's data. It keeps what one message needs from another: the camera mount from ``/tf_static``, and
    a frame counter per stamp (RGB and depth of one camera frame share it, as they share ``frame_seq``).

    ``has_depth``: robots whose recording has a depth image (their CameraInfo says so). ``clock_robot``: the
    robot whose domain ``/clock`` was recorded in (a recording is one robot's; None: ``/clock`` is left out).
    """

    def __init__(self, has_depth: frozenset[str] | set[str] = frozenset(), clock_robot: str | None = None) -> None:
        self.has_depth = set(has_depth)
        self.clock_robot = clock_robot
        self.mounts: dict[str, tuple[float, float, float]] = {}  # robot -> (x [m], height [m], tilt down [rad])
        self._frames: dict[tuple[str, int], int] = {}  # (robot, stamp ns) -> frame_seq

    def _frame_seq(self, robot: str, stamp_s: float) -> int:
        key = (robot, int(round(stamp_s * 1e9)))
        if key not in self._frames:
            self._frames[key] = sum(1 for r, _ in self._frames if r == robot) + 1
        return self._frames[key]

    def convert(self, topic: str, msgtype: str, ros: Any) -> list[tuple[str, Message]]:
        """The waggle (key, message) pairs a recorded ROS message stands for ([] for one that carries none:
        markers, annotations, odometry's TF copy)."""
        parts = topic.strip("/").split("/")
        robot, rest = parts[0], "/".join(parts[1:])
        if msgtype == "tf2_msgs/msg/TFMessage":
            return self._transforms(topic, ros)
        if msgtype == "rosgraph_msgs/msg/Clock":
            if self.clock_robot is None:
                return []
            return [(keys.clock(self.clock_robot), Clock(stamp=stamp_of(ros.clock)))]
        if robot == "truth":
            key_of = lambda sub: f"{keys.SIM_ROOT}/{sub}"  # noqa: E731
        else:
            keys.validate_robot_id(robot)
            key_of = lambda sub: keys.robot_key(robot, *sub.split("/", 1))  # noqa: E731
        if msgtype == "std_msgs/msg/String":
            body = json.loads(ros.data)
            cls = message_types().get(body.pop("_t", None))
            if cls is None:
                return []
            from shared.message_checks import Misfit, message_checker

            try:
                return [(key_of(rest), message_checker(cls)(body))]
            except (Misfit, ValueError, TypeError) as exc:
                raise ValueError(f"{topic}: not a valid {cls.__name__}: {exc}") from None
        stamp = stamp_of(ros.header.stamp) if hasattr(ros, "header") else 0.0
        if msgtype in ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage"):
            return self._image(robot, rest, msgtype, ros, stamp, key_of)
        if msgtype == "sensor_msgs/msg/CameraInfo":
            x, h, tilt = self.mounts.get(robot, (0.0, 0.0, 0.0))
            k = ros.k
            return [(keys.camera_info(robot), CameraInfo(
                width=int(ros.width), height=int(ros.height), fx=float(k[0]), fy=float(k[4]), cx=float(k[2]),
                cy=float(k[5]), mount_height_m=h, tilt_down_rad=tilt, mount_x_m=x, has_depth=robot in self.has_depth,
                stamp=stamp))]
        if msgtype == "nav_msgs/msg/Odometry":
            p, t = ros.pose.pose, ros.twist.twist
            return [(keys.odom(robot), Odometry(x=float(p.position.x), y=float(p.position.y), yaw=_yaw(p.orientation),
                                                linear=float(t.linear.x), angular=float(t.angular.z), stamp=stamp))]
        if msgtype == "sensor_msgs/msg/LaserScan":
            return [(keys.scan(robot), LaserScan(
                angle_min_rad=float(ros.angle_min), angle_increment_rad=float(ros.angle_increment),
                range_min_m=float(ros.range_min), range_max_m=float(ros.range_max),
                ranges=[float(v) for v in ros.ranges], stamp=stamp))]
        if msgtype == "vision_msgs/msg/Detection2DArray":
            frame_stamp = stamp_of(ros.detections[0].header.stamp) if ros.detections else stamp
            boxes = []
            for d in ros.detections:
                hyp = d.results[0].hypothesis if d.results else None
                cx, cy, w, h = d.bbox.center.position.x, d.bbox.center.position.y, d.bbox.size_x, d.bbox.size_y
                boxes.append(Box(label=hyp.class_id if hyp else "", score=float(hyp.score) if hyp else 0.0,
                                 x1=cx - w / 2, y1=cy - h / 2, x2=cx + w / 2, y2=cy + h / 2,
                                 track_id=int(d.id) if d.id.isdigit() else -1, stamp=frame_stamp))
            return [(keys.detections(robot), Detections(frame_seq=self._frame_seq(robot, frame_stamp),
                                                        frame_stamp=frame_stamp, boxes=boxes, stamp=stamp))]
        if msgtype == "geometry_msgs/msg/TwistStamped":
            return [(keys.cmd_vel(robot), CmdVel(linear=float(ros.twist.linear.x), angular=float(ros.twist.angular.z),
                                                 stamp=stamp))]
        return []

    def _image(self, robot, rest, msgtype, ros, stamp, key_of) -> list[tuple[str, Message]]:
        depth = rest.startswith("camera/depth")
        if msgtype == "sensor_msgs/msg/Image":
            array = raw_image(ros, depth)
        else:
            import cv2

            flags = cv2.IMREAD_UNCHANGED if depth else cv2.IMREAD_COLOR
            array = cv2.imdecode(np.asarray(ros.data, np.uint8), flags)
            if array is None:
                raise ValueError(f"{robot}/{rest}: a {ros.format} image that does not decode")
            if not depth:
                array = cv2.cvtColor(array, cv2.COLOR_BGR2RGB)
        key = keys.depth(robot) if depth else keys.rgb(robot)
        return [(key, Image.from_array(array, "depth_mm" if depth else "rgb8",
                                       frame_seq=self._frame_seq(robot, stamp), stamp=stamp))]

    def _transforms(self, topic: str, ros) -> list[tuple[str, Message]]:
        out = []
        for tf in ros.transforms:
            parent, child = tf.header.frame_id, tf.child_frame_id
            t, q = tf.transform.translation, tf.transform.rotation
            if topic == "/tf_static" and child.endswith("/camera_link"):
                self.mounts[child.split("/")[0]] = (float(t.x), float(t.z), _pitch(q))
            elif topic == "/tf" and parent == "map" and child.endswith("/odom"):
                robot = child.split("/")[0]
                out.append((keys.map_to_odom(robot), Pose2D(x=float(t.x), y=float(t.y), yaw=_yaw(q), name=robot,
                                                            stamp=stamp_of(tf.header.stamp))))
        return out


#: raw sensor_msgs/Image encodings read back: colour as rgb8, depth as millimetres (a ROS driver's float
#: metres, 32FC1, too; NaN and 0 are "no reading")
COLOUR_ENCODINGS = ("rgb8", "bgr8")
DEPTH_ENCODINGS = ("16UC1", "mono16", "32FC1")


def raw_image(ros, depth: bool) -> np.ndarray:
    """A raw ``sensor_msgs/Image`` as waggle's array: (H, W, 3) uint8 RGB, or (H, W) uint16 millimetres.

    >>> from shared.ros.types import header, typestore
    >>> Img = typestore().types["sensor_msgs/msg/Image"]
    >>> m = Img(header=header(0, ""), height=1, width=2, encoding="32FC1", is_bigendian=0, step=8,
    ...         data=np.frombuffer(np.array([1.2345, np.nan], np.float32).tobytes(), np.uint8))
    >>> raw_image(m, depth=True).tolist()
    [[1234, 0]]
    """
    h, w, enc = int(ros.height), int(ros.width), str(ros.encoding)
    buf = np.asarray(ros.data, np.uint8).tobytes()
    big = bool(ros.is_bigendian)
    if depth:
        if enc not in DEPTH_ENCODINGS:
            raise ValueError(f"depth image encoding {enc!r}: expected one of {', '.join(DEPTH_ENCODINGS)}")
        if enc == "32FC1":
            metres = np.frombuffer(buf, ">f4" if big else "<f4", count=h * w).reshape(h, w)
            mm = np.nan_to_num(metres * 1000.0, nan=0.0, posinf=0.0, neginf=0.0)
            return np.clip(np.rint(mm), 0, 65535).astype(np.uint16)
        return np.frombuffer(buf, ">u2" if big else "<u2", count=h * w).reshape(h, w).astype(np.uint16)
    if enc not in COLOUR_ENCODINGS:
        raise ValueError(f"colour image encoding {enc!r}: expected one of {', '.join(COLOUR_ENCODINGS)}")
    step = int(ros.step) or w * 3
    rows = np.frombuffer(buf, np.uint8, count=h * step).reshape(h, step)[:, :w * 3].reshape(h, w, 3)
    return np.ascontiguousarray(rows[..., ::-1] if enc == "bgr8" else rows)

