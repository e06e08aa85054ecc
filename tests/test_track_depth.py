"""Box depth estimators against ground truth (synthetic ray-cast frames and the simulator's renderer)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from services.track.depth import DepthParams, DepthUnavailable, box_depth, clip_box, d435_depth_rms_m, nearest_mode_m
from services.track.ground import GroundParams, ground_measurement
from services.track.simulate import Scene, render_cylinder_depth
from shared.camera import intrinsics_from_fov
from sim_bridge import models, render

INFO = intrinsics_from_fov(640, 480, 69.0, mount_height_m=0.9, tilt_down_rad=math.radians(15.0), has_depth=True)
RADIUS, HEIGHT = 0.075, 0.2


def _frame(distance_m: float, lateral_m: float, seed: int, wall_gap_m: float = 1.0, pad_px: int = 0):
    rng = np.random.default_rng(seed)
    mm, clean, box = render_cylinder_depth(INFO, (distance_m, lateral_m), RADIUS, HEIGHT,
                                           Scene(wall_x_m=distance_m + wall_gap_m), rng)
    assert box is not None
    x1, y1, x2, y2 = box
    return mm, clean, (x1 - pad_px, y1 - pad_px, x2 + pad_px, y2 + pad_px)


@pytest.mark.parametrize("distance_m", [1.0, 2.0, 4.0])
def test_robust_depth_matches_ground_truth(distance_m):
    for seed, lateral in enumerate((0.0, 0.25, -0.3)):
        mm, clean, box = _frame(distance_m, lateral, seed)
        est = box_depth(mm, box)
        truth = clean[round(est.v_px), round(est.u_px)]
        assert np.isfinite(truth)
        # the estimate is the robot's surface, within the per-pixel noise of the camera model
        tol = max(0.02, 1.5 * float(d435_depth_rms_m(distance_m, INFO.fx)))
        assert abs(est.z_m - truth) < tol, (distance_m, lateral, est, truth)
        # and on the ground plane, the centre of the robot within a few centimetres
        m = ground_measurement(est.u_px, est.v_px, est.z_m, INFO, RADIUS)
        assert math.hypot(m.x_m - distance_m, m.y_m - lateral) < 0.03 + 0.01 * distance_m


@pytest.mark.parametrize("distance_m", [1.0, 2.0, 4.0])
def test_robust_beats_the_papers_mean_with_background_in_the_box(distance_m):
    # a loose box (detectors pad) with floor and a wall 0.5 m behind the robot
    mm, clean, box = _frame(distance_m, 0.1, 7, wall_gap_m=0.5, pad_px=6)
    robust = box_depth(mm, box)
    mean = box_depth(mm, box, DepthParams(method="mean"))
    m_r = ground_measurement(robust.u_px, robust.v_px, robust.z_m, INFO, RADIUS)
    m_m = ground_measurement(mean.u_px, mean.v_px, mean.z_m, INFO, RADIUS)
    err_r = math.hypot(m_r.x_m - distance_m, m_r.y_m - 0.1)
    err_m = math.hypot(m_m.x_m - distance_m, m_m.y_m - 0.1)
    assert err_r < 0.5 * err_m, (err_r, err_m)
    assert mean.z_m > robust.z_m  # the mean is pulled towards the background


def test_mean_is_the_mean_of_all_nonzero_pixels():
    img = np.zeros((10, 10), np.uint16)
    img[2:5, 2:5] = 1000
    img[5:8, 2:5] = 3000
    est = box_depth(img, (0, 0, 10, 10), DepthParams(method="mean"))
    assert est.z_m == pytest.approx(2.0)
    assert est.n_pixels == 18


def test_nearest_mode_ignores_a_larger_background_and_sparse_specks():
    rng = np.random.default_rng(0)
    z = np.r_[rng.normal(2.0, 0.01, 300), rng.normal(3.0, 0.02, 900), [0.5, 0.6]]
    assert nearest_mode_m(z, DepthParams()) == pytest.approx(2.0, abs=0.02)


def test_dropouts_are_ignored():
    mm, clean, box = _frame(2.0, 0.0, 3)
    holey = mm.copy()
    rng = np.random.default_rng(1)
    holey[rng.random(holey.shape) < 0.5] = 0
    assert box_depth(holey, box).z_m == pytest.approx(box_depth(mm, box).z_m, abs=0.02)


@pytest.mark.parametrize("box", [(100, 100, 100, 150), (700, 10, 800, 50), (-50, -50, -1, -1),
                                 (float("nan"), 0, 10, 10)])
def test_empty_or_out_of_image_box(box):
    img = np.full((480, 640), 2000, np.uint16)
    with pytest.raises(DepthUnavailable) as info:
        box_depth(img, box)
    assert info.value.reason == "empty box"


def test_all_zero_and_nan_depth():
    with pytest.raises(DepthUnavailable) as info:
        box_depth(np.zeros((480, 640), np.uint16), (100, 100, 200, 200))
    assert info.value.reason == "no valid depth"
    nan = np.full((480, 640), np.nan, np.float32)
    for method in ("robust", "mean"):
        with pytest.raises(DepthUnavailable) as info:
            box_depth(nan, (100, 100, 200, 200), DepthParams(method=method))
        assert info.value.reason == "no valid depth"


def test_bad_image_and_params():
    with pytest.raises(DepthUnavailable):
        box_depth(np.zeros((4, 4, 3), np.uint16), (0, 0, 2, 2))
    with pytest.raises(ValueError):
        DepthParams(method="median-ish")


def test_clip_box_partially_outside():
    assert clip_box((600.5, 400.0, 700.0, 500.0), 640, 480) == (600, 400, 640, 480)


def test_rendered_simulator_frames():
    """The simulator's own renderer (sim_bridge/render.py): messenger at 1, 2 and 4 m."""
    renderer = render.Renderer(INFO, render.RenderParams())
    rng = np.random.default_rng(0)
    for distance in (1.0, 2.0, 4.0):
        for lateral, yaw in ((0.0, math.pi), (0.3, math.pi / 2), (-0.4, 0.7)):
            faces = models.robot_faces("messenger").transformed(distance, lateral, yaw, obj=1)
            obj = render.DynamicObject("messenger", "m", faces, centre=(distance, lateral, 0.1))
            frame = renderer.render((0.0, 0.0, 0.0), [obj], rng=rng)
            boxes = [b for b in frame.boxes if b.label == "messenger"]
            assert boxes, f"messenger not visible at {distance} m"
            b = boxes[0]
            est = box_depth(frame.depth_mm, (b.x1, b.y1, b.x2, b.y2))
            radius = GroundParams().radius_for("messenger")
            m = ground_measurement(est.u_px, est.v_px, est.z_m, INFO, radius)
            err = math.hypot(m.x_m - distance, m.y_m - lateral)
            assert err < 0.03, (distance, lateral, yaw, err)
            mean = box_depth(frame.depth_mm, (b.x1, b.y1, b.x2, b.y2), DepthParams(method="mean"))
            mm_ = ground_measurement(mean.u_px, mean.v_px, mean.z_m, INFO, radius)
            assert err < math.hypot(mm_.x_m - distance, mm_.y_m - lateral)  # floor behind pulls the mean away
