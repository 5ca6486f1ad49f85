"""Shared fixtures of the sim tests: the paper humanoid and a joint-space PD standing controller."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import pytest

from reactive_stepping.model import RobotDescription, load_robot
from reactive_stepping.model.state import RobotState
from reactive_stepping.sim.mujoco_backend import MujocoSimulation

Controller = Callable[[RobotState], np.ndarray]


@pytest.fixture(scope="session")
def robot() -> RobotDescription:
    return load_robot("paper_humanoid")


def make_pd_hold(sim: MujocoSimulation) -> Controller:
    """Hold the default pose: stiff joint PD plus MuJoCo's bias forces (gravity, Coriolis).

    ``qfrc_bias`` at the joints compensates gravity as if the base were held; the PD makes up
    the rest. Gains scale with each joint's torque limit.
    """
    description = sim.description
    names = description.joint_names
    q_ref = np.array([description.default_pose_rad.get(n, 0.0) for n in names])
    dofs = np.array([sim.joint_dof_address[n] for n in names])
    limits = np.array([description.torque_limits_nm[n] for n in names])
    kp = 5.0 * limits
    kd = 0.2 * np.sqrt(kp)

    def control(state: RobotState) -> np.ndarray:
        error = q_ref - state.joint_positions_rad
        return kp * error - kd * state.joint_velocities_radps + sim.data.qfrc_bias[dofs]

    return control


def run(
    sim: MujocoSimulation,
    controller: Controller,
    duration_s: float,
    each_step: Callable[[MujocoSimulation], None] | None = None,
) -> RobotState:
    """Close the loop for ``duration_s`` of sim time; returns the last state."""
    state = sim.read_state()
    for _ in range(round(duration_s / sim.timestep_s)):
        sim.step(controller(state))
        state = sim.read_state()
        if each_step is not None:
            each_step(sim)
    return state


@pytest.fixture(scope="session")
def pd_hold() -> Callable[[MujocoSimulation], Controller]:
    """Factory of PD standing controllers (see :func:`make_pd_hold`)."""
    return make_pd_hold


@pytest.fixture(scope="session")
def closed_loop() -> Callable[..., RobotState]:
    """The closed-loop runner (see :func:`run`)."""
    return run


def crossed_legs_state(sim: MujocoSimulation, lift_m: float) -> RobotState:
    """The standing state with both hips rolled inward (the legs cross), lifted by ``lift_m``."""
    state = sim.reset()
    crossed = state.joint_positions_rad.copy()
    names = list(sim.description.joint_names)
    crossed[names.index("left_hip_roll")] = -0.2
    crossed[names.index("right_hip_roll")] = 0.2
    return dataclasses.replace(
        state,
        base_position_in_world_m=state.base_position_in_world_m + np.array([0.0, 0.0, lift_m]),
        joint_positions_rad=crossed,
    )


@pytest.fixture(scope="session")
def crossed_legs() -> Callable[[MujocoSimulation, float], RobotState]:
    """Factory of crossed-legs states (see :func:`crossed_legs_state`)."""
    return crossed_legs_state
