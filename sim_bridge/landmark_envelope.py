"""The stand-in for MediaPipe obeys MediaPipe's measured envelope.

The simulator projects a person's 33 BlazePose landmarks into a robot's
camera (:func:`sim_bridge.render.project_landmarks`). A real MediaPipe finds
nobody in many of those views, so :func:`mediapipe_would_find` drops a
person where it would. Each rule cites ``docs/pose/envelope.json``, written
by ``python -m services.pose.envelope`` from real photos (the test
``tests/test_landmark_envelope.py`` holds these constants to that file):

* **The face in frame.** MediaPipe's person detector finds people by their
  face: with the frame's top edge lowered through the face it lost Grace
  Hopper 0.23 eye-to-nose heights below her eyes, the astronaut at her nose
  (``top_cut``). The stand-in gives nobody once the top edge is lower than
  :data:`TOP_CUT_BELOW_EYES` eye-to-nose heights below the eyes.
* **The face not hidden.** With a grey patch over the face it found nobody
  in any photo (``face_covered``). The stand-in gives nobody when the nose
  and both eyes are occluded (the renderer's depth test), or when she faces
  away from the camera by more than :data:`MAX_FACE_TURN_DEG`. Frontal photos
  cannot show a turned head: that limit is geometry (beyond 90 deg the face
  is on the far side of the head), not a measurement. Between 0 and that
  limit the face landmarks' visibility falls with the cosine of the turn.
* **Big enough.** With the whole 640x480 frame given to MediaPipe it needed
  shoulders 120 px wide (``small_frame``: at 2 m the package robot's camera
  makes them 83 px); given the person's box cropped and enlarged, as the pose
  service does (``services.pose.backends.MediaPipeBackend.process_box``), it
  found people down to 26 px (``small_crop``). The stand-in gives nobody with
  shoulders under :data:`MIN_SHOULDER_PX` across: their true breadth at her
  depth, so a person seen side-on is not shrunk by the rule.
"""

from __future__ import annotations

import math

import numpy as np

#: [eye-to-nose heights] the frame's top edge may lie this far below the eyes
#: (docs/pose/envelope.json summary.top_cut_lost_below_eyes_min).
TOP_CUT_BELOW_EYES = 0.23
#: [px] shoulder breadth below which nobody is found in an enlarged person crop
#: (docs/pose/envelope.json summary.min_shoulder_px_crop).
MIN_SHOULDER_PX = 26.0
#: [deg] beyond this turn from the camera the face is behind the head (geometry).
MAX_FACE_TURN_DEG = 90.0

NOSE, LEFT_EYE, RIGHT_EYE, LEFT_EAR, RIGHT_EAR = 0, 2, 5, 7, 8
LEFT_SHOULDER, RIGHT_SHOULDER = 11, 12
FACE = tuple(range(11))  # nose, eyes, ears, mouth


def face_turn_deg(points_map: np.ndarray, camera_xy: tuple[float, float]) -> float:
    """[deg] how far a person's face is turned from the camera, from her 3D landmarks.

    Her face looks along the horizontal direction from the midpoint of her ears to her nose.

    >>> pts = np.zeros((33, 3)); pts[NOSE] = (0.1, 0, 1.6); pts[LEFT_EAR] = (0, 0.07, 1.6)
    >>> pts[RIGHT_EAR] = (0, -0.07, 1.6)
    >>> round(face_turn_deg(pts, (3.0, 0.0))), round(face_turn_deg(pts, (-3.0, 0.0)))
    (0, 180)
    """
    ears = (points_map[LEFT_EAR, :2] + points_map[RIGHT_EAR, :2]) / 2
    look = points_map[NOSE, :2] - ears
    to_cam = np.asarray(camera_xy, float) - ears
    cos = float(look @ to_cam) / max(float(np.linalg.norm(look) * np.linalg.norm(to_cam)), 1e-9)
    return math.degrees(math.acos(max(-1.0, min(1.0, cos))))


def shoulder_px(points_optical: np.ndarray, fx: float) -> float:
    """[px] her true shoulder breadth at her shoulders' depth (points in the camera's optical frame, z forward)."""
    breadth = float(np.linalg.norm(points_optical[LEFT_SHOULDER] - points_optical[RIGHT_SHOULDER]))
    depth = float(points_optical[[LEFT_SHOULDER, RIGHT_SHOULDER], 2].mean())
    return fx * breadth / depth if depth > 0 else 0.0


def top_cut_ok(v_px: np.ndarray) -> bool:
    """Whether the frame's top edge (row 0) leaves enough of her face: rows ``v_px`` of her landmarks."""
    eyes = float(v_px[[LEFT_EYE, RIGHT_EYE]].mean())
    nose = float(v_px[NOSE])
    return 0.0 <= eyes + TOP_CUT_BELOW_EYES * max(nose - eyes, 0.0)


def mediapipe_would_find(points_optical: np.ndarray, v_px: np.ndarray, occluded: np.ndarray, turn_deg: float,
                         fx: float) -> str | None:
    """None if MediaPipe would find her, else the rule that loses her (``face_cut``, ``face_hidden``,
    ``turned_away`` or ``too_small``); ``turn_deg`` is :func:`face_turn_deg`."""
    if not top_cut_ok(v_px):
        return "face_cut"
    if bool(np.all(occluded[[NOSE, LEFT_EYE, RIGHT_EYE]])):
        return "face_hidden"
    if turn_deg > MAX_FACE_TURN_DEG:
        return "turned_away"
    if shoulder_px(points_optical, fx) < MIN_SHOULDER_PX:
        return "too_small"
    return None


def face_visibility(turn_deg: float) -> float:
    """The factor on the face landmarks' visibility as she turns away (1 facing the camera)."""
    return max(0.0, math.cos(math.radians(min(turn_deg, 90.0))))
