"""What a ROS 2 node looks like on zenoh under rmw_zenoh (ROS 2 Jazzy and later), as data: keys, tokens, attachments.

rmw_zenoh, the ROS 2 middleware over zenoh, maps each ROS topic to plain zenoh key expressions, so that any
zenoh session that speaks the same shapes is a ROS 2 node (see rmw_zenoh's design notes):

* **data**: ``<domain>/<topic without its leading slash>/<pkg>::msg::dds_::<Name>_/<type hash>``, the payload
  CDR (little-endian, 4-byte encapsulation header: what ``rosbags``' ``serialize_cdr`` writes); the type hash is
  ROS 2's ``RIHS01_<sha256>`` of the type description (``rosbags``' ``hash_rihs01``);
* **attachment** on every sample: the publisher's sequence number (u64), its wall-clock timestamp [ns] (u64), and
  its 16-byte GID (length-prefixed), little-endian;
* **liveliness tokens** (``ros2 topic list`` and ``ros2 node list`` are built from them): a node's
  ``@ros2_lv/<domain>/<zid>/<node id>/<node id>/NN/%/<namespace>/<node>``, and each publisher's (``MP``) and
  subscriber's (``MS``) ``@ros2_lv/<domain>/<zid>/<node id>/<entity id>/MP/%/<namespace>/<node>/<topic>/<type>/
  <hash>/<qos>``, names with ``/`` written as ``%``.

Examples
--------
>>> data_key(0, "/cmd_vel", "geometry_msgs/msg/Twist")
'0/cmd_vel/geometry_msgs::msg::dds_::Twist_/RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a'
>>> node_token(0, "zid1", 3, "/", "waggle_package")
'@ros2_lv/0/zid1/3/3/NN/%/%/waggle_package'
>>> seq, stamp_ns, gid = parse_attachment(attachment(7, 1_500_000_000, bytes(range(16))))
>>> seq, stamp_ns, gid[:3]
(7, 1500000000, b'\\x00\\x01\\x02')
"""

from __future__ import annotations

import struct

from shared.ros.types import typestore

#: rmw_zenoh's default QoS in a token: reliable, volatile, keep last 10 (its ``::,10:,:,:,,`` form)
DEFAULT_QOS = "::,10:,:,:,,"
_ATTACHMENT = struct.Struct("<QQB")  # sequence number, timestamp [ns], GID length (16 < 128: one LEB128 byte)
GID_BYTES = 16


def dds_type(msgtype: str) -> str:
    """``pkg/msg/Name`` -> ``pkg::msg::dds_::Name_`` (the DDS-style name rmw_zenoh keys carry)."""
    pkg, kind, name = msgtype.split("/")
    return f"{pkg}::{kind}::dds_::{name}_"


def type_hash(msgtype: str) -> str:
    """ROS 2's ``RIHS01_`` hash of the type's description (rosbags computes it from its type store)."""
    return typestore().hash_rihs01(msgtype)


def data_key(domain: int, topic: str, msgtype: str) -> str:
    """The zenoh key a ROS 2 topic's samples travel on."""
    return f"{int(domain)}/{topic.lstrip('/')}/{dds_type(msgtype)}/{type_hash(msgtype)}"


def mangle(name: str) -> str:
    """A ROS name inside a token: ``/`` written as ``%`` (the root namespace ``/`` is ``%``)."""
    return name.replace("/", "%")


def node_token(domain: int, zid: str, node_id: int, namespace: str, node: str) -> str:
    return f"@ros2_lv/{int(domain)}/{zid}/{node_id}/{node_id}/NN/%/{mangle(namespace)}/{node}"


def endpoint_token(kind: str, domain: int, zid: str, node_id: int, entity_id: int, namespace: str, node: str,
                   topic: str, msgtype: str, qos: str = DEFAULT_QOS) -> str:
    """A publisher's (``kind`` MP) or subscriber's (MS) liveliness token."""
    if kind not in ("MP", "MS"):
        raise ValueError(f"endpoint kind {kind!r}: expected MP or MS")
    return (f"@ros2_lv/{int(domain)}/{zid}/{node_id}/{entity_id}/{kind}/%/{mangle(namespace)}/{node}/"
            f"{mangle(topic)}/{dds_type(msgtype)}/{type_hash(msgtype)}/{qos}")


def attachment(seq: int, stamp_ns: int, gid: bytes) -> bytes:
    """The attachment every rmw_zenoh sample carries."""
    if len(gid) != GID_BYTES:
        raise ValueError(f"a GID is {GID_BYTES} bytes, got {len(gid)}")
    return _ATTACHMENT.pack(int(seq), int(stamp_ns), GID_BYTES) + bytes(gid)


def parse_attachment(raw: bytes) -> tuple[int, int, bytes]:
    """(sequence number, timestamp [ns], GID) of an attachment; ValueError when it is not one."""
    raw = bytes(raw)
    if len(raw) < _ATTACHMENT.size:
        raise ValueError(f"attachment of {len(raw)} bytes: too short")
    seq, stamp_ns, n = _ATTACHMENT.unpack_from(raw)
    gid = raw[_ATTACHMENT.size:_ATTACHMENT.size + n]
    if len(gid) != n:
        raise ValueError("attachment's GID is cut short")
    return seq, stamp_ns, gid
