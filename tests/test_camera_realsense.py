"""waggle camera realsense: the frame conversion on synthetic frames, and one line without a camera."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from services.camera.frames import Intrinsics, Mount, depth_to_mm, to_messages
from shared.messages import CameraInfo, Image, decode, encode

REPO = Path(__file__).resolve().parent.parent


def test_an_aligned_frame_pair_becomes_the_three_camera_messages():
    rng = np.random.default_rng(0)
    colour = rng.integers(0, 255, (48, 64, 3), dtype=np.uint8)
    z16 = rng.integers(0, 12000, (48, 64), dtype=np.uint16)
    z16[5, 7] = 0  # no reading
    m = to_messages(colour, z16, 0.001, Intrinsics(64, 48, 60.0, 61.0, 31.5, 23.5), Mount(0.9, np.radians(15), 0.1),
                    stamp=100.25, frame_seq=9)
    assert np.array_equal(m.rgb.to_array(), colour) and m.depth.to_array()[5, 7] == 0
    assert np.array_equal(m.depth.to_array(), z16)  # 1 mm per unit (D435): millimetres as they are
    assert (m.info.width, m.info.height, m.info.fx, m.info.cy) == (64, 48, 60.0, 23.5)
    assert m.info.tilt_down_rad == pytest.approx(np.radians(15)) and m.info.has_depth
    for msg, cls in ((m.rgb, Image), (m.depth, Image), (m.info, CameraInfo)):  # valid on the wire
        assert decode(encode(msg), cls).stamp == 100.25
    bgr = to_messages(colour[..., ::-1].copy(), z16, 0.001, Intrinsics(64, 48, 60, 61, 31.5, 23.5), Mount(0.9, 0.2),
                      stamp=1.0, frame_seq=1, colour_order="bgr8")
    assert np.array_equal(bgr.rgb.to_array(), colour)


def test_depth_units_are_scaled_to_millimetres_and_saturate():
    assert depth_to_mm(np.array([0, 1, 10000, 65535], np.uint16), 0.0001).tolist() == [0, 0, 1000, 6554]
    assert depth_to_mm(np.array([65535], np.uint16), 0.01).tolist() == [65535]  # 655 m: saturates, not wraps
    with pytest.raises(ValueError, match="depth scale"):
        depth_to_mm(np.zeros(2, np.uint16), 0.0)


def test_frames_that_do_not_fit_are_refused_with_the_reason():
    colour, z16 = np.zeros((4, 6, 3), np.uint8), np.zeros((4, 6), np.uint16)
    intr, mount = Intrinsics(6, 4, 3, 3, 3, 2), Mount(0.9, 0.2)
    with pytest.raises(ValueError, match="align depth to colour"):
        to_messages(colour, np.zeros((2, 6), np.uint16), 0.001, intr, mount, 0.0, 1)
    with pytest.raises(ValueError, match="intrinsics for 8x4"):
        to_messages(colour, z16, 0.001, Intrinsics(8, 4, 3, 3, 3, 2), mount, 0.0, 1)
    with pytest.raises(ValueError, match="expected"):
        to_messages(colour[..., 0], z16, 0.001, intr, mount, 0.0, 1)


@pytest.mark.parametrize("argv, needle", [(["camera", "realsense", "--robot", "package"], "waggle camera realsense: "),
                                          (["camera", "kinect"], "waggle camera: expected")])
def test_without_a_camera_it_exits_2_with_one_line(argv, needle):
    proc = subprocess.run([sys.executable, "-m", "shared.cli", *argv], cwd=REPO, capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 2 and proc.stderr.startswith(needle), proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr
