"""The whole-body QP as data: objectives and constraints over one decision vector, assembled.

The decision vector is ``x = [v̇; ρ]`` (:class:`Variables`): the generalised acceleration (nv)
and the weights of the friction-pyramid basis forces of the supporting feet (n_ρ ≥ 0). A task
returns an :class:`Objective`, a weighted least squares ``‖diag(√w) (A x − b)‖²``; a limit returns
a :class:`Constraint`, ``lower ≤ A x ≤ upper`` (an equality when ``lower == upper``) or, for rows
that select single variables, bounds. :func:`assemble` sums them into

    min ½ xᵀ H x + gᵀ x   s.t.  A_eq x = b_eq,  l ≤ C x ≤ u,  lb ≤ x ≤ ub,

with H = 2 Σ Aᵀ W A + 2 ε I and g = −2 Σ Aᵀ W b; building is kept apart from solving
(:mod:`.solver`), as in qpsolvers.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Variables:
    """Layout of x = [v̇ (nv); ρ (n_rho)]."""

    nv: int
    n_rho: int

    @property
    def size(self) -> int:
        return self.nv + self.n_rho

    @property
    def acceleration(self) -> slice:
        """v̇ in x."""
        return slice(0, self.nv)

    @property
    def joint_acceleration(self) -> slice:
        """θ̈ (the actuated part of v̇) in x."""
        return slice(6, self.nv)

    @property
    def forces(self) -> slice:
        """ρ in x."""
        return slice(self.nv, self.nv + self.n_rho)

    def on_acceleration(self, matrix: np.ndarray) -> np.ndarray:
        """A matrix over v̇ (rows, nv) widened to x (zero columns for ρ)."""
        out = np.zeros((matrix.shape[0], self.size))
        out[:, : self.nv] = matrix
        return out

    def on_forces(self, matrix: np.ndarray) -> np.ndarray:
        """A matrix over ρ (rows, n_rho) widened to x."""
        out = np.zeros((matrix.shape[0], self.size))
        out[:, self.nv :] = matrix
        return out


@dataclass(frozen=True)
class Objective:
    """‖diag(√weights) (matrix x − target)‖²; ``weights`` per row (≥ 0)."""

    name: str
    matrix: np.ndarray
    target: np.ndarray
    weights: np.ndarray

    def cost(self, x: np.ndarray) -> float:
        """The objective's value at x."""
        r = self.matrix @ x - self.target
        return float(r @ (self.weights * r))


@dataclass(frozen=True)
class Constraint:
    """lower ≤ matrix x ≤ upper (equality where lower == upper)."""

    name: str
    matrix: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    @property
    def is_equality(self) -> bool:
        return bool(np.array_equal(self.lower, self.upper))

    def violation(self, x: np.ndarray) -> float:
        """Largest violation at x (0 if satisfied)."""
        y = self.matrix @ x
        return float(max(np.max(self.lower - y, initial=0.0), np.max(y - self.upper, initial=0.0)))


@dataclass(frozen=True)
class Bounds:
    """lower ≤ x[indices] ≤ upper, per variable."""

    name: str
    indices: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


@dataclass(frozen=True)
class QuadraticProgram:
    """min ½ xᵀ H x + gᵀ x s.t. A_eq x = b_eq, l ≤ C x ≤ u, lb ≤ x ≤ ub."""

    hessian: np.ndarray
    gradient: np.ndarray
    eq_matrix: np.ndarray
    eq_vector: np.ndarray
    ineq_matrix: np.ndarray
    ineq_lower: np.ndarray
    ineq_upper: np.ndarray
    lower_bounds: np.ndarray
    upper_bounds: np.ndarray
    ineq_names: tuple[tuple[str, int], ...] = ()


def soften(
    limit: Constraint | Bounds, n: int, weight: float
) -> tuple[Constraint, Bounds, Objective]:
    """A limit made soft with slack variables s ≥ 0 appended after the n variables:

        lower − s ≤ A x ≤ upper + s,     cost weight ‖s‖²

    (A x = x[indices] for bounds): a problem that the limit would make infeasible then violates
    it as little as the weight allows. Returns the rows over [x; s], s ≥ 0 and the slack cost."""
    if isinstance(limit, Bounds):
        matrix = np.zeros((limit.indices.size, n))
        matrix[np.arange(limit.indices.size), limit.indices] = 1.0
    else:
        matrix = np.hstack(
            [limit.matrix, np.zeros((limit.matrix.shape[0], n - limit.matrix.shape[1]))]
        )
    k = matrix.shape[0]
    inf = np.full(k, np.inf)
    lower_rows = np.hstack([matrix, np.eye(k)])
    upper_rows = np.hstack([matrix, -np.eye(k)])
    constraint = Constraint(
        f"{limit.name} (soft)",
        np.vstack([lower_rows, upper_rows]),
        np.concatenate([limit.lower, -inf]),
        np.concatenate([inf, limit.upper]),
    )
    slack_bounds = Bounds(f"{limit.name} slack", np.arange(n, n + k), np.zeros(k), inf)
    cost_rows = np.zeros((k, n + k))
    cost_rows[:, n:] = np.eye(k)
    cost = Objective(f"{limit.name} slack", cost_rows, np.zeros(k), np.full(k, weight))
    return constraint, slack_bounds, cost


def assemble(
    n: int,
    objectives: Iterable[Objective],
    constraints: Iterable[Constraint],
    bounds: Iterable[Bounds],
    regularization: float,
) -> QuadraticProgram:
    """Sum the objectives into (H, g) and stack the constraints and bounds. Matrices narrower
    than n act on the first variables (the rest, e.g. slack variables, get zero columns)."""
    hessian = np.eye(n) * (2.0 * regularization)
    gradient = np.zeros(n)
    for objective in objectives:
        k = objective.matrix.shape[1]
        weighted = objective.matrix.T * objective.weights
        hessian[:k, :k] += 2.0 * (weighted @ objective.matrix)
        gradient[:k] -= 2.0 * (weighted @ objective.target)
    eq_rows, eq_values, in_rows, in_lower, in_upper = [], [], [], [], []
    names: list[tuple[str, int]] = []
    for constraint in constraints:
        matrix = constraint.matrix
        if matrix.shape[1] < n:
            matrix = np.hstack([matrix, np.zeros((matrix.shape[0], n - matrix.shape[1]))])
        if constraint.is_equality:
            eq_rows.append(matrix)
            eq_values.append(constraint.lower)
        else:
            in_rows.append(matrix)
            in_lower.append(constraint.lower)
            in_upper.append(constraint.upper)
            names.append((constraint.name, constraint.matrix.shape[0]))
    lower = np.full(n, -np.inf)
    upper = np.full(n, np.inf)
    for bound in bounds:
        lower[bound.indices] = np.maximum(lower[bound.indices], bound.lower)
        upper[bound.indices] = np.minimum(upper[bound.indices], bound.upper)
    return QuadraticProgram(
        hessian=hessian,
        gradient=gradient,
        eq_matrix=np.concatenate(eq_rows) if eq_rows else np.zeros((0, n)),
        eq_vector=np.concatenate(eq_values) if eq_values else np.zeros(0),
        ineq_matrix=np.concatenate(in_rows) if in_rows else np.zeros((0, n)),
        ineq_lower=np.concatenate(in_lower) if in_lower else np.zeros(0),
        ineq_upper=np.concatenate(in_upper) if in_upper else np.zeros(0),
        lower_bounds=lower,
        upper_bounds=upper,
        ineq_names=tuple(names),
    )
