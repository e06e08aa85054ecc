"""The simulator's stand-in for MediaPipe is held to MediaPipe's measured envelope (docs/pose/envelope.json).

The JSON is written by ``python -m services.pose.envelope`` from real photos. These tests check that the
stand-in's constants are the table's figures, that the stand-in loses people where those figures say
MediaPipe does, and (with the ``human`` extra) that MediaPipe run here again is no stricter than the
stand-in on the astronaut photo, and that the pose service's person crop finds a person the whole frame
cannot.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from sim_bridge import landmark_envelope as env
from sim_bridge.humans import BodyDims, human_landmarks_3d
from sim_bridge.render import project_landmarks
from sim_bridge.robot_specs import ROBOT_KINDS

TABLE = Path(__file__).resolve().parents[1] / "docs" / "pose" / "envelope.json"


@pytest.fixture(scope="module")
def table() -> dict:
    return json.loads(TABLE.read_text())


def test_the_stand_in_uses_the_tables_figures(table):
    s = table["summary"]
    assert env.TOP_CUT_BELOW_EYES == s["top_cut_lost_below_eyes_min"]
    assert env.MIN_SHOULDER_PX == s["min_shoulder_px_crop"]
    assert s["face_covered_found_any"] is False  # the face_hidden rule rests on this
    # the table is MediaPipe's, on every photo it names
    assert table["mediapipe"] == "0.10.14" and set(s["per_photo"]) == {"astronaut", "grace_hopper", "cameraman"}


def _seen(robot: str, distance_m: float, height_m: float = 1.75, facing_deg: float = 180.0, body="neutral"):
    """The stand-in's landmarks of a person ``distance_m`` ahead of a robot at the origin, and the misses."""
    info = ROBOT_KINDS[robot].camera.info()
    pts = human_landmarks_3d(body, distance_m, 0.0, math.radians(facing_deg), BodyDims().scaled(height_m / 1.75))
    misses: dict[str, int] = {}
    return project_landmarks(pts, (0.0, 0.0, 0.0), info, misses=misses), misses, pts, info


def test_the_package_robots_camera_loses_her_face_near_and_finds_it_farther():
    # 0.9 m high, 15 deg down: at 3 m the top edge crosses a 1.75 m person's face
    lm, misses, *_ = _seen("package", 3.0)
    assert lm is None and misses == {"face_cut": 1}
    lm, misses, *_ = _seen("package", 4.5)
    assert lm is not None and misses == {}
    # without the envelope the old stand-in read her at 3 m: the rule is what removes her
    info = ROBOT_KINDS["package"].camera.info()
    assert project_landmarks(human_landmarks_3d("neutral", 3.0, 0.0, math.pi), (0, 0, 0), info,
                             envelope=False) is not None


def test_the_top_cut_rule_sits_at_the_measured_fraction():
    v = np.zeros(33)
    eye, nose = -5.0, 15.0  # eyes 5 px above the frame, nose 15 px inside: eye-to-nose 20 px
    v[[env.LEFT_EYE, env.RIGHT_EYE]], v[env.NOSE] = eye, nose
    limit = -eye / (nose - eye)  # the fraction below the eyes where the top edge lies
    assert env.top_cut_ok(v) == (limit <= env.TOP_CUT_BELOW_EYES)
    v[[env.LEFT_EYE, env.RIGHT_EYE]] = -(env.TOP_CUT_BELOW_EYES - 0.02) * (nose + 5)
    assert env.top_cut_ok(v)
    v[[env.LEFT_EYE, env.RIGHT_EYE]] = -(env.TOP_CUT_BELOW_EYES + 0.05) * 40
    v[env.NOSE] = v[env.LEFT_EYE] + 40
    assert not env.top_cut_ok(v)


def test_a_person_facing_away_gives_nobody_and_turning_dims_her_face():
    lm, misses, *_ = _seen("messenger", 3.0, facing_deg=0.0)  # her back to the camera
    assert lm is None and misses == {"turned_away": 1}
    front, *_ = _seen("messenger", 3.0, facing_deg=180.0)
    side, *_ = _seen("messenger", 3.0, facing_deg=180.0 - 70.0)
    assert front is not None and side is not None
    assert side[list(env.FACE), 3].mean() < 0.5 * front[list(env.FACE), 3].mean()


