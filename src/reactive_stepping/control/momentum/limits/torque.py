"""Motor torque limits inside the optimisation: −τ_max ≤ S (M v̇ + b − J_sᵀ B ρ) ≤ τ_max.

Stage 3's torques are linear in x = [v̇; ρ], so the motion planned is one the motors can make
(clipping after the fact would change the motion)."""

from __future__ import annotations

from ..context import TickContext
from ..problem import Constraint


def constraint(context: TickContext) -> Constraint:
    """Rows scaled by 1/τ_max: −1 ≤ τ_j / τ_max,j ≤ 1 (a slack, if softened, is dimensionless)."""
    rows, bias = context.scaled_torque_rows
    return Constraint("torque", rows, -1.0 - bias, 1.0 - bias)
