"""The MediaPipe backend on real photographs shipped inside the scikit-image wheel (no download).

``skimage.data.astronaut()`` (Eileen Collins, NASA, public domain) is a
person standing in a neutral pose, cropped at the waist: the landmarks must
be found, and no command issued. ``skimage.data.camera()`` (a man holding a
camera up to his eye) must not give a command either.

Needs the ``human`` extra (mediapipe==0.10.14, scikit-image); CI installs it.
"""

from __future__ import annotations

import numpy as np
import pytest

mp = pytest.importorskip("mediapipe",
                         reason="the MediaPipe backend needs the 'human' extra (pip install -e '.[human]')")
skdata = pytest.importorskip("skimage.data", reason="the real-photo test needs scikit-image (in the 'human' extra)")

from services.pose.backends import MediaPipeBackend  # noqa: E402
from services.pose.reader import CommandReader  # noqa: E402
from services.pose.service import PoseService  # noqa: E402
from services.pose.vocabulary import LEFT_SHOULDER, NOSE, RIGHT_SHOULDER, classify_frame  # noqa: E402
from shared import keys  # noqa: E402
from shared.messages import HumanCommand, Image, PoseLandmarks, decode, encode  # noqa: E402
from shared.service import InProcessBus  # noqa: E402


@pytest.fixture(scope="module")
def astronaut() -> np.ndarray:
    img = skdata.astronaut()
    assert img.shape == (512, 512, 3) and img.dtype == np.uint8
    return img


def test_mediapipe_finds_the_astronaut_and_issues_no_command(astronaut):
    with MediaPipeBackend(static_image_mode=True) as backend:
        lm = backend.process(astronaut, stamp=1.0, human="eileen")
    assert lm is not None, "MediaPipe found no person in the astronaut photo"
    lm.validate()
    pts = np.array(lm.points)
    assert pts.shape == (33, 4) and (lm.width, lm.height, lm.source) == (512, 512, "mediapipe")
    # face and shoulders clearly seen, where they are in the photo
    assert min(pts[NOSE, 3], pts[LEFT_SHOULDER, 3], pts[RIGHT_SHOULDER, 3]) > 0.9
    assert 0.3 < pts[NOSE, 0] < 0.6 and pts[NOSE, 1] < pts[LEFT_SHOULDER, 1]  # head above the shoulders (y grows down)
    # she faces the camera: her left shoulder is on the image's right
    assert pts[LEFT_SHOULDER, 0] > pts[NOSE, 0] > pts[RIGHT_SHOULDER, 0]
    frame = classify_frame(pts, width=lm.width, height=lm.height)
    assert frame.command == "none"
    # one and a half seconds of this photo as a video stream: still no command
    reader = CommandReader()
    for i in range(45):
        lm.stamp = i / 30
        assert reader.update(lm)[1] is None


def test_astronaut_through_the_service_video_mode(astronaut):
    bus = InProcessBus()
    svc = PoseService(bus.transport(), "messenger", "mediapipe", worker="test")
    commands, landmarks = [], []
    bus.transport().subscribe(keys.human_command("messenger"), lambda _k, p: commands.append(decode(p, HumanCommand)))
    bus.transport().subscribe(keys.landmarks("messenger"), lambda _k, p: landmarks.append(decode(p, PoseLandmarks)))
    try:
        for i in range(20):
            bus.transport().publish(keys.rgb("messenger"), encode(Image.from_array(astronaut, "rgb8", stamp=i / 15)))
            svc.step()
    finally:
        svc.close()
    assert len(landmarks) == 20 and all(m.source == "mediapipe" for m in landmarks)
    assert commands == [] and svc.rejects == {}


def test_cameraman_photo_gives_no_command():
    grey = skdata.camera()
    rgb = np.repeat(grey[:, :, None], 3, axis=2)
    with MediaPipeBackend(static_image_mode=True) as backend:
        lm = backend.process(rgb)
    assert lm is not None
    reader = CommandReader()
    for i in range(30):
        lm.stamp = i / 30
        assert reader.update(lm)[1] is None


def test_no_person_gives_no_landmarks():
    with MediaPipeBackend(static_image_mode=True) as backend:
        assert backend.process(np.zeros((480, 640, 3), np.uint8)) is None
        with pytest.raises(ValueError, match="uint8 RGB"):
            backend.process(np.zeros((480, 640), np.uint8))


@pytest.mark.parametrize("complexity", [0, 2])
def test_models_that_would_download_are_refused(complexity):
    with pytest.raises(ValueError, match="download"):
        MediaPipeBackend(model_complexity=complexity)