def test_too_small_is_her_true_shoulder_breadth_under_the_measured_minimum():
    far = 12.0
    lm, misses, pts, info = _seen("package", far)
    from sim_bridge.render import world_to_optical

    A, t = world_to_optical((0.0, 0.0, 0.0), info)
    px = env.shoulder_px((pts - t) @ A.T, info.fx)
    assert px < env.MIN_SHOULDER_PX and lm is None and misses == {"too_small": 1}
    # side-on she is as big as facing the camera: the rule uses her breadth, not its image
    side = human_landmarks_3d("neutral", far, 0.0, math.pi / 2)
    assert env.shoulder_px((side - t) @ A.T, info.fx) == pytest.approx(px, rel=0.02)


@pytest.mark.parametrize("height_m", [1.5, 1.75, 1.9])
def test_the_package_robot_reads_people_from_its_follow_distance(height_m):
    """The package robot follows a person at 4.5 m: every height of 1.5-1.9 m has her face in frame there."""
    from services.plan.behaviour_params import BehaviourParams

    d = BehaviourParams().follow_human.set_distance_m
    for body in ("neutral", "stop_crossed"):
        for slack in (-0.2, 0.0, 0.4):
            lm, misses, *_ = _seen("package", d + slack, height_m, body=body)
            assert lm is not None and (lm[:, 3] > 0.5).sum() >= 8, (height_m, body, slack, misses)


mp = pytest.importorskip  # keeps the MediaPipe part below optional in one place


@pytest.fixture(scope="module")
def mediapipe_backend():
    mp("mediapipe", reason="the MediaPipe checks need the 'human' extra (pip install -e '.[human]')")
    mp("skimage.data", reason="the real photos ship in scikit-image (the 'human' extra)")
    from services.pose.backends import MediaPipeBackend

    with MediaPipeBackend(static_image_mode=True) as backend:
        yield backend


def test_mediapipe_here_is_no_stricter_than_the_stand_in_on_the_astronaut(mediapipe_backend):
    from services.pose import envelope

    m = envelope.Measurement(mediapipe_backend, "astronaut", envelope.photos()["astronaut"])
    rows = m.top_cut() + m.small(crop=True) + m.covered()
    s = envelope.summarise([m], rows)["per_photo"]["astronaut"]
    assert s["top_cut_lost_below_eyes"] >= env.TOP_CUT_BELOW_EYES
    assert s["min_shoulder_px_crop"] <= env.MIN_SHOULDER_PX
    assert s["face_covered_found"] is False


def test_the_person_crop_finds_a_person_the_whole_frame_cannot(mediapipe_backend):
    import cv2

    from services.pose import envelope

    photo = envelope.photos()["astronaut"]
    m = envelope.Measurement(mediapipe_backend, "astronaut", photo)
    scale = 40.0 / m.shoulder_px  # shoulders 40 px across: a person about 4 m from the package robot
    small = cv2.resize(photo, (round(photo.shape[1] * scale), round(photo.shape[0] * scale)),
                       interpolation=cv2.INTER_AREA)
    frame = np.full((480, 640, 3), 128, np.uint8)
    y0, x0 = 200, 300
    frame[y0:y0 + small.shape[0], x0:x0 + small.shape[1]] = small
    assert mediapipe_backend.process(frame) is None
    box = (x0, y0, x0 + small.shape[1], y0 + small.shape[0])
    lm = mediapipe_backend.process_box(frame, box)
    assert lm is not None and (lm.width, lm.height) == (640, 480)
    pts = np.asarray(lm.points)
    truth = (m.ref_px * scale + [x0, y0]) / [640, 480]  # where the full photo's landmarks land in this frame
    for i in (0, 11, 12):  # nose and shoulders, in the whole frame's coordinates
        assert np.hypot(*((pts[i, :2] - truth[i]) * [640, 480])) < 6.0
