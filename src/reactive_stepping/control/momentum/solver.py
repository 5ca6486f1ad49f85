"""A thin layer over maintained QP solvers, chosen by name (the qpsolvers idea, two backends).

- ``"daqp"`` (default): DAQP, a dual active-set solver for small dense problems (MIT licence);
  exact active sets, fast on the ~70-variable whole-body QP.
- ``"proxqp"``: ProxSuite's dense ProxQP (BSD-2); an augmented-Lagrangian method.

Both see :class:`~.problem.QuadraticProgram`. :func:`solve` returns a :class:`QPSolution` with
``x`` and a status; it never raises for an infeasible problem (the caller decides what to relax).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ...errors import InvalidInputError
from .problem import QuadraticProgram

_INF = 1e30  # what DAQP takes for "no bound"


@dataclass(frozen=True)
class QPSolution:
    """x (None unless solved), whether the solve succeeded, and the solver's own status."""

    x: np.ndarray | None
    solved: bool
    status: str


def _solve_daqp(problem: QuadraticProgram) -> QPSolution:
    import daqp

    n = problem.hessian.shape[0]
    # DAQP's layout: the bounds of every variable first, then the rows.
    lower = np.concatenate([problem.lower_bounds, problem.constraint_lower])
    upper = np.concatenate([problem.upper_bounds, problem.constraint_upper])
    np.maximum(lower, -_INF, out=lower)
    np.minimum(upper, _INF, out=upper)
    sense = np.zeros(lower.shape[0], dtype=np.int32)
    sense[n : n + problem.n_eq] = 5  # equality rows
    x, _, exitflag, _ = daqp.solve(
        problem.hessian, problem.gradient, problem.constraint_matrix, upper, lower, sense
    )
    solved = exitflag >= 1  # 1 optimal, 2 soft optimal
    return QPSolution(np.asarray(x) if solved else None, solved, f"daqp exitflag {exitflag}")


def _solve_proxqp(problem: QuadraticProgram) -> QPSolution:
    import proxsuite

    n = problem.hessian.shape[0]
    n_eq = problem.eq_vector.shape[0]
    n_in = problem.ineq_lower.shape[0]
    qp = proxsuite.proxqp.dense.QP(n, n_eq, n_in, True)
    qp.settings.eps_abs = 1e-9
    qp.settings.eps_rel = 0.0
    qp.settings.verbose = False
    qp.settings.primal_infeasibility_solving = False
    qp.init(
        problem.hessian,
        problem.gradient,
        problem.eq_matrix if n_eq else None,
        problem.eq_vector if n_eq else None,
        problem.ineq_matrix if n_in else None,
        problem.ineq_lower if n_in else None,
        problem.ineq_upper if n_in else None,
        np.maximum(problem.lower_bounds, -_INF),
        np.minimum(problem.upper_bounds, _INF),
    )
    qp.solve()
    status = qp.results.info.status
    solved = status == proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
    return QPSolution(np.array(qp.results.x) if solved else None, solved, str(status))


SOLVERS: dict[str, Callable[[QuadraticProgram], QPSolution]] = {
    "daqp": _solve_daqp,
    "proxqp": _solve_proxqp,
}


def solve(problem: QuadraticProgram, solver: str = "daqp") -> QPSolution:
    """Solve ``problem`` with the named solver."""
    try:
        backend = SOLVERS[solver]
    except KeyError:
        raise InvalidInputError(
            f"QP solver must be one of {', '.join(sorted(SOLVERS))}, got {solver!r}"
        ) from None
    return backend(problem)
