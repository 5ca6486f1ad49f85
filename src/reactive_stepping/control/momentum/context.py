"""What every task and limit of one tick reads: the state, the inputs, the variable layout."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ...model.dynamics import DynamicsSnapshot, RobotModel
from ..config import MomentumControllerConfig
from ..inputs import MomentumInputs
from .contact import ContactBasis
from .problem import Variables


@dataclass(frozen=True)
class RobotConstants:
    """Per robot, what the tasks and limits need that never changes.

    Attributes:
        upper_body_indices: indices in v of the upper-body joints.
        default_joint_positions_rad: the standing pose θ₀ (nv − 6,).
        torque_limits_nm: τ_max (nv − 6,).
        joint_lower_rad, joint_upper_rad: the position range the QP keeps the joints in
            (nv − 6,): the stops, and for each knee straight (0) on the side away from its
            standing bend (:func:`knee_ranges`).
        joint_velocity_limits_radps: |θ̇| limits (nv − 6,), inf where none.
        joint_indices: indices in v (and x) of the actuated joints, 6 … nv − 1.
        velocity_limited: (nv − 6,) whether each joint has a velocity limit.
        inverse_torque_limits: 1 / τ_max (nv − 6,).
        ankle_indices: per foot, the indices in v of its leg's joints below the knee (empty
            where the description names no knee).
        natural_frequency_radps: the robot's ω = √(g / z₀), the unit of the task gains
            (``_omega2``: × ω², ``_omega``: × ω; control/config.py).
        gravity_mps2: |g|, the unit of ``_g`` accelerations.
    """

    upper_body_indices: np.ndarray
    default_joint_positions_rad: np.ndarray
    torque_limits_nm: np.ndarray
    joint_lower_rad: np.ndarray
    joint_upper_rad: np.ndarray
    joint_velocity_limits_radps: np.ndarray
    joint_indices: np.ndarray
    velocity_limited: np.ndarray
    inverse_torque_limits: np.ndarray
    ankle_indices: dict[str, np.ndarray]
    natural_frequency_radps: float
    gravity_mps2: float

    @classmethod
    def of(cls, model: RobotModel) -> RobotConstants:
        lower, upper = knee_ranges(model)
        return cls(
            upper_body_indices=model.velocity_indices(model.description.upper_body_joints),
            default_joint_positions_rad=model.default_joint_positions(),
            torque_limits_nm=model.torque_limits_nm,
            joint_lower_rad=lower,
            joint_upper_rad=upper,
            joint_velocity_limits_radps=model.joint_velocity_limits_radps,
            joint_indices=np.arange(6, model.nv),
            velocity_limited=np.isfinite(model.joint_velocity_limits_radps),
            inverse_torque_limits=1.0 / model.torque_limits_nm,
            ankle_indices={
                foot.name: model.velocity_indices(
                    ()
                    if foot.knee_joint is None
                    else foot.leg_joints[foot.leg_joints.index(foot.knee_joint) + 1 :]
                )
                for foot in model.description.feet
            },
            natural_frequency_radps=model.sizes.natural_frequency_radps,
            gravity_mps2=model.sizes.gravity_mps2,
        )


def knee_ranges(model: RobotModel) -> tuple[np.ndarray, np.ndarray]:
    """The joint stops (lower, upper), with each named knee kept on its flexed side of straight.

    A knee that can pass straight (the G1's stops at −0.087 rad) has a second, hyperextended
    branch. There, bending it back toward the standing pose first *raises* the hip, which the
    momentum task's CoM height forbids; with the pelvis task asking for an upright pelvis that
    only a bent knee allows, the knee stays at its stop and the robot rests with the pelvis
    tilted (G1, 25 N × 0.5 s forward: pelvis 23° back at 6 s). Straight itself is only
    singular: the knee's first-order effect on the hip height vanishes there, so the QP can
    still bend it. The knee is straight at θ = 0 (the description's convention) and flexes
    toward the sign of its standing angle.
    """
    lower, upper = (limit.copy() for limit in model.joint_position_limits_rad)
    standing = model.default_joint_positions()
    for foot in model.description.feet:
        if foot.knee_joint is None:
            continue
        k = model.joint_velocity_index(foot.knee_joint) - 6
        if standing[k] > 0.0:
            lower[k] = max(lower[k], 0.0)
        elif standing[k] < 0.0:
            upper[k] = min(upper[k], 0.0)
    return lower, upper


@dataclass(frozen=True)
class TickContext:
    """One tick of the whole-body QP: x = [v̇; ρ] (see :mod:`.problem`)."""

    dynamics: DynamicsSnapshot
    inputs: MomentumInputs
    config: MomentumControllerConfig
    robot: RobotConstants
    variables: Variables
    basis: ContactBasis
    #: m per joint (nv − 6,), the joint-position limit's margins (limits/joint_position.py).
    joint_margins_rad: np.ndarray
    #: stage 1's (ρ, ḣ_a), None without support (or if stage 1 failed).
    admissible: tuple[np.ndarray, np.ndarray] | None = None
    #: b (nv − 6,): how far the joints' realised accelerations have run from the planned ones
    #: lately (control/acceleration_bias.py), or None: the joint-position limit plans θ̈ + b.
    joint_acceleration_bias: np.ndarray | None = None

    @property
    def joint_positions_rad(self) -> np.ndarray:
        """θ (nv − 6,): q after the free flyer's 7 coordinates."""
        return self.dynamics.q[7:]

    @property
    def joint_velocities_radps(self) -> np.ndarray:
        """θ̇ (nv − 6,)."""
        return self.dynamics.v[6:]

    @cached_property
    def support_jacobian(self) -> np.ndarray:
        """J_s (6 n_feet, nv): the supporting soles' LOCAL_WORLD_ALIGNED Jacobians stacked."""
        feet = self.inputs.support_feet
        if not feet:
            return np.zeros((0, self.variables.nv))
        return np.concatenate([self.dynamics.feet[f].jacobian for f in feet])

    @cached_property
    def generalized_contact_force(self) -> np.ndarray:
        """J_sᵀ B (nv, n_ρ): the generalised force of the basis forces, Σ J_iᵀ w_i = J_sᵀ B ρ."""
        if not self.inputs.support_feet:
            return np.zeros((self.variables.nv, 0))
        return self.support_jacobian.T @ self.basis.at_soles

    @cached_property
    def dynamics_rows(self) -> np.ndarray:
        """[M, −J_sᵀ B] (nv, n): M v̇ + b − J_sᵀ B ρ = [0; τ] as rows over x."""
        nv = self.variables.nv
        rows = np.empty((nv, self.variables.size))
        rows[:, :nv] = self.dynamics.mass_matrix
        np.negative(self.generalized_contact_force, out=rows[:, nv:])
        return rows

    @cached_property
    def scaled_torque_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """(rows, bias) of τ / τ_max = rows x + bias: S [M, −J_sᵀ B] and S b scaled by 1/τ_max
        (the torque limit and the torque regularisation read the same rows)."""
        scale = self.robot.inverse_torque_limits
        rows = self.dynamics_rows[6:] * scale[:, None]
        return rows, self.dynamics.nonlinear_effects[6:] * scale
