"""Ground-plane transform: deprojection, camera height and tilt, near-surface correction, map frame, noise."""

from __future__ import annotations

import math

import numpy as np
import pytest

from services.track.depth import d435_depth_rms_m
from services.track.ground import GroundParams, ground_measurement, target_ground_xy, to_map
from shared.camera import intrinsics_from_fov, project


@pytest.mark.parametrize("tilt_deg", [0.0, 15.0, 25.0])
@pytest.mark.parametrize("height_m", [0.35, 0.9])
def test_surface_point_lands_on_its_floor_position(tilt_deg, height_m):
    info = intrinsics_from_fov(640, 480, 69.0, mount_height_m=height_m, tilt_down_rad=math.radians(tilt_deg),
                               mount_x_m=0.05)
    rng = np.random.default_rng(0)
    for _ in range(20):
        p = np.array([rng.uniform(0.8, 5.0), rng.uniform(-1.0, 1.0), rng.uniform(0.0, 0.25)])
        u, v, z = project(p[None, :], info)
        if not (0 <= u[0] < 640 and 0 <= v[0] < 480):
            continue
        xy = target_ground_xy(float(u[0]), float(v[0]), float(z[0]), info)
        # the height is dropped, whatever the tilt: a top view of the 3D point
        assert xy == pytest.approx(p[:2], abs=1e-9)


def test_radius_is_added_along_the_horizontal_viewing_ray():
    info = intrinsics_from_fov(640, 480, 69.0, mount_height_m=0.9, tilt_down_rad=math.radians(15.0), mount_x_m=0.1)
    centre = np.array([3.0, 1.0])
    cam = np.array([0.1, 0.0])
    ray = (centre - cam) / np.linalg.norm(centre - cam)
    near = centre - 0.177 * ray  # the point of a TurtleBot2 facing the camera
    u, v, z = project(np.array([[near[0], near[1], 0.3]]), info)
    xy = target_ground_xy(float(u[0]), float(v[0]), float(z[0]), info, radius_m=0.177)
    assert xy == pytest.approx(centre, abs=1e-9)


def test_per_label_radius():
    params = GroundParams()
    assert params.radius_for("package_robot") == pytest.approx(0.177)
    assert params.radius_for("messenger") > 0
    assert params.radius_for("no-such-label") == params.default_radius_m


def test_covariance_follows_the_depth_noise_model():
    info = intrinsics_from_fov(640, 480, 69.0, mount_height_m=0.9, tilt_down_rad=0.0)
    sigmas = []
    for distance in (1.0, 2.0, 4.0):
        u, v, z = project(np.array([[distance, 0.0, 0.9]]), info)  # straight ahead on the optical axis
        m = ground_measurement(float(u[0]), float(v[0]), float(z[0]), info, radius_m=0.0)
        # along the axis the variance is the stereo model's depth variance
        assert math.sqrt(m.covariance[0, 0]) == pytest.approx(
            max(float(d435_depth_rms_m(distance, info.fx)), GroundParams().min_depth_sigma_m), rel=1e-3)
        # across, pixel jitter: sigma_px * z / f
        assert math.sqrt(m.covariance[1, 1]) == pytest.approx(GroundParams().pixel_sigma_px * distance / info.fx,
                                                              rel=1e-3)
        assert np.all(np.linalg.eigvalsh(m.covariance) > 0)
        sigmas.append(math.sqrt(m.covariance[0, 0]))
    assert sigmas[0] < sigmas[1] < sigmas[2]


def test_covariance_is_aligned_with_the_viewing_ray():
    info = intrinsics_from_fov(640, 480, 69.0, mount_height_m=0.9, tilt_down_rad=0.2)
    u, v, z = project(np.array([[2.0, 1.0, 0.1]]), info)
    m = ground_measurement(float(u[0]), float(v[0]), float(z[0]), info, radius_m=0.1)
    w, vecs = np.linalg.eigh(m.covariance)
    major = vecs[:, 1]
    ray = np.array([m.x_m, m.y_m]) / math.hypot(m.x_m, m.y_m)
    assert abs(float(major @ ray)) > 0.95


def test_non_positive_depth_is_refused():
    info = intrinsics_from_fov(640, 480, 69.0, mount_height_m=0.9)
    for z in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError):
            ground_measurement(320.0, 240.0, z, info)


def test_map_frame():
    x, y, cov = to_map(2.0, 0.0, 1.0, -1.0, math.pi / 2, covariance=np.diag([0.04, 0.01]))
    assert (float(x), float(y)) == pytest.approx((1.0, 1.0))
    assert cov == pytest.approx(np.diag([0.01, 0.04]))
