"""A diverged simulation is an error, never a result (issue 15): the closed loop's check on every
state, and the controller configuration's ranges."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from reactive_stepping.config import apply_overrides
from reactive_stepping.control.config import ControllerConfig, validate_config
from reactive_stepping.errors import InvalidInputError, SimulationDivergedError
from reactive_stepping.experiments.closed_loop import check_diverged
from reactive_stepping.model.state import RobotState


def _state(**changes: object) -> RobotState:
    state = RobotState(
        time_s=1.0,
        base_position_in_world_m=np.array([0.1, 0.0, 0.8]),
        base_orientation_xyzw=np.array([0.0, 0.0, 0.0, 1.0]),
        base_linear_velocity_in_world_mps=np.array([1.5, 0.0, 0.0]),
        base_angular_velocity_in_base_radps=np.zeros(3),
        joint_positions_rad=np.zeros(4),
        joint_velocities_radps=np.full(4, 3.0),
        feet={},
    )
    return replace(state, **changes)  # type: ignore[arg-type]


def test_a_plausible_state_passes() -> None:
    check_diverged(_state(), 0.999, np.zeros(2))


@pytest.mark.parametrize(
    ("changes", "previous", "words"),
    [
        ({"base_position_in_world_m": np.array([0.0, math.nan, 0.8])}, 0.999, "non-finite"),
        ({"time_s": 0.001}, 0.999, "time went back"),
        ({"base_linear_velocity_in_world_mps": np.array([80.0, 0.0, 0.0])}, 0.999, "speed"),
        ({"base_angular_velocity_in_base_radps": np.array([0.0, 500.0, 0.0])}, 0.999, "angular"),
        ({"joint_velocities_radps": np.array([0.0, 1e4, 0.0, 0.0])}, 0.999, "joint speed"),
        ({"base_position_in_world_m": np.array([17.0e3, 0.0, 0.8])}, 0.999, "pelvis at"),
    ],
)
def test_impossible_states_are_divergence(
    changes: dict[str, object], previous: float, words: str
) -> None:
    with pytest.raises(SimulationDivergedError, match=words):
        check_diverged(_state(**changes), previous, np.zeros(2))


def test_the_default_configuration_is_valid() -> None:
    validate_config(ControllerConfig())


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("stepping.alpha_stance_widths", -1.0),
        ("stepping.alpha_stance_widths", 1e6),
        ("momentum.swing_kp_omega2", -2500.0),
        ("momentum.friction_margin", 1.5),
        ("stepping.lift_polygon_scale", 0.0),
        ("postural.com_stiffness_omega2", (40.0, -1.0, 40.0)),
        ("indicators.target.angular_omega", -25.0),
    ],
)
def test_gains_of_the_wrong_sign_or_size_are_refused(key: str, value: object) -> None:
    config = apply_overrides(ControllerConfig(), {key: value})
    with pytest.raises(InvalidInputError, match=key.split(".")[-1]):
        validate_config(config)


def _diverging_after(time_s: float):
    """A check_diverged that also calls every state from ``time_s`` on a divergence."""

    def check(state, previous_time_s, start_xy):
        check_diverged(state, previous_time_s, start_xy)
        if float(state.time_s) >= time_s:
            raise SimulationDivergedError(f"the simulation diverged at t = {state.time_s:.3f} s")

    return check


def test_a_divergence_after_a_fall_ends_the_run_as_fallen(monkeypatch) -> None:
    """The fall, detected on valid states, is the result; what the engine does with the robot on
    the floor afterwards (Bullet can blow up there) is not simulated on. Before a fall a
    divergence is an error."""
    from reactive_stepping.experiments import closed_loop
    from reactive_stepping.experiments.scenario import Scenario
    from reactive_stepping.sim.disturbances import Push

    scenario = Scenario(controller="postural", sim_time_s=3.0, pushes=(Push(170.0, 0.5, 0.0, 0.5),))
    plain = closed_loop.run_scenario(scenario)
    assert plain.fell and plain.fall_time_s is not None
    monkeypatch.setattr(closed_loop, "check_diverged", _diverging_after(plain.fall_time_s + 0.1))
    cut = closed_loop.run_scenario(scenario)
    assert cut.fell and cut.fall_time_s == plain.fall_time_s
    assert cut.log.time_s[-1] < plain.fall_time_s + 0.1 <= plain.log.time_s[-1]
    monkeypatch.setattr(closed_loop, "check_diverged", _diverging_after(0.2))
    with pytest.raises(SimulationDivergedError):
        closed_loop.run_scenario(scenario)
