"""A depth camera's frames as waggle's camera messages: the pure part of ``waggle camera realsense``.

A RealSense (D415/D435/D455) gives a colour frame and a depth frame in ``z16`` units of ``depth_scale`` metres
(1 mm on most models), aligned here to the colour camera's pixels (``rs.align``), so that a box in the RGB
image reads its range from the same pixels, as the track service expects of ``camera/depth``. This module
turns those arrays and the colour stream's intrinsics into ``camera/rgb`` (rgb8), ``camera/depth``
(``depth_mm``, 0 = no reading) and ``camera/info`` (the pinhole and the mounting on the robot, which the
camera cannot know: the robot's config says it).

Examples
--------
>>> import numpy as np
>>> colour = np.zeros((4, 6, 3), np.uint8); colour[..., 2] = 255          # a blue BGR frame
>>> depth = np.array([[0, 1000, 65535, 2500, 0, 1]] * 4, np.uint16)       # z16 at 0.1 mm (a D405's scale)
>>> m = to_messages(colour, depth, 0.0001, Intrinsics(6, 4, 3.0, 3.0, 3.0, 2.0), Mount(0.9, 0.26, 0.1),
...                 stamp=12.5, frame_seq=3, colour_order="bgr8")
>>> m.rgb.to_array()[0, 0].tolist(), m.depth.to_array()[0].tolist()
([255, 0, 0], [0, 100, 6554, 250, 0, 0])
>>> m.info.fx, m.info.mount_height_m, m.info.has_depth, m.rgb.frame_seq == m.depth.frame_seq == 3
(3.0, 0.9, True, True)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from shared.messages import CameraInfo, Image


@dataclass(frozen=True)
class Intrinsics:
    """The colour stream's pinhole (``rs.intrinsics``: width, height, fx, fy, ppx, ppy) [px]."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float


@dataclass(frozen=True)
class Mount:
    """Where the camera sits on the robot (from the robot's config, not the camera)."""

    height_m: float  # [m] optical centre above the floor
    tilt_down_rad: float  # [rad] pitch below horizontal
    x_m: float = 0.0  # [m] ahead of the robot's centre


def add_mount_arguments(parser) -> None:
    """The camera's mounting flags (env ``WAGGLE_CAMERA_*``), the same for every camera source: a RealSense read
    directly (``waggle camera realsense``) or through ROS 2 (``waggle ros2``); :func:`mount_from_args` reads them."""
    import os

    env = os.environ.get  # string defaults: argparse converts them, and a bad env value gets its usage line
    parser.add_argument("--mount-height", type=float, default=env("WAGGLE_CAMERA_HEIGHT", "0.9"),
                        help="[m] optical centre above the floor (env WAGGLE_CAMERA_HEIGHT; default 0.9)")
    parser.add_argument("--tilt-down", type=float, default=env("WAGGLE_CAMERA_TILT_DEG", "15"),
                        help="[deg] below horizontal (env WAGGLE_CAMERA_TILT_DEG; default 15)")
    parser.add_argument("--mount-x", type=float, default=env("WAGGLE_CAMERA_X", "0.1"),
                        help="[m] ahead of the robot's centre (env WAGGLE_CAMERA_X; default 0.1)")


def mount_from_args(args) -> Mount:
    """The :class:`Mount` the flags of :func:`add_mount_arguments` give; ValueError naming them when out of range."""
    import math

    if not (0.0 < args.mount_height < 5.0 and -90.0 < args.tilt_down < 90.0 and math.isfinite(args.mount_x)):
        raise ValueError("--mount-height must be in (0, 5) m and --tilt-down in (-90, 90) deg")
    return Mount(args.mount_height, math.radians(args.tilt_down), args.mount_x)


@dataclass(frozen=True)
class CameraMessages:
    rgb: Image
    depth: Image
    info: CameraInfo


def depth_to_mm(z16: np.ndarray, depth_scale_m: float) -> np.ndarray:
    """``z16`` depth units -> millimetres (uint16; 0 stays 0, no reading; beyond 65.535 m saturates)."""
    if not (depth_scale_m > 0):
        raise ValueError(f"depth scale {depth_scale_m}: expected metres per unit > 0")
    mm = np.rint(np.asarray(z16, np.float64) * (depth_scale_m * 1000.0))
    return np.clip(mm, 0, 65535).astype(np.uint16)


def to_messages(colour: np.ndarray, z16: np.ndarray, depth_scale_m: float, intrinsics: Intrinsics, mount: Mount,
                stamp: float, frame_seq: int, colour_order: str = "rgb8") -> CameraMessages:
    """One aligned colour + depth frame pair as waggle's three camera messages (see the module)."""
    colour = np.asarray(colour)
    if colour.ndim != 3 or colour.shape[2] != 3 or colour.dtype != np.uint8:
        raise ValueError(f"colour frame of shape {colour.shape} and {colour.dtype}: expected (H, W, 3) uint8")
    if np.asarray(z16).shape != colour.shape[:2]:
        raise ValueError(f"depth {np.asarray(z16).shape} and colour {colour.shape[:2]} differ: align depth to colour")
    if colour_order not in ("rgb8", "bgr8"):
        raise ValueError(f"colour order {colour_order!r}: expected rgb8 or bgr8")
    rgb = colour[..., ::-1] if colour_order == "bgr8" else colour
    h, w = colour.shape[:2]
    if (intrinsics.width, intrinsics.height) != (w, h):
        raise ValueError(f"intrinsics for {intrinsics.width}x{intrinsics.height}, frames of {w}x{h}")
    info = CameraInfo(width=w, height=h, fx=float(intrinsics.fx), fy=float(intrinsics.fy), cx=float(intrinsics.cx),
                      cy=float(intrinsics.cy), mount_height_m=float(mount.height_m),
                      tilt_down_rad=float(mount.tilt_down_rad), mount_x_m=float(mount.x_m), has_depth=True,
                      stamp=stamp)
    return CameraMessages(rgb=Image.from_array(rgb, "rgb8", frame_seq=frame_seq, stamp=stamp),
                          depth=Image.from_array(depth_to_mm(z16, depth_scale_m), "depth_mm", frame_seq=frame_seq,
                                                 stamp=stamp),
                          info=info)
