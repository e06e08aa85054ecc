"""Pose backends: where the 33 landmarks come from. Both give :class:`shared.messages.PoseLandmarks`.

* :class:`MediaPipeBackend` runs MediaPipe's BlazePose (``mediapipe.solutions.pose``,
  ``model_complexity=1``) on RGB frames. ``mediapipe==0.10.14`` is the last
  release that ships this model inside its wheel (``pose_landmark_full.tflite``);
  complexities 0 and 2, and every later release, download their model at run
  time, which waggle never does, so only complexity 1 is accepted. MediaPipe
  is imported lazily: without the ``human`` extra the rest of waggle still
  works, and building this backend raises :class:`HumanExtraMissing` with the
  install command.
* :class:`SimBackend` passes on the landmarks the simulator bridge renders on
  ``keys.sim_landmarks(robot)``, checking them.

Both use the MediaPipe convention: x, y normalised by the image width and
height (y grows downwards), z relative to the hips in the scale of x,
visibility in [0, 1], and "left" is the person's own left.
"""

from __future__ import annotations

import importlib.util
import warnings
from typing import Protocol

import numpy as np

from shared.messages import LANDMARK_COUNT, Image, MessageError, PoseLandmarks

INSTALL_HINT = "pip install -e '.[human]'  (mediapipe==0.10.14, whose pose model ships in the wheel)"
#: The only MediaPipe pose model shipped inside the mediapipe 0.10.14 wheel.
SHIPPED_MODEL_COMPLEXITY = 1


#: Fraction of a person box's size added on each side before cropping (arms raised above the head leave it).
BOX_MARGIN = 0.25


def crop_window(box: tuple[float, float, float, float], width: int, height: int) -> tuple[int, int, int, int]:
    """The square-ish window (x1, y1, x2, y2) [px] cut round a person box, grown and clipped to the image.

    >>> crop_window((300, 100, 340, 300), 640, 480)
    (170, 50, 470, 350)
    """
    x1, y1, x2, y2 = (float(v) for v in box)
    bw, bh = x2 - x1, y2 - y1
    side = max(bw, bh) * (1 + 2 * BOX_MARGIN)  # square: MediaPipe letterboxes to a square input anyway
    cx, cy = (x1 + x2) / 2, (y1 + y2) / 2
    return (max(0, int(round(cx - side / 2))), max(0, int(round(cy - (bh / 2) * (1 + 2 * BOX_MARGIN)))),
            min(width, int(round(cx + side / 2))), min(height, int(round(cy + (bh / 2) * (1 + 2 * BOX_MARGIN)))))


class HumanExtraMissing(ImportError):
    """The MediaPipe backend was asked for but the ``human`` extra is not installed."""


def mediapipe_available() -> bool:
    """True if ``import mediapipe`` would find the package (does not import it)."""
    return importlib.util.find_spec("mediapipe") is not None


def _import_mediapipe():
    try:
        import mediapipe  # noqa: PLC0415 - lazy on purpose: heavy, and optional
    except ImportError as exc:
        raise HumanExtraMissing(f"the MediaPipe pose backend needs the 'human' extra: {INSTALL_HINT} ({exc})") from exc
    # mediapipe 0.10.14 calls a protobuf API that protobuf 4.25 deprecates, once per graph run.
    warnings.filterwarnings("ignore", message=r"SymbolDatabase\.GetPrototype\(\) is deprecated", category=UserWarning)
    return mediapipe


class PoseBackend(Protocol):
    """Anything that yields one person's landmarks (or None) per input."""

    name: str

    def close(self) -> None: ...


