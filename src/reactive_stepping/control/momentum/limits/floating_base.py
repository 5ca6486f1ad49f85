"""The floating base is unactuated: the first six rows of the dynamics carry no torque,

    M_b v̇ + b_b = (J_sᵀ B ρ)_b,

i.e. the Newton-Euler equation of the whole body: A_G v̇ + Ȧ_G v = Φ ρ + [m g; 0]. It couples the
contact wrenches (stage 1) and the motion (stage 2) in one problem, so the torques of stage 3 are
exactly consistent with both; the momentum rate realised is admissible by construction.
"""

from __future__ import annotations

from ..context import TickContext
from ..problem import Constraint


def constraint(context: TickContext) -> Constraint:
    rhs = -context.dynamics.nonlinear_effects[:6]
    return Constraint("floating_base", context.dynamics_rows[:6], rhs, rhs)
