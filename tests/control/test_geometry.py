"""Support polygon, desired-CoP indicator and collision-triangle geometry (no simulator)."""

import numpy as np
import pytest

from reactive_stepping.control.behaviors.collision_avoidance import (
    avoid_support_foot,
    cross2,
    triangle_vertices,
)
from reactive_stepping.control.config import IndicatorGains
from reactive_stepping.control.geometry.desired_cop import desired_cop
from reactive_stepping.control.geometry.support_polygon import SupportPolygon
from reactive_stepping.model.dynamics import STANDARD_GRAVITY

SQUARE = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0], [0.2, 0.1]])


def test_hull_drops_interior_points_and_is_counter_clockwise():
    poly = SupportPolygon.from_points(SQUARE)
    assert len(poly.vertices) == 4
    v = poly.vertices
    area2 = np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1])
    assert area2 > 0


@pytest.mark.parametrize(
    ("point", "distance"),
    [((0.0, 0.0), -1.0), ((0.5, 0.0), -0.5), ((2.0, 0.0), 1.0), ((2.0, 2.0), np.sqrt(2.0))],
)
def test_signed_distance(point, distance):
    assert SupportPolygon.from_points(SQUARE).signed_distance(np.array(point)) == pytest.approx(
        distance
    )


def test_scaled_polygon_about_centroid():
    poly = SupportPolygon.from_points(SQUARE + 3.0).scaled(0.7)
    assert poly.contains(np.array([3.69, 3.0]))
    assert not poly.contains(np.array([3.71, 3.0]))


def test_desired_cop_is_capture_point_for_omega_gain():
    mass, height, vx, vy = 56.0, 0.8, 0.4, -0.2
    omega = np.sqrt(STANDARD_GRAVITY / height)
    com = np.array([0.1, 0.05, height])
    momentum = np.array([mass * vx, mass * vy, 0.0, 3.0, -2.0, 1.0])
    p = desired_cop(com, momentum, mass, IndicatorGains(1.0, 0.0), omega)
    np.testing.assert_allclose(p[:2], com[:2] + np.array([vx, vy]) / omega, atol=1e-12)
    assert p[2] == 0.0


def test_desired_cop_angular_terms_follow_z_up_convention():
    # k_y > 0 (pitching forward) moves the desired CoP forward;
    # k_x > 0 (rolling left) moves it right.
    mass = 50.0
    com = np.array([0.0, 0.0, 1.0])
    gains = IndicatorGains(0.0, 5.0)  # d_k = 5 ω = 10 s⁻¹ with ω = 2
    p = desired_cop(com, np.array([0, 0, 0, 0, 5.0, 0]), mass, gains, 2.0)
    assert p[0] == pytest.approx(10.0 * 5.0 / (mass * STANDARD_GRAVITY)) and p[1] == 0.0
    p = desired_cop(com, np.array([0, 0, 0, 5.0, 0, 0]), mass, gains, 2.0)
    assert p[1] == pytest.approx(-10.0 * 5.0 / (mass * STANDARD_GRAVITY)) and p[0] == 0.0


def test_triangle_shape():
    tri = triangle_vertices(np.array([0.0, -0.1]), np.array([0.0, 0.1]), 0.6, 0.3)
    np.testing.assert_allclose(tri, [[0.0, -0.1], [-0.3, 0.5], [0.3, 0.5]], atol=1e-12)


def test_target_behind_support_foot_is_moved_around_it():
    swing, support = np.array([0.0, -0.09]), np.array([0.0, 0.09])
    target = np.array([0.02, 0.35])
    moved, changed, _ = avoid_support_foot(target, swing, support, 0.7, 0.35)
    assert changed
    tri = triangle_vertices(swing, support, 0.7, 0.35)
    # On the boundary, on the same side as the target, farther from the support foot's axis.
    assert moved[0] > target[0]
    edge = tri[1] - tri[0]
    on_left = abs(cross2(edge, moved - tri[0])) < 1e-9
    on_right = abs(cross2(tri[0] - tri[2], moved - tri[2])) < 1e-9
    assert on_left or on_right


def test_target_outside_triangle_is_unchanged():
    moved, changed, _ = avoid_support_foot(
        np.array([0.4, 0.0]), np.array([0.0, -0.09]), np.array([0.0, 0.09]), 0.7, 0.35
    )
    assert not changed
    np.testing.assert_array_equal(moved, [0.4, 0.0])


def test_scaling_uses_area_centroid_not_vertex_mean():
    # Two soles side by side, one 0.5 mm behind: the hull keeps near-collinear inner corners,
    # bunching vertices on one side. The scaled polygon must stay centred.
    left = np.array([[0.11, 0.145], [-0.11, 0.145], [-0.11, 0.035], [0.11, 0.035]])
    right = left * [1, -1] + [0.0005, 0.0]
    poly = SupportPolygon.from_points(np.vstack([left, right]))
    np.testing.assert_allclose(poly.centroid, [0.00025, 0.0], atol=1e-4)
    scaled = poly.scaled(0.7)
    assert scaled.contains(np.array([0.075, 0.0]))
    assert not scaled.contains(np.array([0.080, 0.0]))


def test_avoidance_keeps_the_side_it_chose():
    swing, support = np.array([0.0, -0.09]), np.array([0.0, 0.09])
    first, moved, side = avoid_support_foot(np.array([0.001, 0.4]), swing, support, 0.6, 0.6)
    assert moved and side != 0
    # A target that drifts just across the axis still leaves on the same side.
    second, moved, again = avoid_support_foot(
        np.array([-0.001, 0.4]), swing, support, 0.6, 0.6, side
    )
    assert moved and again == side
    assert np.sign(first[0]) == np.sign(second[0])


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.diag(r))


def test_clamp_along_ray_keeps_the_direction_from_an_inside_origin():
    square = SupportPolygon.from_points(np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float))
    # Inside: unchanged. Outside, from an inside origin: where the segment leaves the square.
    np.testing.assert_allclose(square.clamp_along_ray((0.5, 0.5), (0.7, 0.2)), [0.7, 0.2])
    np.testing.assert_allclose(square.clamp_along_ray((0.5, 0.5), (2.5, 1.0)), [1.0, 0.625])
    # The nearest boundary point would be (1, 1) instead: the direction would turn.
    np.testing.assert_allclose(square.clamp((2.5, 1.5)), [1.0, 1.0])
    np.testing.assert_allclose(square.clamp_along_ray((0.5, 0.5), (2.5, 1.5)), [1.0, 0.75])
    # From an outside origin: the nearest boundary point.
    np.testing.assert_allclose(square.clamp_along_ray((2.0, 0.5), (3.0, 0.5)), [1.0, 0.5])
