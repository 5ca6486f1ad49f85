"""Supporting feet do not accelerate (paper stage 2): J_s v̇ + J̇_s v = 0 (linear and angular,
LOCAL_WORLD_ALIGNED at each sole origin)."""

from __future__ import annotations

import numpy as np

from ..context import TickContext
from ..problem import Constraint


def constraint(context: TickContext) -> Constraint | None:
    feet = context.inputs.support_feet
    if not feet:
        return None
    rhs = -np.concatenate([context.dynamics.feet[f].bias_acceleration for f in feet])
    return Constraint(
        "support_feet", context.support_jacobian, rhs, rhs, context.variables.acceleration
    )
