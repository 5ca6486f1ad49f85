"""Stage 1 (paper Sec. II): the admissible momentum rate ḣ_a, closest to ḣ_d that the contacts
can produce.

    min_ρ  ‖W^½ (Φ ρ − ξ_d)‖² + ε ‖ρ‖²    s.t.  ρ ≥ ρ₀,       ξ_d = ḣ_d − [m g; 0],

a bound-constrained least squares over the basis-force weights (:mod:`.contact`), solved by the
same QP solver as stage 2. W weighs the respected momentum (``respected_weight``) far above the
given-up part (1): postural balance keeps l̇ (the body leans), stepping keeps k̇ and the vertical
force l̇_z (the body travels). ḣ_a = Φ ρ + [m g; 0].
"""

from __future__ import annotations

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
) -> tuple[np.ndarray, np.ndarray] | None:
    """(ρ, ḣ_a) of stage 1, or None if the solver fails (no support: None)."""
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
    rate = phi @ rho
    rate[2] -= weight_n  # ḣ_a = Φ ρ + [m g; 0]
    return rho, rate
