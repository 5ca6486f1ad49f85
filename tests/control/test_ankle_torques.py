"""Stage 1 within the ankles' torque limits (control/momentum/admissible.py), on the G1 whose
35 N·m ankle pitch cannot hold the CoP at its sole's toe under its weight.

Skipped without example-robot-data (the extra ``robots``).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from reactive_stepping.control.config import MomentumControllerConfig
from reactive_stepping.control.inputs import MomentumInputs, RespectedMomentum
from reactive_stepping.control.momentum import MomentumController
from reactive_stepping.errors import RobotDescriptionError
from reactive_stepping.model import RobotModel, load_robot
from reactive_stepping.model.packages import package_directory

try:
    package_directory("example-robot-data")
except RobotDescriptionError:
    pytest.skip("example-robot-data is not installed (extra 'robots')", allow_module_level=True)


def _toe_demand(model: RobotModel) -> tuple[MomentumInputs, np.ndarray]:
    """On the left foot, the whole weight with its CoP 0.1 m ahead of the sole's centre (near
    the toe, 0.104 m ahead): k̇ = (p − r) × f for f = (0, 0, m g) and p − r = (0.1, y_left, ·)."""
    weight = model.mass_kg * 9.81
    dynamics = model.compute(model.standing_configuration(), np.zeros(model.nv))
    offset = dynamics.feet["left"].position_in_world_m - dynamics.com_position_in_world_m
    inputs = MomentumInputs(
        linear_momentum_rate_n=np.zeros(3),
        angular_momentum_rate_nm=np.array([offset[1] * weight, -(offset[0] + 0.1) * weight, 0.0]),
        upper_body_accelerations_radps2=np.zeros(len(model.description.upper_body_joints)),
        support_feet=("left",),
        swing=None,
        respected=RespectedMomentum.ANGULAR,
    )
    return inputs, model.velocity_indices(("left_ankle_pitch_joint", "left_ankle_roll_joint"))


def _ankle_torques(controller: MomentumController, model: RobotModel) -> np.ndarray:
    inputs, ankles = _toe_demand(model)
    dynamics = model.compute(model.standing_configuration(), np.zeros(model.nv))
    context = controller.context(dynamics, inputs)
    assert context.admissible is not None
    rho = context.admissible[0]
    generalized = context.generalized_contact_force @ rho
    return dynamics.nonlinear_effects[ankles] - generalized[ankles]


def test_stage_one_keeps_the_ankle_torques_within_their_share_of_the_limits() -> None:
    model = RobotModel(load_robot("g1"))
    limit = model.torque_limits_nm[
        model.velocity_indices(("left_ankle_pitch_joint", "left_ankle_roll_joint")) - 6
    ]
    cfg = MomentumControllerConfig()
    within = _ankle_torques(MomentumController(model, cfg), model)
    assert np.all(np.abs(within) <= cfg.ankle_torque_fraction * limit + 1e-6)
    # Without the rows (a share that never binds) the same demand overloads the ankle pitch.
    unlimited = dataclasses.replace(cfg, ankle_torque_fraction=1e9)
    beyond = _ankle_torques(MomentumController(model, unlimited), model)
    assert abs(beyond[0]) > limit[0]
