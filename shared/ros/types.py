"""The ROS 2 message types waggle speaks, from ``rosbags``' bundled Jazzy type store (rmw_zenoh's first distribution).

``rosbags`` (a maintained pure-Python ROS 2 CDR and rosbag2 library) ships the core interface packages
(``std_msgs``, ``sensor_msgs``, ``geometry_msgs``, ``nav_msgs``, ``tf2_msgs``, ``visualization_msgs``, ...).
Two packages waggle needs are not among them and are registered here from their interface definitions:

* ``vision_msgs`` (4.x, as in Humble, Jazzy and later): ``Detection2DArray`` and what it is made of, the standard
  ROS 2 type for a detector's boxes;
* ``foxglove_msgs``: ``ImageAnnotations``, which Foxglove's image panel draws over the camera image (the
  boxes, labelled).

Serialisation is ``rosbags``' own (:meth:`Typestore.serialize_cdr`): no hand-written CDR.

Examples
--------
>>> store = typestore()
>>> msg = store.types["vision_msgs/msg/ObjectHypothesis"](class_id="messenger_robot", score=0.9)
>>> back = store.deserialize_cdr(store.serialize_cdr(msg, msg.__msgtype__), msg.__msgtype__)
>>> back.class_id, back.score
('messenger_robot', 0.9)
"""

from __future__ import annotations

from functools import cache

# Interface definitions of the two packages rosbags does not bundle (field names and types as their
# packages define them; the comments are ours)
EXTRA_DEFINITIONS: dict[str, str] = {
    "vision_msgs/msg/Point2D": "float64 x\nfloat64 y\n",
    "vision_msgs/msg/Pose2D": "vision_msgs/Point2D position\nfloat64 theta\n",
    "vision_msgs/msg/BoundingBox2D": "vision_msgs/Pose2D center\nfloat64 size_x\nfloat64 size_y\n",
    "vision_msgs/msg/ObjectHypothesis": "string class_id\nfloat64 score\n",
    "vision_msgs/msg/ObjectHypothesisWithPose": ("vision_msgs/ObjectHypothesis hypothesis\n"
                                                 "geometry_msgs/PoseWithCovariance pose\n"),
    "vision_msgs/msg/Detection2D": ("std_msgs/Header header\nvision_msgs/ObjectHypothesisWithPose[] results\n"
                                    "vision_msgs/BoundingBox2D bbox\nstring id\n"),
    "vision_msgs/msg/Detection2DArray": "std_msgs/Header header\nvision_msgs/Detection2D[] detections\n",
    "foxglove_msgs/msg/Point2": "float64 x\nfloat64 y\n",
    "foxglove_msgs/msg/Color": "float64 r\nfloat64 g\nfloat64 b\nfloat64 a\n",
    "foxglove_msgs/msg/CircleAnnotation": ("builtin_interfaces/Time timestamp\nfoxglove_msgs/Point2 position\n"
                                           "float64 diameter\nfloat64 thickness\nfoxglove_msgs/Color fill_color\n"
                                           "foxglove_msgs/Color outline_color\n"),
    "foxglove_msgs/msg/PointsAnnotation": ("uint8 UNKNOWN=0\nuint8 POINTS=1\nuint8 LINE_LOOP=2\nuint8 LINE_STRIP=3\n"
                                           "uint8 LINE_LIST=4\nbuiltin_interfaces/Time timestamp\nuint8 type\n"
                                           "foxglove_msgs/Point2[] points\nfoxglove_msgs/Color outline_color\n"
                                           "foxglove_msgs/Color[] outline_colors\nfoxglove_msgs/Color fill_color\n"
                                           "float64 thickness\n"),
    "foxglove_msgs/msg/TextAnnotation": ("builtin_interfaces/Time timestamp\nfoxglove_msgs/Point2 position\n"
                                         "string text\nfloat64 font_size\nfoxglove_msgs/Color text_color\n"
                                         "foxglove_msgs/Color background_color\n"),
    "foxglove_msgs/msg/ImageAnnotations": ("foxglove_msgs/CircleAnnotation[] circles\n"
                                           "foxglove_msgs/PointsAnnotation[] points\n"
                                           "foxglove_msgs/TextAnnotation[] texts\n"),
}


@cache
def typestore():
    """rosbags' ROS 2 Jazzy type store with :data:`EXTRA_DEFINITIONS` registered (built once)."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    types: dict = {}
    for name, text in EXTRA_DEFINITIONS.items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


def time_msg(stamp_s: float):
    """``builtin_interfaces/Time`` for a stamp [s] (sim time; negative stamps are clamped to 0)."""
    ns = max(0, int(round(stamp_s * 1e9)))
    return typestore().types["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def stamp_of(time) -> float:
    """A ``builtin_interfaces/Time`` as seconds."""
    return float(time.sec) + float(time.nanosec) * 1e-9


def header(stamp_s: float, frame_id: str):
    """``std_msgs/Header`` at ``stamp_s`` [s] in ``frame_id``."""
    return typestore().types["std_msgs/msg/Header"](stamp=time_msg(stamp_s), frame_id=frame_id)
