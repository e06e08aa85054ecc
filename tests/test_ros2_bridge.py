"""waggle ros2: a ROS 2 robot over rmw_zenoh as a waggle robot, tested against an implementation we did not write.

``zenoh-ros2-sdk`` (a pure-Python rmw_zenoh client, in the dev extra) plays the robot through a zenoh router on
loopback: it publishes a camera image and odometry the ROS way and subscribes to ``/cmd_vel``; the bridge runs
as its own process between that router and the robot's waggle domain. The SDK fetches message definitions with
git on first use, which cannot work offline: it is handed them as ``.msg`` files written from rosbags' type
store (its local-folder registry).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from shared import keys
from shared.messages import CmdVel, Image, Odometry, decode, encode
from shared.ros import rmw_zenoh
from shared.ros.types import typestore
from tests.conftest import pick_free_port
from tests.test_integration_zenoh import wait_for as _wait

REPO = Path(__file__).resolve().parent.parent
TYPES = ("std_msgs/msg/Header", "builtin_interfaces/msg/Time", "sensor_msgs/msg/Image", "nav_msgs/msg/Odometry",
         "geometry_msgs/msg/PoseWithCovariance", "geometry_msgs/msg/Pose", "geometry_msgs/msg/Point",
         "geometry_msgs/msg/Quaternion", "geometry_msgs/msg/TwistWithCovariance", "geometry_msgs/msg/Twist",
         "geometry_msgs/msg/Vector3")


def _write_definitions(root: Path) -> None:
    store = typestore()
    for t in TYPES:
        text, _ = store.gendefhash(t, {}, 2)  # the type alone, nested types by name: the .msg file
        pkg, _, name = t.split("/")
        (root / pkg / "msg").mkdir(parents=True, exist_ok=True)
        (root / pkg / "msg" / f"{name}.msg").write_text(text)


def _open(mode: str, listen: str | None = None, connect: str | None = None):
    import zenoh

    c = zenoh.Config()
    c.insert_json5("mode", f'"{mode}"')
    if listen:
        c.insert_json5("listen/endpoints", f'["{listen}"]')
    if connect:
        c.insert_json5("connect/endpoints", f'["{connect}"]')
    c.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(c)


def test_rmw_zenoh_shapes_match_what_ros_2_expects():
    # the hash of geometry_msgs/Twist that ROS 2 Jazzy nodes announce (rosbags computes it from the description)
    assert rmw_zenoh.type_hash("geometry_msgs/msg/Twist").startswith("RIHS01_9c45bf16fe0983d8")
    assert rmw_zenoh.endpoint_token("MP", 0, "abc", 0, 5, "/", "waggle_package", "/cmd_vel",
                                    "geometry_msgs/msg/Twist").startswith(
        "@ros2_lv/0/abc/0/5/MP/%/%/waggle_package/%cmd_vel/geometry_msgs::msg::dds_::Twist_/RIHS01_")
    with pytest.raises(ValueError, match="too short"):
        rmw_zenoh.parse_attachment(b"\x01\x02")


def test_a_ros_2_robot_drives_through_the_bridge(tmp_path):
    from zenoh_ros2_sdk import ROS2Publisher, ROS2Subscriber, ZenohSession, get_registry

    _write_definitions(tmp_path / "msgs")
    router_port, waggle_port = pick_free_port(), pick_free_port()
    router = _open("router", listen=f"tcp/127.0.0.1:{router_port}")
    domain = _open("peer", listen=f"tcp/127.0.0.1:{waggle_port}")  # the robot's waggle domain
    got: dict[str, list] = {"rgb": [], "odom": []}
    lock = threading.Lock()

    def on_waggle(sample):
        key = str(sample.key_expr)
        with lock:
            if key == keys.rgb("package"):
                got["rgb"].append(decode(sample.payload.to_bytes(), Image))
            elif key == keys.odom("package"):
                got["odom"].append(decode(sample.payload.to_bytes(), Odometry))

    domain_sub = domain.declare_subscriber("waggle/package/**", on_waggle)
    env = dict(os.environ, WAGGLE_LOG_LEVEL="INFO")
    bridge = subprocess.Popen([sys.executable, "-m", "shared.cli", "ros2", "--robot", "package", "--router",
                               f"tcp/127.0.0.1:{router_port}", "--connect", f"tcp/127.0.0.1:{waggle_port}",
                               "--no-multicast"], cwd=REPO, env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True)
    publishers = []
    try:
        # the bridge is a ROS 2 node to whoever lists the robot's graph: its node and its five endpoints
        def tokens():
            return [str(r.ok.key_expr) for r in router.liveliness().get("@ros2_lv/0/**", timeout=1.0) if r.ok]

        seen = _wait(lambda: (t := tokens()) and len([k for k in t if "/waggle_package" in k]) >= 6 and t, 30.0,
                     "the bridge's liveliness tokens")
        mine = [k for k in seen if "/waggle_package" in k]
        assert sum("/NN/" in k for k in mine) == 1 and sum("/MS/" in k for k in mine) == 4
        assert any("/MP/" in k and "%cmd_vel/geometry_msgs::msg::dds_::Twist_/RIHS01_" in k for k in mine)

        get_registry(str(tmp_path / "msgs"))  # definitions from files: no git, no network
        img_pub = ROS2Publisher("/camera/color/image_raw", "sensor_msgs/msg/Image", node_name="robot_camera",
                                router_port=router_port)
        odom_pub = ROS2Publisher("/odom", "nav_msgs/msg/Odometry", node_name="robot_base", router_port=router_port)
        publishers += [img_pub, odom_pub]
        twists: list = []
        cmd_sub = ROS2Subscriber("/cmd_vel", "geometry_msgs/msg/Twist", twists.append, node_name="robot_base_in",
                                 router_port=router_port)
        publishers.append(cmd_sub)
        types = ZenohSession.get_instance().store.types
        header = types["std_msgs/msg/Header"](stamp=types["builtin_interfaces/msg/Time"](sec=100, nanosec=5_000_000),
                                              frame_id="camera_color_optical_frame")
        bgr = np.zeros((2, 3, 3), np.uint8)
        bgr[..., 0] = 255  # blue, in the camera driver's bgr8
        v3, pt = types["geometry_msgs/msg/Vector3"], types["geometry_msgs/msg/Point"]
        pose = types["geometry_msgs/msg/Pose"](position=pt(x=1.5, y=-2.0, z=0.0), orientation=types[
            "geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=np.sin(0.25), w=np.cos(0.25)))
        twist = types["geometry_msgs/msg/Twist"](linear=v3(x=0.2, y=0.0, z=0.0), angular=v3(x=0.0, y=0.0, z=0.1))

        def publish_both():
            img_pub.publish(header=header, height=2, width=3, encoding="bgr8", is_bigendian=0, step=9,
                            data=bgr.ravel())
            odom_pub.publish(header=header, child_frame_id="base_link",
                             pose=types["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
                             twist=types["geometry_msgs/msg/TwistWithCovariance"](twist=twist,
                                                                                  covariance=np.zeros(36)))
            return got["rgb"] and got["odom"]

        _wait(publish_both, 30.0, "the robot's image and odometry on the waggle side")
        rgb, odom = got["rgb"][0], got["odom"][0]
        assert rgb.to_array()[0, 0].tolist() == [0, 0, 255] and rgb.stamp == pytest.approx(100.005)
        assert (odom.x, odom.y, odom.yaw, odom.linear, odom.angular) == pytest.approx((1.5, -2.0, 0.5, 0.2, 0.1))

        def command():
            domain.put(keys.cmd_vel("package"), encode(CmdVel(linear=0.3, angular=-0.25, stamp=101.0)))
            return twists

        _wait(command, 30.0, "the waggle command on the robot's /cmd_vel")
        assert (twists[0].linear.x, twists[0].angular.z) == pytest.approx((0.3, -0.25))
    finally:
        for endpoint in publishers:
            endpoint.close()
        ZenohSession.get_instance().close()
        bridge.send_signal(signal.SIGTERM)
        try:
            out, _ = bridge.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            bridge.kill()
            out, _ = bridge.communicate()
        domain_sub.undeclare()
        domain.close()
        router.close()
    assert bridge.returncode == 0, out[-3000:]
    assert "Traceback" not in out, out[-3000:]


def test_a_topics_file_with_a_mistake_names_the_field(tmp_path):
    bad = tmp_path / "topics.yaml"
    bad.write_text("camera: camera/color/image_raw\n")
    proc = subprocess.run([sys.executable, "-m", "shared.cli", "ros2", "--robot", "package", "--topics", str(bad),
                           "--router", "tcp/127.0.0.1:1", "--connect", "tcp/127.0.0.1:1", "--no-multicast"],
                          cwd=REPO, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "field 'camera'" in proc.stderr and "not an absolute ROS name" in proc.stderr
