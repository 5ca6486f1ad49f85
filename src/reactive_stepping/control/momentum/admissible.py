"""Stage 1 (paper Sec. II): the admissible momentum rate ḣ_a, closest to ḣ_d that the contacts
can produce.

    min_ρ  ‖W^½ (Φ ρ − ξ_d)‖² + ε ‖ρ‖²    s.t.  ρ ≥ ρ₀,       ξ_d = ḣ_d − [m g; 0],

a bound-constrained least squares over the basis-force weights (:mod:`.contact`), solved by the
same QP solver as stage 2. W weighs the respected momentum (``respected_weight``) far above the
given-up part (1): postural balance keeps l̇ (the body leans), stepping keeps k̇ and the vertical
force l̇_z (the body travels). ḣ_a = Φ ρ + [m g; 0].

Ankle torques. The joints below a supporting leg's knee carry the foot only: their torque is,
up to the foot's own weight and inertia, that of the ground reaction, τ_a ≈ b_a − (J_sᵀ B ρ)_a
(b the bias forces of the joint-space dynamics at the support). A CoP at the edge of a long sole
can ask for more than a weak ankle gives (the G1's 35 N·m ankle pitch reaches the CoP only
0.107 m ahead of the ankle under its weight, its sole's toe is 0.142 m ahead); stage 2 then
cannot realise ḣ_a and the motion tasks pay (the swing foot stops descending). So when the
solution asks more than ``ankle_torque_fraction`` of a limit, stage 1 is solved again with

    b_a − f τ_max ≤ (J_sᵀ B)_a ρ ≤ b_a + f τ_max,

and otherwise stands as solved (a robot with strong ankles never sees the rows).
"""

from __future__ import annotations

import dataclasses
from functools import lru_cache

import numpy as np

from ...model.dynamics import STANDARD_GRAVITY
from ..config import MomentumControllerConfig
from ..inputs import MomentumInputs, RespectedMomentum
from .contact import ContactBasis
from .problem import QuadraticProgram, uniform
from .solver import QPSolver


@lru_cache(maxsize=16)
def respected_weights(respected: RespectedMomentum, weight: float) -> np.ndarray:
    """Diagonal of W over (l̇_x, l̇_y, l̇_z, k̇_x, k̇_y, k̇_z): ``weight`` on the kept components, 1
    on those given up. LINEAR keeps l̇; ANGULAR keeps l̇_z and k̇. (Read-only, made once.)"""
    if respected is RespectedMomentum.LINEAR:
        weights = np.array([weight, weight, weight, 1.0, 1.0, 1.0])
    else:
        weights = np.array([1.0, 1.0, weight, weight, weight, weight])
    weights.flags.writeable = False
    return weights


def gravity_wrench(mass_kg: float) -> np.ndarray:
    """[m g; 0] (6,), g = (0, 0, −9.81)."""
    return np.array([0.0, 0.0, -mass_kg * STANDARD_GRAVITY, 0.0, 0.0, 0.0])


def admissible_momentum_rate(
    basis: ContactBasis,
    inputs: MomentumInputs,
    cfg: MomentumControllerConfig,
    mass_kg: float,
    solver: QPSolver,
    ankle_torques: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray] | None:
    """(ρ, ḣ_a) of stage 1, or None if the solver fails (no support: None).

    ``ankle_torques``: (J_a, b_a, τ_max) of the supporting feet's ankle joints: J_a the ankle
    columns of the stacked support Jacobians (6 n_feet, k), so that τ_a = b_a − J_aᵀ B ρ (see
    the module docstring); or None. The rows J_aᵀ B are formed only when they bind.
    """
    if basis.size == 0:
        return None
    weight_n = mass_kg * STANDARD_GRAVITY
    target = inputs.momentum_rate.copy()
    target[2] += weight_n  # ξ_d = ḣ_d − [m g; 0], g = (0, 0, −9.81)
    weights = respected_weights(inputs.respected, cfg.respected_weight)
    phi = basis.about_com
    weighted = phi.T * weights
    n = basis.size
    hessian = weighted @ phi
    hessian.reshape(-1)[:: n + 1] += cfg.force_regularization  # + ε I
    hessian *= 2.0
    problem = QuadraticProgram(
        hessian=hessian,
        gradient=-2.0 * (weighted @ target),
        constraint_matrix=np.empty((0, n)),
        constraint_lower=np.empty(0),
        constraint_upper=np.empty(0),
        n_eq=0,
        lower_bounds=basis.minimum_weights,
        upper_bounds=uniform(n, np.inf),
    )
    solution = solver.solve(problem)
    if not solution.solved or solution.x is None:
        return None
    rho = solution.x
    if ankle_torques is not None:
        jacobian, bias, limit = ankle_torques
        allowed = cfg.ankle_torque_fraction * limit
        if np.any(np.abs(bias - jacobian.T @ (basis.at_soles @ rho)) > allowed):
            rows = jacobian.T @ basis.at_soles
            limited = solver.solve(
                dataclasses.replace(
                    problem,
                    constraint_matrix=rows,
                    constraint_lower=bias - allowed,
                    constraint_upper=bias + allowed,
                )
            )
            if limited.solved and limited.x is not None:
                rho = limited.x
    rate = phi @ rho
    rate[2] -= weight_n  # ḣ_a = Φ ρ + [m g; 0]
    return rho, rate
