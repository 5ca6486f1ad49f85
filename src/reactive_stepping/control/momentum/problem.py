"""The whole-body QP as data: objectives and constraints over one decision vector, assembled.

The decision vector is ``x = [v̇; ρ]`` (:class:`Variables`): the generalised acceleration (nv)
and the weights of the friction-pyramid basis forces of the supporting feet (n_ρ ≥ 0). A task
returns an :class:`Objective`, a weighted least squares ``‖diag(√w) (A x − b)‖²``; a limit returns
a :class:`Constraint`, ``lower ≤ A x ≤ upper`` (an equality when ``lower == upper``) or, for rows
that select single variables, bounds. Each hands over only its block: A over the variables it
acts on (``columns``), or no matrix at all for a task on the variables themselves (A = I).
:func:`assemble` sums them into

    min ½ xᵀ H x + gᵀ x   s.t.  A_eq x = b_eq,  l ≤ C x ≤ u,  lb ≤ x ≤ ub,

with H = 2 Σ Aᵀ W A + 2 ε I and g = −2 Σ Aᵀ W b; building is kept apart from solving
(:mod:`.solver`), as in qpsolvers.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np


@lru_cache(maxsize=256)
def uniform(size: int, value: float) -> np.ndarray:
    """A read-only vector of ``size`` times ``value`` (a task's weights, an infinite bound),
    made once per size and value."""
    vector = np.full(size, value)
    vector.flags.writeable = False
    return vector


#: Where an objective's or a constraint's matrix acts: a slice of x or an index array; None
#: means the first ``matrix.shape[1]`` variables.
Columns = slice | np.ndarray | None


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


def _widen(matrix: np.ndarray | None, rows: int, columns: Columns, n: int) -> np.ndarray:
    """A block over x[columns] (None: the identity) as a matrix over all n variables."""
    out = np.zeros((rows, n))
    block = np.eye(rows) if matrix is None else matrix
    if columns is None:
        out[:, : block.shape[1]] = block
    else:
        out[:, columns] = block
    return out


@dataclass(frozen=True)
class Objective:
    """‖diag(√weights) (A x[columns] − target)‖²; ``weights`` per row (≥ 0).

    ``matrix`` is A over the variables ``columns`` only (a slice of x or an index array; None:
    the first ``matrix.shape[1]`` variables), so that a task over v̇ or ρ alone hands over its
    own block. ``matrix`` None means A = I: the task asks the variables ``columns`` themselves
    to be ``target`` (a posture-like selection; summed into the Hessian's diagonal)."""

    name: str
    matrix: np.ndarray | None
    target: np.ndarray
    weights: np.ndarray
    columns: Columns = None

    def dense(self, n: int) -> np.ndarray:
        """A as a matrix over all n variables."""
        return _widen(self.matrix, self.target.shape[0], self.columns, n)

    def cost(self, x: np.ndarray) -> float:
        """The objective's value at x."""
        r = self.dense(x.shape[0]) @ x - self.target
        return float(r @ (self.weights * r))


@dataclass(frozen=True)
class Constraint:
    """lower ≤ matrix x[columns] ≤ upper (equality where lower == upper); ``columns`` as for
    :class:`Objective` (None: the first ``matrix.shape[1]`` variables)."""

    name: str
    matrix: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    columns: Columns = None

    @cached_property
    def is_equality(self) -> bool:
        return self.lower is self.upper or bool(np.array_equal(self.lower, self.upper))

    def dense(self, n: int) -> np.ndarray:
        """The rows as a matrix over all n variables."""
        return _widen(self.matrix, self.matrix.shape[0], self.columns, n)

    def margin(self, x: np.ndarray) -> float:
        """How far inside its bounds the closest row is at x (negative: the largest violation)."""
        matrix = self.matrix
        if matrix.shape[0] == 0:
            return math.inf
        y = matrix @ x[_block(self.columns, matrix.shape[1])]
        return float(min((y - self.lower).min(), (self.upper - y).min()))

    def violation(self, x: np.ndarray) -> float:
        """Largest violation at x (0 if satisfied)."""
        return max(-self.margin(x), 0.0)


@dataclass(frozen=True)
class Bounds:
    """lower ≤ x[indices] ≤ upper, per variable."""

    name: str
    indices: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


@dataclass(frozen=True)
class QuadraticProgram:
    """min ½ xᵀ H x + gᵀ x s.t. l ≤ C x ≤ u (the first ``n_eq`` rows equalities, l = u),
    lb ≤ x ≤ ub.

    ``ineq_names``: (limit name, rows) of the inequality rows, in order."""

    hessian: np.ndarray
    gradient: np.ndarray
    constraint_matrix: np.ndarray
    constraint_lower: np.ndarray
    constraint_upper: np.ndarray
    n_eq: int
    lower_bounds: np.ndarray
    upper_bounds: np.ndarray
    ineq_names: tuple[tuple[str, int], ...] = ()

    @property
    def eq_matrix(self) -> np.ndarray:
        return self.constraint_matrix[: self.n_eq]

    @property
    def eq_vector(self) -> np.ndarray:
        return self.constraint_lower[: self.n_eq]

    @property
    def ineq_matrix(self) -> np.ndarray:
        return self.constraint_matrix[self.n_eq :]

    @property
    def ineq_lower(self) -> np.ndarray:
        return self.constraint_lower[self.n_eq :]

    @property
    def ineq_upper(self) -> np.ndarray:
        return self.constraint_upper[self.n_eq :]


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
        matrix = limit.dense(n)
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
    cost = Objective(f"{limit.name} slack", None, np.zeros(k), np.full(k, weight), slice(n, n + k))
    return constraint, slack_bounds, cost


def _block(columns: Columns, width: int) -> slice | np.ndarray:
    """``columns`` as an index into x (None: the first ``width`` variables)."""
    return slice(0, width) if columns is None else columns


def assemble(
    n: int,
    objectives: Iterable[Objective],
    constraints: Iterable[Constraint],
    bounds: Iterable[Bounds],
    regularization: float,
) -> QuadraticProgram:
    """Sum the objectives into (H, g) and stack the constraints (equalities first) and bounds.

    The objectives with a matrix are stacked into one least squares ``‖W^½ (A x − b)‖²`` over
    all n variables (each block written into its columns), so that H = 2 Aᵀ W A + 2 ε I and
    g = −2 Aᵀ W b take one matrix product each; a selection adds 2 W to the diagonal of H and
    −2 W b to g. Each constraint's rows are written into its columns of one preallocated
    matrix (zero elsewhere, e.g. for slack variables)."""
    objectives = list(objectives)
    stacked = [o for o in objectives if o.matrix is not None]
    k = sum(o.target.shape[0] for o in stacked)
    rows = np.zeros((k, n))
    weights = np.empty(k)
    targets = np.empty(k)
    start = 0
    for objective in stacked:
        matrix = objective.matrix
        assert matrix is not None
        stop = start + matrix.shape[0]
        rows[start:stop, _block(objective.columns, matrix.shape[1])] = matrix
        weights[start:stop] = objective.weights
        targets[start:stop] = objective.target
        start = stop
    weighted = rows.T * weights
    # ½ H and ½ g are summed, then doubled once (exact: a factor of 2 commutes with the sums).
    hessian = weighted @ rows
    diagonal = hessian.reshape(-1)[:: n + 1]  # a view: writes go into H
    diagonal += regularization
    gradient = weighted @ targets
    np.negative(gradient, out=gradient)
    for objective in objectives:
        if objective.matrix is None:
            columns = _block(objective.columns, objective.target.shape[0])
            diagonal[columns] += objective.weights
            gradient[columns] -= objective.weights * objective.target
    hessian *= 2.0
    gradient *= 2.0
    equalities: list[Constraint] = []
    inequalities: list[Constraint] = []
    for constraint in constraints:
        (equalities if constraint.is_equality else inequalities).append(constraint)
    n_eq = sum(c.matrix.shape[0] for c in equalities)
    m = n_eq + sum(c.matrix.shape[0] for c in inequalities)
    constraint_rows = np.zeros((m, n))
    lower = np.empty(m)
    upper = np.empty(m)
    start = 0
    for constraint in equalities + inequalities:
        matrix = constraint.matrix
        stop = start + matrix.shape[0]
        constraint_rows[start:stop, _block(constraint.columns, matrix.shape[1])] = matrix
        lower[start:stop] = constraint.lower
        upper[start:stop] = constraint.upper
        start = stop
    lower_bounds = np.empty(n)
    lower_bounds.fill(-np.inf)
    upper_bounds = np.empty(n)
    upper_bounds.fill(np.inf)
    for bound in bounds:
        lower_bounds[bound.indices] = np.maximum(lower_bounds[bound.indices], bound.lower)
        upper_bounds[bound.indices] = np.minimum(upper_bounds[bound.indices], bound.upper)
    return QuadraticProgram(
        hessian=hessian,
        gradient=gradient,
        constraint_matrix=constraint_rows,
        constraint_lower=lower,
        constraint_upper=upper,
        n_eq=n_eq,
        lower_bounds=lower_bounds,
        upper_bounds=upper_bounds,
        ineq_names=tuple((c.name, c.matrix.shape[0]) for c in inequalities),
    )
