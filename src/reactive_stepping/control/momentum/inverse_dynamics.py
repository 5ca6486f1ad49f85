"""Stage 3: joint torques by inverse dynamics with the QP's contact wrenches.

    τ = S (M v̇ + b − Σ_i J_iᵀ w_i),      w_i = B_i ρ,

S selecting the actuated rows. The unactuated rows of the same expression vanish for a solution of
the QP (:mod:`.limits.floating_base`); their norm is returned as a diagnostic. The torque limits
are constraints of the QP: the clip here only guards against solver tolerance and is reported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...model.dynamics import DynamicsSnapshot

#: Torques beyond their limit by more than this fraction count as saturated (solver tolerance).
SATURATION_TOLERANCE = 1e-6


@dataclass(frozen=True)
class InverseDynamicsResult:
    """Stage-3 result.

    Attributes:
        torques_nm: actuated joint torques, within ±τ_max (nv − 6,).
        unclipped_torques_nm: before the guard clip.
        base_residual: ‖(M v̇ + b − Σ Jᵀ w)[:6]‖, zero for a dynamically consistent pair.
        saturated: whether any torque exceeded its limit beyond solver tolerance.
        torque_ratio: max_j |τ_j| / τ_max,j before the guard clip (≤ 1: within the limits;
            above, the clip took (ratio − 1) τ_max off the largest).
    """

    torques_nm: np.ndarray
    unclipped_torques_nm: np.ndarray
    base_residual: float
    saturated: bool
    torque_ratio: float


def inverse_dynamics(
    dynamics: DynamicsSnapshot,
    joint_accelerations: np.ndarray,
    contact_generalized_force: np.ndarray,
    torque_limits_nm: np.ndarray,
) -> InverseDynamicsResult:
    """τ for v̇ and Σ J_iᵀ w_i (nv,), clipped to ``±torque_limits_nm``."""
    generalized = dynamics.mass_matrix @ joint_accelerations
    generalized += dynamics.nonlinear_effects
    generalized -= contact_generalized_force
    raw = generalized[6:]
    clipped = np.minimum(np.maximum(raw, -torque_limits_nm), torque_limits_nm)
    magnitude = np.abs(raw)
    excess = magnitude - torque_limits_nm * (1.0 + SATURATION_TOLERANCE)
    base = generalized[:6]
    return InverseDynamicsResult(
        torques_nm=clipped,
        unclipped_torques_nm=raw,
        base_residual=math.sqrt(float(base @ base)),
        saturated=bool((excess > 1e-9).any()),
        torque_ratio=float(np.max(magnitude / torque_limits_nm)) if raw.size else 0.0,
    )
