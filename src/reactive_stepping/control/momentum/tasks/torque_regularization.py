"""Torque regularisation: ‖τ / τ_max‖², τ = S (M v̇ + b − J_sᵀ B ρ) (stage 3 as rows over x).

It keeps the torques of light links (neck, clavicles, wrists) small relative to their motors
when the momentum task could be met by whipping them; the hard bound is
:mod:`..limits.torque`.
"""

from __future__ import annotations

from ..context import TickContext
from ..problem import Objective, uniform


def objective(context: TickContext) -> Objective | None:
    weight = context.config.torque_weight
    if weight <= 0.0:
        return None
    rows, bias = context.scaled_torque_rows
    return Objective("torque_regularization", rows, -bias, uniform(bias.size, weight))
