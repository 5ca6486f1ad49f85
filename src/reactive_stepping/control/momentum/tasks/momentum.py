"""Momentum task (paper stage 2's first objective): the motion realises the admissible momentum
rate ḣ_a of stage 1 (:mod:`..admissible`).

    ‖W₂^½ (Φ ρ + [m g; 0] − ḣ_a)‖²

The floating-base rows of the dynamics (a hard constraint, :mod:`..limits.floating_base`) make
Φ ρ + [m g; 0] = A_G v̇ + Ȧ_G v: this is the momentum rate of the motion itself, and the contact
forces ρ are re-fitted to it, so stage 3 stays consistent. W₂ (per N², (N·m)²) is
``realize_weights_linear`` when the linear momentum is respected (postural balance) and
``realize_weights_angular`` when the angular one is (stepping): rows weighted far above the
motion tasks are, in effect, the paper's hard constraint; rows of weight near the tasks' let
the trunk take the reaction of a swing leg, or the posture tasks bring the trunk back upright.
"""

from __future__ import annotations

import numpy as np

from ...inputs import RespectedMomentum
from ..admissible import gravity_wrench
from ..context import TickContext
from ..problem import Objective


def objective(context: TickContext) -> Objective | None:
    cfg = context.config
    if context.admissible is None:
        return None
    weights = np.asarray(
        cfg.realize_weights_linear
        if context.inputs.respected is RespectedMomentum.LINEAR
        else cfg.realize_weights_angular,
        dtype=float,
    )
    target = context.admissible[1] - gravity_wrench(context.dynamics.mass_kg)
    return Objective("momentum", context.basis.about_com, target, weights, context.variables.forces)
