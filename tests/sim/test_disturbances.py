"""Pushes and thrown boxes: validation with clear messages, and the direction conventions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from reactive_stepping.errors import InvalidInputError
from reactive_stepping.sim.disturbances import BoxThrow, Push


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"force_n": -1.0}, "force_n"),
        ({"force_n": math.nan}, "force_n"),
        ({"force_n": math.inf}, "force_n"),
        ({"duration_s": -0.1}, "duration_s"),
        ({"duration_s": math.nan}, "duration_s"),
        ({"direction_deg": math.inf}, "direction_deg"),
        ({"start_s": -1.0}, "start_s"),
        ({"body": ""}, "body"),
    ],
)
def test_push_rejects_bad_values_naming_them(kwargs: dict, fragment: str) -> None:
    values = {"force_n": 100.0, "duration_s": 0.1, "direction_deg": 0.0} | kwargs
    with pytest.raises(InvalidInputError) as info:
        Push(**values)
    message = str(info.value)
    assert fragment in message
    assert ">=" in message or "finite" in message or "non-empty" in message


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"mass_kg": 0.0}, "mass_kg"),
        ({"mass_kg": -3.0}, "mass_kg"),
        ({"size_m": 0.0}, "size_m"),
        ({"size_m": math.nan}, "size_m"),
        ({"speed_mps": -1.0}, "speed_mps"),
        ({"speed_mps": math.inf}, "speed_mps"),
        ({"height_m": -0.5}, "height_m"),
        ({"direction_deg": math.nan}, "direction_deg"),
        ({"start_s": -0.1}, "start_s"),
        ({"target_body": ""}, "target_body"),
        ({"launch_distance_m": 0.05}, "launch_distance_m"),
    ],
)
def test_box_rejects_bad_values_naming_them(kwargs: dict, fragment: str) -> None:
    with pytest.raises(InvalidInputError, match=fragment):
        BoxThrow(**kwargs)


def test_error_message_shows_the_value_and_the_rule() -> None:
    with pytest.raises(InvalidInputError, match=r"force_n \(N\) must be >= 0, got -5.0"):
        Push(force_n=-5.0, duration_s=0.1, direction_deg=0.0)


def test_push_impulse_and_direction_conventions() -> None:
    push = Push(force_n=170.0, duration_s=0.5, direction_deg=90.0, start_s=0.2)
    assert push.impulse_ns == pytest.approx(85.0)
    assert push.delta_v_mps(56.0) == pytest.approx(85.0 / 56.0)
    np.testing.assert_allclose(push.force_in_world_n, [0.0, 170.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(Push(10.0, 1.0, 0.0).force_in_world_n, [10.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(
        Push(10.0, 1.0, 180.0).force_in_world_n, [-10.0, 0.0, 0.0], atol=1e-12
    )
    assert push.end_s == pytest.approx(0.7)
    assert not push.active(0.19)
    assert push.active(0.2)
    assert push.active(0.69)
    assert not push.active(0.7)
    assert not Push(10.0, 0.0, 0.0).active(0.5)


def test_push_delivers_its_impulse_exactly_with_accumulated_time() -> None:
    dt = 0.001
    for duration in (0.1, 0.2345, 0.0005):
        push = Push(force_n=100.0, duration_s=duration, direction_deg=30.0, start_s=0.5)
        t = 0.0
        impulse = np.zeros(3)
        for _ in range(1000):
            impulse += push.mean_force_over(t, t + dt) * dt
            t += dt  # accumulates rounding error, as a simulator's clock does
        np.testing.assert_allclose(impulse, push.force_in_world_n * duration, rtol=1e-9)


def test_box_comes_from_its_direction() -> None:
    box = BoxThrow(direction_deg=0.0, speed_mps=6.0, height_m=1.1)
    np.testing.assert_allclose(box.velocity_in_world_mps, [-6.0, 0.0, 0.0], atol=1e-12)
    start = box.launch_position_in_world_m(np.array([0.1, 0.2, 1.0]))
    np.testing.assert_allclose(start, [0.7, 0.2, 1.1])
    from_left = BoxThrow(direction_deg=90.0)
    np.testing.assert_allclose(from_left.velocity_in_world_mps, [0.0, -6.0, 0.0], atol=1e-12)
    assert box.momentum_ns == pytest.approx(18.0)
    assert not box.launched(0.49)
    assert box.launched(0.5)


def test_disturbances_are_frozen() -> None:
    push = Push(1.0, 1.0, 0.0)
    with pytest.raises(AttributeError):
        push.force_n = 2.0  # type: ignore[misc]
