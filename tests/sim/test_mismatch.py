"""Model mismatch (sim/mismatch.py): the plant's departures in both engines, sensor noise,
actuation delay, and the checks on the values."""

from __future__ import annotations

import numpy as np
import pytest

from reactive_stepping.errors import InvalidInputError
from reactive_stepping.sim.bullet_backend import BulletSimulation
from reactive_stepping.sim.mismatch import (
    NO_MISMATCH,
    ActuationDelay,
    PlantMismatch,
    SensorNoise,
    mismatch_from_mapping,
    parse_mismatch_options,
)
from reactive_stepping.sim.mujoco_backend import MujocoSimulation


@pytest.mark.parametrize(
    "values",
    [
        {"mass_scale": 0.0},
        {"mass_scale": 3.0},
        {"mass_scale": float("nan")},
        {"mass_scale": True},
        {"mass_scale": "1.1"},
        {"friction": -0.5},
        {"force_noise_n": -1.0},
        {"actuation_delay_s": 1.0},
        {"noise_seed": 1.5},
        {"noise_seed": -1},
    ],
)
def test_values_out_of_range_or_of_the_wrong_type_are_refused(values):
    with pytest.raises(InvalidInputError, match=r"mismatch\.\w+ must be"):
        PlantMismatch(**values)


def test_unknown_keys_and_malformed_options_are_refused():
    with pytest.raises(InvalidInputError, match="unknown keys"):
        mismatch_from_mapping({"mass": 1.1})
    with pytest.raises(InvalidInputError, match="KEY=VALUE"):
        parse_mismatch_options(["mass_scale"])
    with pytest.raises(InvalidInputError, match="must be a number"):
        parse_mismatch_options(["mass_scale=heavy"])
    with pytest.raises(InvalidInputError, match="must be an integer"):
        parse_mismatch_options(["noise_seed=0.5"])


def test_options_parse_into_the_changed_fields():
    m = parse_mismatch_options(["mass_scale=1.1", "friction=0.5", "noise_seed=3"])
    assert m.changed() == {"mass_scale": 1.1, "friction": 0.5, "noise_seed": 3}
    assert NO_MISMATCH.is_none and not m.is_none
    assert not m.noisy and PlantMismatch(force_noise_n=1.0).noisy


@pytest.mark.parametrize("engine", [MujocoSimulation, BulletSimulation])
def test_the_plant_weighs_mass_scale_times_the_description(robot, engine):
    nominal = engine(robot)
    heavy = engine(robot, mismatch=PlantMismatch(mass_scale=1.1))
    try:
        assert heavy.total_mass_kg == pytest.approx(1.1 * nominal.total_mass_kg, rel=1e-9)
        # uniform scaling: the CoM stays where it was
        np.testing.assert_allclose(
            heavy.com_position_in_world_m(), nominal.com_position_in_world_m(), atol=1e-9
        )
    finally:
        for sim in (nominal, heavy):
            getattr(sim, "close", lambda: None)()


def test_mujoco_friction_is_set_on_the_floor_and_the_robot():
    from reactive_stepping.model import load_robot

    sim = MujocoSimulation(load_robot("paper_humanoid"), mismatch=PlantMismatch(friction=0.5))
    model = sim.model
    floor = sim._floor_geom_mask
    robot = sim._robot_geom_mask
    assert np.all(model.geom_friction[floor | robot, 0] == 0.5)


def test_a_heavier_plant_loads_the_soles_with_its_own_weight(robot, pd_hold):
    """Standing still under a PD hold, the soles carry the plant's weight, not the model's."""
    readings = []
    for scale in (1.0, 1.1):
        sim = MujocoSimulation(robot, mismatch=PlantMismatch(mass_scale=scale))
        control = pd_hold(sim)
        state = sim.reset()
        loads = []
        for _ in range(600):
            sim.step(control(state))
            state = sim.read_state()
            loads.append(sum(f.normal_force_n for f in state.feet.values()))
        readings.append(float(np.mean(loads[200:])))
    assert readings[1] / readings[0] == pytest.approx(1.1, rel=0.02)


def test_sensor_noise_is_seeded_and_of_the_stated_size(robot):
    sim = MujocoSimulation(robot)
    state = sim.reset()
    m = PlantMismatch(
        force_noise_n=2.0,
        moment_noise_nm=0.1,
        joint_position_noise_rad=0.001,
        joint_velocity_noise_radps=0.05,
        noise_seed=7,
    )
    first, second = SensorNoise(m), SensorNoise(m)
    draws = [first.measure(state) for _ in range(400)]
    again = [second.measure(state) for _ in range(400)]
    for a, b in zip(draws, again, strict=True):
        np.testing.assert_array_equal(a.joint_positions_rad, b.joint_positions_rad)
    q_error = np.array([d.joint_positions_rad - state.joint_positions_rad for d in draws])
    v_error = np.array([d.joint_velocities_radps - state.joint_velocities_radps for d in draws])
    foot = next(iter(state.feet))
    f_error = np.array(
        [d.feet[foot].force_in_world_n - state.feet[foot].force_in_world_n for d in draws]
    )
    assert q_error.std() == pytest.approx(0.001, rel=0.1)
    assert v_error.std() == pytest.approx(0.05, rel=0.1)
    assert f_error.std() == pytest.approx(2.0, rel=0.15)
    assert abs(q_error.mean()) < 1e-4
    # the true state is left as it was, and the rest of the state is not touched
    assert draws[0].base_position_in_world_m is state.base_position_in_world_m
    assert draws[0].time_s == state.time_s


def test_actuation_delay_applies_each_command_that_many_steps_late():
    delay = ActuationDelay(2)
    commands = [np.full(3, float(k)) for k in range(6)]
    applied = [delay.apply(c)[0] for c in commands]
    assert applied == [0.0, 0.0, 0.0, 1.0, 2.0, 3.0]
    assert ActuationDelay(0).apply(commands[4]) is commands[4]
    assert PlantMismatch(actuation_delay_s=0.002).delay_steps(0.001) == 2
