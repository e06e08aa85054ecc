"""The RGB-D renderer: projection, depth and its noise model, ground-truth boxes, landmarks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from shared.camera import intrinsics_from_fov, project
from sim_bridge.dataset import random_scene_frames
from sim_bridge.faces import prism, rectangle
from sim_bridge.humans import LANDMARK_INDEX, human_landmarks_3d
from sim_bridge.models import human_faces, robot_faces
from sim_bridge.render import DynamicObject, LandmarkNoise, Renderer, RenderParams, project_landmarks
from sim_bridge.world import World

TILT = math.radians(15.0)
INFO = intrinsics_from_fov(640, 480, 69.4, mount_height_m=0.9, tilt_down_rad=TILT, mount_x_m=0.1, has_depth=True)
QUIET = RenderParams(depth_noise=False, rgb_noise_std=0.0, blur=False, min_box_pixels=10)


def box_object(label, name, cx, cy, sx, sy, z0, z1):
    return DynamicObject(label, name, prism(rectangle(sx, sy, cx, cy), z0, z1, (200, 50, 50)), (cx, cy, (z0 + z1) / 2))


def hand_projection(x, y, z):
    """Pixel of robot-frame point (x, y, z) for INFO, written out by hand (camera 0.1 m ahead, 0.9 m up)."""
    rx, ry, rz = x - 0.1, y, z - 0.9
    c, s = math.cos(TILT), math.sin(TILT)
    xo, yo, zo = -ry, -s * rx - c * rz, c * rx - s * rz
    return INFO.fx * xo / zo + INFO.cx, INFO.fy * yo / zo + INFO.cy, zo


def test_a_known_point_lands_at_the_expected_pixel():
    p = (3.0, 0.5, 0.4)
    u, v, z = hand_projection(*p)
    pu, pv, pz = project(np.array([p]), INFO)
    assert (pu[0], pv[0], pz[0]) == pytest.approx((u, v, z), abs=1e-9)
    # a 6 cm cube centred there: its ground-truth box is centred on that pixel
    frame = Renderer(INFO, QUIET).render((0.0, 0.0, 0.0),
                                         [box_object("person", "cube", 3.0, 0.5, 0.06, 0.06, 0.37, 0.43)])
    (b,) = frame.boxes
    assert ((b.x1 + b.x2 - 1) / 2, (b.y1 + b.y2 - 1) / 2) == pytest.approx((u, v), abs=1.0)
    assert frame.object_ids[int(round(v)), int(round(u))] == 1
    # the same world point seen from a robot elsewhere in the map, turned: same pixel
    yaw = 0.7
    c, s = math.cos(yaw), math.sin(yaw)
    wx, wy = 5.0 + c * 3.0 - s * 0.5, 2.0 + s * 3.0 + c * 0.5
    frame = Renderer(INFO, QUIET).render((5.0, 2.0, yaw),
                                         [box_object("person", "cube", wx, wy, 0.06, 0.06, 0.37, 0.43)])
    (b2,) = frame.boxes
    assert ((b2.x1 + b2.x2 - 1) / 2, (b2.y1 + b2.y2 - 1) / 2) == pytest.approx((u, v), abs=1.5)


def test_floor_depth_on_the_optical_axis():
    frame = Renderer(INFO, QUIET).render((0.0, 0.0, 0.0), [])
    expected_mm = 0.9 / math.sin(TILT) * 1000.0  # optical axis meets the floor
    assert frame.depth_mm[240, 320] == pytest.approx(expected_mm, abs=2)
    assert (frame.depth_mm[:100] == 0).all()  # above the horizon: no reading


def test_depth_at_a_box_centre_matches_the_distance_within_the_noise_model():
    params = RenderParams(min_box_pixels=10)
    wall = box_object("person", "wall", 3.1 + 0.05, 0.0, 0.1, 1.5, 0.0, 2.0)  # front face at x = 3.1 m
    frame = Renderer(INFO, params, seed=4).render((0.0, 0.0, 0.0), [wall], np.random.default_rng(1),
                                                  want_truth_depth=True)
    (b,) = frame.boxes
    uc, vc = int((b.x1 + b.x2) / 2), int((b.y1 + b.y2) / 2)
    # expected optical depth at that pixel: the ray through (uc, vc) meets the plane x_robot = 3.1
    c, s = math.cos(TILT), math.sin(TILT)
    bb = (vc - INFO.cy) / INFO.fy
    # robot-frame x of the ray point at optical depth z: 0.1 + z * (c - s * bb)  (optical y down, z fwd)
    z_expected = (3.1 - 0.1) / (c - s * bb)
    assert frame.depth_true_m[vc, uc] == pytest.approx(z_expected, abs=1e-3)
    sigma = z_expected ** 2 * params.subpixel / (INFO.fx * params.baseline_m)  # D435: z^2 s / (f b)
    patch = frame.depth_mm[vc - 10:vc + 11, uc - 10:uc + 11].astype(float) / 1000.0
    truth = frame.depth_true_m[vc - 10:vc + 11, uc - 10:uc + 11]
    assert (patch > 0).all()  # no dropouts inside a flat face
    diff = patch - truth
    assert abs(diff.mean()) < 4 * sigma / math.sqrt(diff.size) + 0.001
    assert diff.std() == pytest.approx(sigma, rel=0.3)
    assert abs(frame.depth_mm[vc, uc] / 1000.0 - z_expected) < 4 * sigma + 0.001
    # zero dropouts along the wall's silhouette (a depth edge), none in the middle of the floor
    edge_cols = frame.depth_mm[vc - 40:vc + 40, int(b.x1) - 1:int(b.x1) + 2]
    assert (edge_cols == 0).mean() > 0.2


def test_boxes_labels_and_occlusion():
    objs = [
        DynamicObject("messenger", "m", robot_faces("messenger").transformed(2.0, 0.6, 1.0), (2.0, 0.6, 0.13)),
        DynamicObject("package_robot", "p", robot_faces("package").transformed(4.0, -1.0, 0.0), (4.0, -1.0, 0.7)),
        DynamicObject("person", "visible", human_faces("neutral", 3.5, 1.2, math.pi, 0), (3.5, 1.2, 0.9)),
        DynamicObject("person", "hidden", human_faces("neutral", 6.0, -0.3, math.pi, 0), (6.0, -0.3, 0.9)),
        box_object("", "wall", 5.0, -0.3, 0.2, 1.4, 0.0, 2.2),  # hides the second person
        DynamicObject("person", "half", human_faces("neutral", 3.0, -0.2, math.pi, 0), (3.0, -0.2, 0.9)),
        box_object("", "crate", 2.2, -0.2 - 0.15, 0.3, 0.35, 0.0, 1.0),  # covers the lower half of "half"
    ]
    frame = Renderer(INFO, QUIET).render((0.0, 0.0, 0.0), objs)
    got = {b.name: b for b in frame.boxes}
    assert set(got) == {"m", "p", "visible", "half"}
    assert got["m"].label == "messenger" and got["p"].label == "package_robot" and got["visible"].label == "person"
    for b in frame.boxes:
        assert 0 <= b.x1 < b.x2 <= 640 and 0 <= b.y1 < b.y2 <= 480
    assert got["visible"].visible_fraction > 0.95
    assert 0.1 < got["half"].visible_fraction < 0.8
    # the messenger's box contains the projection of its centre; its distance is the optical depth
    u, v, z = project(np.array([[2.0, 0.6, 0.13]]), INFO)
    m = got["m"]
    assert m.x1 <= u[0] <= m.x2 and m.y1 <= v[0] <= m.y2 and m.distance_m == pytest.approx(z[0], abs=1e-6)
    # package robot is tall and thin, the messenger small and wide-ish
    p = got["p"]
    assert (p.y2 - p.y1) / (p.x2 - p.x1) > 2.5 and (m.y2 - m.y1) / (m.x2 - m.x1) < 2.0


def test_landmarks_project_inside_the_image_with_mediapipe_sides():
    # 5 m ahead, facing the camera (nearer, a 0.9 m camera tilted 15 deg down cuts off the head)
    pts3 = human_landmarks_3d("neutral", 5.0, 0.2, math.pi)
    lm = project_landmarks(pts3, (0.0, 0.0, 0.0), INFO)
    assert lm.shape == (33, 4)
    assert ((lm[:, 0] > 0) & (lm[:, 0] < 1) & (lm[:, 1] > 0) & (lm[:, 1] < 1)).all()
    assert (lm[:, 3] > 0.5).all()
    L, R = LANDMARK_INDEX, LANDMARK_INDEX
    # facing the camera, the person's left appears on the image's right
    assert lm[L["left_shoulder"], 0] > lm[R["right_shoulder"], 0]
    assert lm[L["left_hip"], 0] > lm[R["right_hip"], 0]
    assert lm[0, 1] < lm[11, 1] < lm[23, 1] < lm[25, 1] < lm[27, 1]  # nose, shoulder, hip, knee, ankle: downwards
    assert abs((lm[23, 2] + lm[24, 2]) / 2) < 1e-9  # z relative to the hips' midpoint
    # the landmarks match the rendered figure: each lies inside the person's box
    frame = Renderer(INFO, QUIET).render((0.0, 0.0, 0.0),
                                         [DynamicObject("person", "h", human_faces("neutral", 5.0, 0.2, math.pi, 0),
                                                        (5.0, 0.2, 0.9))])
    (b,) = frame.boxes
    px, py = lm[:, 0] * 640, lm[:, 1] * 480
    assert ((px >= b.x1 - 2) & (px <= b.x2 + 2) & (py >= b.y1 - 2) & (py <= b.y2 + 2)).all()


def test_landmarks_behind_a_wall_are_not_visible_and_noise_is_bounded():
    pts3 = human_landmarks_3d("neutral", 4.0, 0.0, math.pi)
    wall = box_object("", "wall", 2.5, 0.0, 0.1, 2.0, 0.0, 1.2)  # hides everything below 1.2 m
    frame = Renderer(INFO, QUIET).render((0.0, 0.0, 0.0), [wall], want_truth_depth=True)
    lm = project_landmarks(pts3, (0.0, 0.0, 0.0), INFO, frame.depth_true_m)
    assert (lm[[23, 24, 25, 26, 27, 28], 3] < 0.5).all()  # hips, knees, ankles hidden
    assert (lm[[0, 11, 12], 3] > 0.5).all()  # head and shoulders above the wall
    noisy = project_landmarks(pts3, (0.0, 0.0, 0.0), INFO, noise=LandmarkNoise(pixel_std=2.0, dropout=0.0),
                              rng=np.random.default_rng(0))
    clean = project_landmarks(pts3, (0.0, 0.0, 0.0), INFO)
    err_px = np.hypot((noisy[:, 0] - clean[:, 0]) * 640, (noisy[:, 1] - clean[:, 1]) * 480)
    assert 0.5 < err_px.mean() < 5.0
    assert project_landmarks(human_landmarks_3d("neutral", -3.0, 0.0, 0.0), (0.0, 0.0, 0.0), INFO) is None  # behind


def test_world_cameras_are_deterministic_and_the_messenger_has_no_depth():
    sc = {"robots": [{"name": "package", "kind": "package", "pose": [3.0, 3.0, 0]},
                     {"name": "messenger", "kind": "messenger", "pose": [5.5, 3.0, 180]}],
          # 4.8 m ahead of the package robot: nearer, its down-tilted camera cuts her face (landmark_envelope)
          "humans": [{"name": "h", "pose": [7.8, 2.5, 180], "body": "follow_messenger"}]}
    a, b = World.from_scenario(sc, seed=2), World.from_scenario(sc, seed=2)
    fa, fb = a.render_camera("package"), b.render_camera("package")
    assert np.array_equal(fa.rgb, fb.rgb) and np.array_equal(fa.depth_mm, fb.depth_mm)
    assert {x.name for x in fa.boxes} == {"messenger", "h"}
    fm = a.render_camera("messenger")
    assert fm.depth_mm is None and fm.rgb.shape == (480, 640, 3)
    assert any(x.name == "package" for x in fm.boxes)
    seen = dict(a.landmarks("package", a.render_camera("package", want_truth_depth=True)))
    assert set(seen) == {"h"} and seen["h"].shape == (33, 4)


def test_random_scene_frames_are_seeded_and_labelled():
    a = list(random_scene_frames(4, seed=9, width=320, height=240))
    b = list(random_scene_frames(4, seed=9, width=320, height=240))
    assert all(np.array_equal(x[0], y[0]) for x, y in zip(a, b, strict=True))
    labels = [box.label for _, _, boxes in a for box in boxes]
    assert labels and set(labels) <= {"messenger", "package_robot", "person"}
    for rgb, depth, boxes in a:
        assert rgb.shape == (240, 320, 3) and depth.shape == (240, 320)
        for box in boxes:
            assert 0 <= box.x1 < box.x2 <= 320 and 0 <= box.y1 < box.y2 <= 240


def test_a_face_crossing_the_near_plane_keeps_exact_depth():
    from shared.camera import optical_axes

    # a wall along the robot's left, from behind the camera to 6 m ahead: its inner face (y = 0.3) is clipped
    wall = box_object("", "wall", 2.0, 0.325, 8.0, 0.05, 0.0, 2.5)
    frame = Renderer(INFO, QUIET).render((0.0, 0.0, 0.0), [wall], want_truth_depth=True)
    axes = optical_axes(TILT)
    checked = 0
    for u, v in ((5, 240), (40, 100), (80, 400), (150, 300)):
        d = axes.T @ np.array([(u - INFO.cx) / INFO.fx, (v - INFO.cy) / INFO.fy, 1.0])  # robot frame, optical z = 1
        if d[1] <= 0:
            continue
        z = 0.3 / d[1]  # optical depth where the ray meets the plane y = 0.3
        height = 0.9 + z * d[2]
        if 0.0 < height < 2.5 and z * d[0] + 0.1 < 6.0:
            assert frame.depth_true_m[v, u] == pytest.approx(z, rel=1e-3)
            checked += 1
    assert checked >= 3
