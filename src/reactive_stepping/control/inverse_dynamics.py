"""Stage 3: joint torques by inverse dynamics with the stage-1 contact wrenches (DESIGN.md §3.3).

    τ = S (M v̇ + b − Σ_i J_iᵀ w_i),

where S selects the actuated rows, J_i is foot i's LOCAL_WORLD_ALIGNED Jacobian at its sole
origin and w_i = [f_i; m_i] its wrench (force, moment about the sole origin, world axes). The
unactuated (floating-base) rows of the same expression vanish when v̇ and the wrenches are
consistent; their norm is returned as a diagnostic. Torques are clipped to the motor limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import jit
from ..model.dynamics import DynamicsSnapshot
from . import kernels
from .contact_wrench import FootReaction


@dataclass(frozen=True)
class InverseDynamicsResult:
    """Stage-3 result.

    Attributes:
        torques_nm: actuated joint torques after clipping (nv − 6,).
        unclipped_torques_nm: before clipping.
        base_residual: ‖(M v̇ + b − Σ Jᵀ w)[:6]‖, zero for a dynamically consistent pair.
        saturated: whether any torque hit its limit.
    """

    torques_nm: np.ndarray
    unclipped_torques_nm: np.ndarray
    base_residual: float
    saturated: bool


def inverse_dynamics(
    dynamics: DynamicsSnapshot,
    joint_accelerations: np.ndarray,
    reactions: dict[str, FootReaction],
    torque_limits_nm: np.ndarray,
) -> InverseDynamicsResult:
    """τ for the given v̇ and contact reactions, clipped to ``±torque_limits_nm``."""
    contact_force = np.zeros(dynamics.v.shape[0])
    for name, reaction in reactions.items():
        contact_force += dynamics.feet[name].jacobian.T @ reaction.wrench
    return inverse_dynamics_from_contact_force(
        dynamics, joint_accelerations, contact_force, torque_limits_nm
    )


def inverse_dynamics_from_contact_force(
    dynamics: DynamicsSnapshot,
    joint_accelerations: np.ndarray,
    contact_generalized_force: np.ndarray,
    torque_limits_nm: np.ndarray,
) -> InverseDynamicsResult:
    """:func:`inverse_dynamics` with Σ_i J_iᵀ w_i (nv,) already summed (stage 2 has it)."""
    if _USE_KERNELS:
        clipped, raw, base_residual, saturated = kernels.k_inverse_dynamics(
            dynamics.mass_matrix,
            joint_accelerations,
            dynamics.nonlinear_effects,
            contact_generalized_force,
            torque_limits_nm,
        )
        return InverseDynamicsResult(clipped, raw, base_residual, saturated)
    generalized = (
        dynamics.mass_matrix @ joint_accelerations
        + dynamics.nonlinear_effects
        - contact_generalized_force
    )
    raw = generalized[6:]
    clipped = np.minimum(np.maximum(raw, -torque_limits_nm), torque_limits_nm)
    base = generalized[:6]
    return InverseDynamicsResult(
        torques_nm=clipped,
        unclipped_torques_nm=raw,
        base_residual=math.sqrt(float(base @ base)),
        saturated=bool((clipped != raw).any()),
    )


#: Whether stage 3 runs its compiled kernels (:mod:`.kernels`; ``REACTIVE_STEPPING_JIT=0``: the
#: NumPy code).
_USE_KERNELS = jit.ENABLED
