"""LIP capturability bounds (DESIGN.md §5): the design's numbers, the recursion, the geometry."""

from __future__ import annotations

import math
from itertools import pairwise

import numpy as np
import pytest

from reactive_stepping.errors import InvalidInputError
from reactive_stepping.experiments.capturability import (
    capturable_distance_m,
    omega_radps,
    push_factor,
    ray_exit_distance_m,
    rectangle_reach_m,
    robot_bounds,
)


def design_bound(steps: int | None) -> float:
    w = omega_radps(0.8)
    return push_factor(w, 0.5) * capturable_distance_m(0.1, 0.6, 0.4, w, steps)


@pytest.mark.parametrize(("steps", "expected"), [(0, 0.74), (1, 1.84), (2, 2.11), (None, 2.20)])
def test_design_numbers(steps, expected):
    assert design_bound(steps) == pytest.approx(expected, abs=0.005)


def test_recursion_increases_to_the_closed_form_limit():
    w = omega_radps(0.8)
    values = [capturable_distance_m(0.1, 0.6, 0.4, w, n) for n in range(30)]
    assert all(b > a for a, b in pairwise(values[:10]))
    assert all(b >= a for a, b in pairwise(values))
    limit = capturable_distance_m(0.1, 0.6, 0.4, w, None)
    assert values[-1] == pytest.approx(limit, rel=1e-12)
    assert limit == pytest.approx(0.1 + 0.6 / (math.exp(w * 0.4) - 1.0))


def test_push_factor_limits_and_capture_condition():
    w = omega_radps(0.8)
    assert push_factor(w, 0.0) == w
    assert push_factor(w, 1e-7) == pytest.approx(w, rel=1e-6)
    # At the bound, e = ξ − p reaches exactly 0 at the end of the push: e(T) = 0.
    d, t = 0.1, 0.5
    a = push_factor(w, t) * d / t
    e_end = (a / w**2 - d) * math.exp(w * t) - a / w**2
    assert e_end == pytest.approx(0.0, abs=1e-12)
    # Numerically: the ICP ODE ė = ω e + a/ω from e(0) = −d, integrated.
    e, dt = -d, 1e-5
    for _ in range(round(t / dt)):
        e += dt * (w * e + a / w)
    assert abs(e) < 1e-4


def test_sole_and_polygon_reaches():
    assert rectangle_reach_m(0.11, 0.055, 0.0) == pytest.approx(0.11)
    assert rectangle_reach_m(0.11, 0.055, 90.0) == pytest.approx(0.055)
    assert rectangle_reach_m(0.11, 0.055, 45.0) == pytest.approx(0.055 * math.sqrt(2))
    square = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    assert ray_exit_distance_m(square, np.zeros(2), 0.0) == pytest.approx(1.0)
    assert ray_exit_distance_m(square, np.zeros(2), 45.0) == pytest.approx(math.sqrt(2))
    assert ray_exit_distance_m(square, np.array([0.5, 0.0]), 180.0) == pytest.approx(1.5)
    with pytest.raises(InvalidInputError):
        ray_exit_distance_m(square, np.array([3.0, 0.0]), 0.0)
    with pytest.raises(InvalidInputError):
        capturable_distance_m(0.1, 0.6, 0.0, 3.5, 1)


def test_robot_bounds_of_the_paper_humanoid():
    bounds = robot_bounds("paper_humanoid", max_step_length_m=0.6, step_time_s=0.4)
    assert 0.7 < bounds.com_height_m < 0.9
    assert bounds.mass_kg == pytest.approx(56.0, rel=1e-6)
    factor = push_factor(bounds.omega_radps, 0.5)
    # No step, forward: the toe line, 0.11 m ahead; sideways: the outer sole edge.
    assert bounds.delta_v_mps(0.0, 0, 0.5) == pytest.approx(factor * 0.11, rel=0.02)
    lateral = 0.09 + 0.055
    assert bounds.delta_v_mps(90.0, 0, 0.5) == pytest.approx(factor * lateral, rel=0.03)
    for direction in np.arange(0.0, 360.0, 22.5):
        table = bounds.table(float(direction), 0.5)
        assert table["no_step"] < table["one_step"] < table["two_steps"] < table["n_steps"]
    # The force form: F = m Δv / T.
    assert bounds.force_n(0.0, 1, 0.5) == pytest.approx(
        56.0 * bounds.delta_v_mps(0.0, 1, 0.5) / 0.5
    )
    # The paper's forward push (Δv = 1.52 m/s) needs a step by this bound, and one suffices.
    assert bounds.delta_v_mps(0.0, 0, 0.5) < 170 * 0.5 / 56 < bounds.delta_v_mps(0.0, 1, 0.5)
