"""The low-passed gap between realised and planned joint accelerations
(control/acceleration_bias.py)."""

from __future__ import annotations

import numpy as np
import pytest

from reactive_stepping.control.acceleration_bias import AccelerationBias

DT = 0.001


def _run(bias: AccelerationBias, planned: np.ndarray, realised: np.ndarray, ticks: int) -> None:
    velocity = np.zeros_like(planned)
    for k in range(ticks):
        bias.update(k * DT, velocity)
        bias.planned(k * DT, velocity, planned)
        velocity = velocity + realised * DT


def test_a_steady_gap_is_found_with_the_time_constant():
    """A constant gap e: b = e (1 − (T/(T+Δt))^n) after n updates, e within 1 % after 5 T."""
    time_constant = 0.02
    bias = AccelerationBias(time_constant)
    planned = np.array([-40.0, 10.0, 0.0])
    realised = np.array([-15.0, 10.0, 3.0])
    _run(bias, planned, realised, 101)
    gap = realised - planned
    decay = (time_constant / (time_constant + DT)) ** 100
    assert bias.bias is not None
    np.testing.assert_allclose(bias.bias, gap * (1.0 - decay), rtol=1e-9, atol=1e-9)
    more = AccelerationBias(time_constant)
    _run(more, planned, realised, 5 * round(time_constant / DT) + 1)
    assert more.bias is not None
    np.testing.assert_allclose(more.bias, gap, rtol=0.01, atol=1e-9)


def test_none_before_a_plan_and_a_restart_after_a_missing_plan():
    bias = AccelerationBias(0.02)
    assert bias.update(0.0, np.zeros(2)) is None
    bias.planned(0.0, np.zeros(2), np.ones(2))
    assert bias.update(DT, np.zeros(2)) is not None
    bias.planned(DT, np.zeros(2), None)
    assert bias.update(2 * DT, np.zeros(2)) is None
    bias.planned(2 * DT, np.zeros(2), np.array([np.nan, 0.0]))
    assert bias.update(3 * DT, np.zeros(2)) is None


@pytest.mark.parametrize("dt", [0.0, -DT])
def test_a_tick_that_does_not_advance_time_changes_nothing(dt):
    bias = AccelerationBias(0.02)
    bias.planned(0.0, np.zeros(2), np.ones(2))
    estimate = bias.update(DT, np.array([0.01, 0.0]))
    assert estimate is not None
    first = estimate.copy()
    bias.planned(DT, np.array([0.01, 0.0]), np.ones(2))
    np.testing.assert_array_equal(bias.update(DT + dt, np.array([5.0, 5.0])), first)


def test_kept_for_the_chosen_joints_only():
    """With ``joints`` the others' b stays exactly zero; the chosen ones' b is the same as
    without the selection."""
    planned = np.array([-40.0, 10.0, 0.0])
    realised = np.array([-15.0, 13.0, 3.0])
    everywhere, some = AccelerationBias(0.02), AccelerationBias(0.02, np.array([0, 2]))
    _run(everywhere, planned, realised, 30)
    _run(some, planned, realised, 30)
    assert everywhere.bias is not None and some.bias is not None
    assert some.bias[1] == 0.0 and everywhere.bias[1] != 0.0
    np.testing.assert_array_equal(some.bias[[0, 2]], everywhere.bias[[0, 2]])
