"""The paper's equations, checked against the paper's own numbers."""

import math

import numpy as np
import pytest

from shared import equations as g


@pytest.mark.parametrize("v, T", [(0.05, 36.0), (0.08, 27.0), (0.1, 24.0), (0.2, 18.0)])
def test_eq1_duration_and_inverse(v, T):
    assert float(g.triangle_duration_s(v)) == pytest.approx(T, abs=1e-9)
    assert float(g.speed_for_duration(T)) == pytest.approx(v, abs=1e-12)
    # the paper's closed form v = 1.2 / (T - 12)
    assert 1.2 / (T - 12.0) == pytest.approx(v)


def test_inverse_rejects_durations_shorter_than_turning():
    with pytest.raises(ValueError, match="turning"):
        g.speed_for_duration(12.0)


def test_k_and_r_eq6_eq7():
    k = g.distance_gain_k(d_max_m=10.0, v_m_s=0.05)
    assert round(k, 3) == 0.278
    # the slowest gesture (36 s) maps to d_max
    assert float(g.distance_from_duration(36.0, k)) == pytest.approx(10.0)
    assert float(g.distance_from_duration(24.0, k)) == pytest.approx(24.0 * k)


def test_shoelace_and_extent():
    assert g.shoelace_area([0, 2, 2, 0], [0, 0, 1, 1]) == pytest.approx(2.0)
    # orientation-independent area, orientation-dependent extent (the paper's weakness)
    t = np.linspace(0, 2 * np.pi, 4, endpoint=False) + np.pi / 4
    x, y = np.cos(t), np.sin(t)
    assert g.axis_aligned_extent(x, y) == pytest.approx(1.0)
    t2 = t + np.pi / 4  # the same square rotated 45 degrees is a diamond
    assert g.axis_aligned_extent(np.cos(t2), np.sin(t2)) == pytest.approx(0.5)
    tri = np.array([[0, 0], [1, 0], [0.5, math.sqrt(3) / 2]])
    assert g.axis_aligned_extent(tri[:, 0], tri[:, 1]) == pytest.approx(0.5)
    assert g.axis_aligned_extent([0, 1], [0, 1]) == 0.0


def test_paper_bands():
    assert g.paper_band_shape(0.44) == "triangle"
    assert g.paper_band_shape(0.45) == "square"
    assert g.paper_band_shape(0.62) == "square"
    assert g.paper_band_shape(0.63) == "circle"
    assert g.paper_band_shape(0.9) == "unknown"


def test_centroid_vertex_direction():
    # a triangle traced from the vertex at (1, 0): theta must be 0
    side = np.linspace(0, 1, 20, endpoint=False)
    a, b, c = np.array([1.0, 0.0]), np.array([-0.5, 0.866]), np.array([-0.5, -0.866])
    pts = np.concatenate([a + np.outer(side, b - a), b + np.outer(side, c - b), c + np.outer(side, a - c), a[None]])
    assert g.centroid(pts[:, 0], pts[:, 1]) == pytest.approx((0.05, 0.0), abs=0.06)
    theta = g.direction_rad(pts[:, 0], pts[:, 1])
    assert abs(theta) < math.radians(1.0)
    rot = np.radians(120.0)
    r = np.array([[np.cos(rot), -np.sin(rot)], [np.sin(rot), np.cos(rot)]])
    p2 = pts @ r.T
    assert math.degrees(g.direction_rad(p2[:, 0], p2[:, 1])) == pytest.approx(120.0, abs=1.0)


def test_polar_to_map_and_euclid():
    x, y = g.polar_to_map(2.0, math.radians(90), 1.0, 2.0, math.radians(90))
    assert (x, y) == pytest.approx((-1.0, 2.0))
    assert g.euclidean_distance(1.0, 2.0, x, y) == pytest.approx(2.0)
    # eq. 3 as printed, sqrt(dx^2 - dy^2), would be imaginary here; ours is the norm
    assert g.euclidean_distance(0, 0, 3, 4) == pytest.approx(5.0)


def test_error_forms_are_different_and_named():
    e = np.array([3.0, -4.0, 0.0, 5.0])
    assert g.rmse(e) == pytest.approx(math.sqrt((9 + 16 + 25) / 4))
    assert g.paper_form_error(e) == pytest.approx(math.sqrt(50) / 4)
    assert g.paper_form_error(np.ones(64)) == pytest.approx(1 / 8)  # shrinks with N, unlike an RMSE
    assert g.rmse(np.ones(64)) == pytest.approx(1.0)
    assert math.isnan(g.rmse([]))


def test_angle_errors_wrap():
    err = g.angle_errors_deg(np.radians([179.0]), np.radians([-179.0]))
    assert float(err[0]) == pytest.approx(-2.0)
