"""Every zenoh key expression waggle uses, in one place.

Layout: ``waggle/<robot>/<service>/<topic>``. Sensor and actuator keys of a
robot are in its own zenoh domain; only the simulator bridge, which stands
for the physical world, joins more than one domain. Ground truth lives
under ``sim/`` and is read by evaluation code only.

Examples
--------
>>> rgb("package")
'waggle/package/camera/rgb'
>>> validate_robot_id("Package 1")
Traceback (most recent call last):
...
ValueError: robot id 'Package 1' must match ^[a-z][a-z0-9_-]{0,31}$
>>> matches("waggle/*/track/**", track_estimate("package"))
True
"""

from __future__ import annotations

import re

ROOT = "waggle"
SIM_ROOT = "sim"
_ROBOT_RE = re.compile(r"^[a-z][a-z0-9_-]{0,31}$")
_CHUNK_RE = re.compile(r"^[a-z0-9_-]{1,64}$")


def validate_robot_id(robot: str) -> str:
    """Return ``robot`` if it is a valid id, else raise ValueError."""
    if not isinstance(robot, str) or not _ROBOT_RE.match(robot):
        raise ValueError(f"robot id {robot!r} must match {_ROBOT_RE.pattern}")
    return robot


def _chunk(value: str, what: str) -> str:
    if not isinstance(value, str) or not _CHUNK_RE.match(value):
        raise ValueError(f"{what} {value!r} must match {_CHUNK_RE.pattern}")
    return value


def robot_key(robot: str, service: str, topic: str) -> str:
    return f"{ROOT}/{validate_robot_id(robot)}/{_chunk(service, 'service')}/{topic}"


# Sensors and actuators (published or consumed by the simulator bridge or real drivers)
def rgb(robot: str) -> str:
    return robot_key(robot, "camera", "rgb")


def depth(robot: str) -> str:
    return robot_key(robot, "camera", "depth")


def camera_info(robot: str) -> str:
    return robot_key(robot, "camera", "info")


def sim_landmarks(robot: str) -> str:
    """Landmarks the simulator renders for this robot's camera (the pose service's sim backend)."""
    return robot_key(robot, "camera", "landmarks")


def odom(robot: str) -> str:
    return robot_key(robot, "base", "odom")


def scan(robot: str) -> str:
    """The robot's planar range scan (a lidar, or its depth camera's middle rows)."""
    return robot_key(robot, "base", "scan")


def map_to_odom(robot: str) -> str:
    """Where the robot's odometry frame lies on the map (Pose2D), as its localize service last matched it."""
    return robot_key(robot, "localize", "map_to_odom")


def cmd_vel(robot: str) -> str:
    return robot_key(robot, "base", "cmd_vel")


def collisions(robot: str) -> str:
    return robot_key(robot, "base", "collision")


def clock(robot: str) -> str:
    """The sim clock as seen inside this robot's domain."""
    return robot_key(robot, "clock", "sim")


# Services
def detections(robot: str) -> str:
    return robot_key(robot, "detect", "detections")


def track_estimate(robot: str) -> str:
    return robot_key(robot, "track", "estimate")


def gesture_trace(robot: str) -> str:
    return robot_key(robot, "track", "gesture")


def shape(robot: str) -> str:
    return robot_key(robot, "classify", "shape")


def goal(robot: str) -> str:
    return robot_key(robot, "decode", "goal")


def landmarks(robot: str) -> str:
    return robot_key(robot, "pose", "landmarks")


def human_command(robot: str) -> str:
    return robot_key(robot, "pose", "command")


def behaviour_state(robot: str) -> str:
    return robot_key(robot, "plan", "state")


def gesture_progress(robot: str) -> str:
    return robot_key(robot, "dance", "progress")


# Liveliness and health
def alive(robot: str, service: str, worker: str) -> str:
    return robot_key(robot, "alive", f"{_chunk(service, 'service')}/{_chunk(worker, 'worker')}")


def alive_pattern(robot: str = "*", service: str = "*") -> str:
    return f"{ROOT}/{robot}/alive/{service}/*"


def status(robot: str, service: str, worker: str) -> str:
    return robot_key(robot, "status", f"{_chunk(service, 'service')}/{_chunk(worker, 'worker')}")


STATUS_ALL = f"{ROOT}/*/status/**"
ALIVE_ALL = f"{ROOT}/*/alive/**"


def parse_alive(key: str) -> tuple[str, str, str]:
    """Split ``waggle/<robot>/alive/<service>/<worker>`` into its three names."""
    parts = str(key).split("/")
    if len(parts) != 5 or parts[0] != ROOT or parts[2] != "alive":
        raise ValueError(f"not a liveliness key: {key!r}")
    return parts[1], parts[3], parts[4]


# Ground truth: evaluation and training only
def sim_truth_poses() -> str:
    return f"{SIM_ROOT}/truth/poses"


def sim_truth_boxes(robot: str) -> str:
    return f"{SIM_ROOT}/truth/boxes/{validate_robot_id(robot)}"


def sim_human_control(human: str = "*") -> str:
    """Sim only: a scripted human's orders (the demo plays the human through it)."""
    return f"{SIM_ROOT}/control/human/{human if human == '*' else _chunk(human, 'human')}"


def matches(pattern: str, key: str) -> bool:
    """True if ``key`` is matched by the key expression ``pattern``.

    Uses zenoh's own intersection so wildcards behave exactly as on the wire.
    """
    import zenoh

    return zenoh.KeyExpr(pattern).intersects(zenoh.KeyExpr(key))
