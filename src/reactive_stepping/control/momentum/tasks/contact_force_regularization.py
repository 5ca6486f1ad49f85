"""Contact-force regularisation: ε ‖ρ‖² (per N²). It spreads each foot's load over its corners,
keeping the CoPs off the sole edges, and makes the QP strictly convex in ρ."""

from __future__ import annotations

import numpy as np

from ..context import TickContext
from ..problem import Objective, uniform


def objective(context: TickContext) -> Objective | None:
    n = context.variables.n_rho
    if n == 0:
        return None
    return Objective(
        "contact_force_regularization",
        None,  # ρ itself
        np.zeros(n),
        uniform(n, context.config.force_regularization),
        context.variables.forces,
    )
