"""Unilateral, friction-bounded contact (paper stage 1): ρ ≥ ρ₀ ≥ 0.

Every basis force pushes (ρ ≥ 0: each foot's CoP stays inside its inset sole and its force inside
the friction pyramid), and each supporting foot carries at least the minimum normal force
(``momentum.min_normal_force_weights`` × the weight: ρ₀), so
that no supporting sole is planned to unload and tip about an edge."""

from __future__ import annotations

import numpy as np

from ..context import TickContext
from ..problem import Bounds, uniform


def bounds(context: TickContext) -> Bounds | None:
    n = context.variables.n_rho
    if n == 0:
        return None
    forces = context.variables.forces
    return Bounds(
        "contact_forces",
        np.arange(forces.start, forces.stop),
        context.basis.minimum_weights,
        uniform(n, np.inf),
    )
