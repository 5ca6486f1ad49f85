"""Pushes and thrown boxes: validation with clear messages, and the direction conventions."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from reactive_stepping.errors import InvalidInputError
from reactive_stepping.sim.disturbances import TIME_TOLERANCE_S, BoxThrow, Push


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
    values: dict[str, Any] = {"force_n": 100.0, "duration_s": 0.1, "direction_deg": 0.0} | kwargs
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


def _reference_mean_force(push: Push, t0: float, t1: float) -> np.ndarray:
    """The step-averaged force by the definition: snapped overlap over the step length."""
    tol = TIME_TOLERANCE_S
    if t1 <= t0 or push.duration_s <= 0.0:
        return np.zeros(3)

    def snap(t: float) -> float:
        t = push.start_s if abs(t - push.start_s) <= tol else t
        return push.end_s if abs(t - push.end_s) <= tol else t

    overlap = min(snap(t1), push.end_s) - max(snap(t0), push.start_s)
    if overlap <= 0.0:
        return np.zeros(3)
    fraction = overlap / (t1 - t0)
    return (1.0 if fraction > 1.0 - 1e-6 else fraction) * push.force_in_world_n


def test_fraction_active_is_the_mean_force_share_near_every_edge() -> None:
    """Windows straddling, touching and just missing the start and end (within and beyond the
    time tolerance), also for pushes shorter than a step: bit-identical to the definition."""
    dt = 0.001
    for push in (
        Push(force_n=100.0, duration_s=0.1, direction_deg=200.0, start_s=0.5),
        Push(force_n=80.0, duration_s=0.0004, direction_deg=30.0, start_s=0.3002),
        Push(force_n=50.0, duration_s=0.0, direction_deg=0.0, start_s=0.2),
    ):
        for edge in (push.start_s, push.end_s):
            for shift in (-2 * dt, -dt, -0.5 * dt, -2e-9, -5e-10, 0.0, 5e-10, 2e-9, 0.5 * dt, dt):
                for t0 in (edge + shift, edge + shift - dt):
                    t1 = t0 + dt
                    fraction = push.fraction_active_over(t0, t1)
                    expected = _reference_mean_force(push, t0, t1)
                    assert 0.0 <= fraction <= 1.0
                    assert np.array_equal(push.mean_force_over(t0, t1), expected)
                    assert np.array_equal(
                        fraction * push.force_in_world_n if fraction else np.zeros(3), expected
                    )


def test_seeded_boxes_scale_with_the_robot() -> None:
    """The paper's 2-4 kg boxes are for its 56 kg robot: another robot gets masses scaled by its
    mass and launch heights by its CoM height; the paper robot's own sizes change nothing."""
    from reactive_stepping.model.dynamics import robot_sizes
    from reactive_stepping.model.sizes import RobotSizes
    from reactive_stepping.sim.disturbances import seeded_box_throws

    paper = robot_sizes("paper_humanoid")
    assert seeded_box_throws(5, 3, paper) == seeded_box_throws(5, 3)
    half = RobotSizes(paper.mass_kg / 2, paper.com_height_m * 0.75, 0.6, 0.2, 0.2, 0.08)
    for box, base in zip(seeded_box_throws(5, 3, half), seeded_box_throws(5, 3), strict=True):
        assert box.mass_kg == pytest.approx(base.mass_kg / 2)
        assert box.height_m == pytest.approx(base.height_m * 0.75)
        assert (box.speed_mps, box.direction_deg, box.start_s) == (
            base.speed_mps,
            base.direction_deg,
            base.start_s,
        )
