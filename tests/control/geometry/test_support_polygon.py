"""The support polygon's convex hull (monotone chain on plain floats): invariants and refusals."""

import math

import numpy as np
import pytest

from reactive_stepping.control.geometry.support_polygon import (
    HULL_RESOLUTION_M,
    SupportPolygon,
    convex_hull,
    soles_polygon,
)

SOLE = np.array(
    [[0.11, 0.055, 0.0], [-0.11, 0.055, 0.0], [-0.11, -0.055, 0.0], [0.11, -0.055, 0.0]]
)


def _yaw(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _assert_hull_invariants(hull: np.ndarray, points: np.ndarray) -> None:
    n = len(hull)
    assert n >= 3
    assert len({tuple(v) for v in hull.tolist()}) == n  # no repeated vertex
    # Every vertex is one of the points.
    assert all(np.any(np.all(points == v, axis=1)) for v in hull)
    edges = np.roll(hull, -1, axis=0) - hull
    # Strictly convex and counter-clockwise: every turn is a left turn.
    turns = (
        edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1]
        - edges[:, 1] * np.roll(edges, -1, axis=0)[:, 0]
    )
    assert np.all(turns > 0.0)
    # Every point lies inside or on the boundary (to rounding).
    for p in points:
        rel = p - hull
        cross = edges[:, 0] * rel[:, 1] - edges[:, 1] * rel[:, 0]
        assert np.all(cross >= -1e-12)
    # The first vertex is the point of least (x, y).
    assert tuple(hull[0]) == min(map(tuple, points.tolist()))


def test_hull_invariants_on_random_point_sets():
    rng = np.random.default_rng(12)
    for size in (3, 4, 5, 8, 12, 40):
        for _ in range(50):
            points = rng.normal(size=(size, 2))
            polygon = SupportPolygon.from_points(points)
            _assert_hull_invariants(polygon.vertices, points)


def test_hull_invariants_on_soles():
    rng = np.random.default_rng(3)
    for _ in range(200):
        positions = [np.array([*rng.normal(size=2) * 0.2, 0.0]) for _ in range(2)]
        rotations = [_yaw(rng.normal() * 0.5) for _ in range(2)]
        polygon = soles_polygon(positions, rotations, [SOLE, SOLE])
        corners = np.concatenate(
            [p + SOLE @ r.T for p, r in zip(positions, rotations, strict=True)]
        )
        rounded = np.round(corners[:, :2] / HULL_RESOLUTION_M) * HULL_RESOLUTION_M
        _assert_hull_invariants(polygon.vertices, rounded)


def test_hull_drops_collinear_and_repeated_points():
    # Two soles side by side, exactly aligned: the front and back edges carry four collinear
    # corners each; the hull keeps the four outer ones.
    left = SOLE[:, :2] + [0.0, 0.09]
    right = SOLE[:, :2] - [0.0, 0.09]
    points = np.vstack([left, right, left[:2]])
    hull = convex_hull(points.tolist())
    assert hull == [(-0.11, -0.145), (0.11, -0.145), (0.11, 0.145), (-0.11, 0.145)]


def test_sole_polygon_is_the_rounded_sole():
    polygon = soles_polygon([np.array([0.3, 0.1, 0.0])], [_yaw(0.0)], [SOLE])
    np.testing.assert_allclose(
        polygon.vertices, [[0.19, 0.045], [0.41, 0.045], [0.41, 0.155], [0.19, 0.155]], atol=1e-12
    )
    np.testing.assert_allclose(polygon.centroid, [0.3, 0.1], atol=1e-12)
    assert polygon.contains((0.3, 0.1)) and not polygon.contains((0.42, 0.1))


@pytest.mark.parametrize(
    "points",
    [
        [[0.0, 0.0], [1.0, 1.0]],  # two points
        [[0.0, 0.0], [0.0, 0.0], [0.0, 0.0]],  # one point, repeated
        [[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [0.5, 0.5]],  # collinear
        [[0.0, 0.0], [1.0, 0.1], [2.0, 0.2 + 1e-14]],  # collinear to rounding
        [[0.0, 0.0], [1.0, 0.0], [math.nan, 1.0]],  # not finite
        [[0.0, 0.0], [1.0, 0.0], [0.0, math.inf]],
    ],
)
def test_degenerate_points_are_refused(points):
    with pytest.raises(ValueError, match="support polygon points"):
        SupportPolygon.from_points(np.array(points))


def test_points_of_the_wrong_shape_are_refused():
    with pytest.raises(ValueError, match="support polygon points"):
        SupportPolygon.from_points(np.zeros(4))


def test_sole_polygon_of_a_non_finite_pose_is_refused():
    with pytest.raises(ValueError, match="finite"):
        soles_polygon([np.array([math.nan, 0.0, 0.0])], [_yaw(0.0)], [SOLE])


def test_point_tests_on_a_polygon_scaled_to_a_point():
    # Every edge without length: no point is inside, the distance is not a number.
    point = SupportPolygon.from_points(SOLE).scaled(0.0)
    assert not point.contains((0.0, 0.0))
    assert math.isnan(point.signed_distance((0.0, 0.0)))


def test_signed_distance_and_clamp_agree():
    rng = np.random.default_rng(5)
    polygon = soles_polygon(
        [np.zeros(3), np.array([0.2, -0.2, 0.0])], [_yaw(0.3), _yaw(-0.2)], [SOLE, SOLE]
    )
    for p in rng.normal(size=(300, 2)) * 0.4:
        distance = polygon.signed_distance(p)
        clamped = polygon.clamp(p)
        assert polygon.contains(p) == (distance <= 0.0)
        if distance > 0.0:
            assert float(np.linalg.norm(clamped - p)) == pytest.approx(distance, abs=1e-15)
            assert abs(polygon.signed_distance(clamped)) < 1e-12
        else:
            np.testing.assert_array_equal(clamped, p)


@pytest.mark.parametrize("point", [(math.nan, 0.0), (0.0, math.inf), (-math.inf, math.inf)])
def test_a_point_that_is_not_finite_is_not_contained(point):
    assert not SupportPolygon.from_points(SOLE).contains(point)


def test_contains_is_signed_distance_not_positive_on_the_boundary():
    square = SupportPolygon.from_points(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]))
    for point in [(0.0, 0.0), (0.5, 0.0), (1.0, 0.3), (1.0 + 1e-12, 0.5), (0.5, 1.0 - 1e-12)]:
        assert square.contains(point) == (square.signed_distance(point) <= 0.0)


def test_scaled_about_the_area_centroid():
    polygon = soles_polygon(
        [np.zeros(3), np.array([0.25, -0.2, 0.0])], [_yaw(0.3), _yaw(-0.2)], [SOLE, SOLE]
    )
    c = polygon.centroid
    scaled = polygon.scaled(0.7)
    np.testing.assert_allclose(scaled.vertices, c + 0.7 * (polygon.vertices - c), atol=1e-15)
    np.testing.assert_allclose(scaled.centroid, c, atol=1e-12)
    assert scaled.contains(c) and not scaled.contains(polygon.vertices[0])