class MediaPipeBackend:
    """MediaPipe BlazePose on RGB frames.

    Parameters
    ----------
    static_image_mode : bool
        True for unrelated still photographs (detect the person in every
        image); False for a video stream (track between frames, faster).
    min_detection_confidence, min_tracking_confidence : float
        MediaPipe's thresholds.
    model_complexity : int
        Must be 1 (see the module docstring).
    """

    name = "mediapipe"

    def __init__(self, static_image_mode: bool = False, min_detection_confidence: float = 0.5,
                 min_tracking_confidence: float = 0.5, model_complexity: int = SHIPPED_MODEL_COMPLEXITY) -> None:
        if model_complexity != SHIPPED_MODEL_COMPLEXITY:
            raise ValueError(f"model_complexity {model_complexity} would download a model at run time; "
                             f"only {SHIPPED_MODEL_COMPLEXITY} ships with mediapipe 0.10.14")
        mp = _import_mediapipe()
        self.static_image_mode = static_image_mode
        self._pose = mp.solutions.pose.Pose(static_image_mode=static_image_mode, model_complexity=model_complexity,
                                            smooth_landmarks=not static_image_mode, enable_segmentation=False,
                                            min_detection_confidence=min_detection_confidence,
                                            min_tracking_confidence=min_tracking_confidence)

    def process(self, rgb: np.ndarray, stamp: float = 0.0, human: str = "human") -> PoseLandmarks | None:
        """Landmarks of the most prominent person in one RGB image (H, W, 3) uint8, or None.

        Raises
        ------
        ValueError
            If ``rgb`` is not an (H, W, 3) uint8 array.
        """
        arr = np.asarray(rgb)
        if arr.ndim != 3 or arr.shape[2] != 3 or arr.dtype != np.uint8:
            raise ValueError(f"MediaPipe needs an (H, W, 3) uint8 RGB image, got {arr.shape} {arr.dtype}")
        result = self._pose.process(np.ascontiguousarray(arr))
        if result.pose_landmarks is None:
            return None
        pts = [[float(p.x), float(p.y), float(p.z), float(p.visibility)] for p in result.pose_landmarks.landmark]
        if len(pts) != LANDMARK_COUNT:  # pragma: no cover - BlazePose always gives 33
            return None
        points = np.clip(np.array(pts), [-10.0, -10.0, -10.0, 0.0], [10.0, 10.0, 10.0, 1.0]).tolist()
        h, w = arr.shape[:2]
        return PoseLandmarks(human=human, points=points, width=int(w), height=int(h), source="mediapipe", stamp=stamp)

    def process_box(self, rgb: np.ndarray, box: tuple[float, float, float, float], stamp: float = 0.0,
                    human: str = "human") -> PoseLandmarks | None:
        """Landmarks of the person in a detector's box ``(x1, y1, x2, y2)`` [px] of ``rgb``, in the whole image's
        normalised coordinates.

        The box, grown by :data:`BOX_MARGIN` each side and squared up, is cut out and given to MediaPipe
        alone. On the whole 640x480 frame MediaPipe needs a person's shoulders about 120 px wide; in an
        enlarged crop it finds them down to about 26 px (``python -m services.pose.envelope``), which is
        what a robot's camera makes of a person a few metres away.
        """
        arr = np.asarray(rgb)
        if arr.ndim != 3 or arr.shape[2] != 3 or arr.dtype != np.uint8:
            raise ValueError(f"MediaPipe needs an (H, W, 3) uint8 RGB image, got {arr.shape} {arr.dtype}")
        h, w = arr.shape[:2]
        x1, y1, x2, y2 = crop_window(box, w, h)
        if x2 - x1 < 2 or y2 - y1 < 2:
            return None
        lm = self.process(np.ascontiguousarray(arr[y1:y2, x1:x2]), stamp=stamp, human=human)
        if lm is None:
            return None
        pts = np.asarray(lm.points, float)
        pts[:, 0] = (x1 + pts[:, 0] * (x2 - x1)) / w
        pts[:, 1] = (y1 + pts[:, 1] * (y2 - y1)) / h
        pts[:, 2] = pts[:, 2] * (x2 - x1) / w  # z is in the scale of x
        return PoseLandmarks(human=human, points=pts.tolist(), width=int(w), height=int(h), source="mediapipe",
                             stamp=stamp)

    def process_image(self, image: Image, human: str = "human") -> PoseLandmarks | None:
        """Run on an ``rgb8`` :class:`~shared.messages.Image` message; its stamp carries over.

        Raises
        ------
        MessageError
            If the image is not ``rgb8``.
        """
        if image.encoding != "rgb8":
            raise MessageError(f"Image: pose needs rgb8, got {image.encoding!r}")
        return self.process(image.to_array(), stamp=image.stamp, human=human)

    def close(self) -> None:
        self._pose.close()

    def __enter__(self) -> MediaPipeBackend:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class SimBackend:
    """The simulator's landmarks, passed on after checking them."""

    name = "sim"

    def process(self, landmarks: PoseLandmarks) -> PoseLandmarks:
        """Check a simulator landmark message and return it (``source="sim"``).

        Raises
        ------
        MessageError
            If it does not hold 33 valid points (the same check as decoding).
        """
        landmarks.validate()
        return landmarks

    def close(self) -> None:
        pass
