"""Upper-body task (paper stage 2): θ̈^u = θ̈_d^u, the paper's input (the upper body holds its
default pose: θ̈_d^u = K_p (θ₀ − θ) − K_d θ̇, set by :mod:`...behaviors.upper_body`)."""

from __future__ import annotations

import numpy as np

from ..context import TickContext
from ..problem import Objective, uniform


def objective(context: TickContext) -> Objective | None:
    indices = context.robot.upper_body_indices
    if indices.size == 0:
        return None
    return Objective(
        "upper_body",
        None,  # θ̈^u itself
        np.asarray(context.inputs.upper_body_accelerations_radps2, dtype=float),
        uniform(indices.size, context.config.upper_body_weight),
        indices,
    )
