"""A thin layer over maintained QP solvers, chosen by name (the qpsolvers idea, two backends).

- ``"daqp"`` (default): DAQP, a dual active-set solver for small dense problems (MIT licence);
  exact active sets, fast on the ~70-variable whole-body QP.
- ``"proxqp"``: ProxSuite's dense ProxQP (BSD-2); an augmented-Lagrangian method.

Both see :class:`~.problem.QuadraticProgram`. A :class:`QPSolver` solves the problems of one
stage tick after tick: with DAQP it keeps one workspace per problem shape and starts each solve
from the active set the previous problem of that shape ended with (consecutive ticks differ
little: usually one iteration instead of ten to forty). If a warm-started solve fails, the same
problem is solved again from scratch, so the warm start changes the answer only within the
solver's tolerance, never whether there is one. A run from :meth:`QPSolver.reset` is the same
bit for bit every time. :func:`solve` is a one-off cold solve.

Neither raises for an infeasible problem: the result says so and the caller decides what to
relax.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ...errors import InvalidInputError
from .problem import QuadraticProgram

_INF = 1e30  # what DAQP takes for "no bound"
_DAQP_EQUALITY = 5  # DAQP's sense flag of an equality row
SOLVERS = ("daqp", "proxqp")


@dataclass(frozen=True)
class QPSolution:
    """x (None unless solved), whether the solve succeeded, and the solver's own status."""

    x: np.ndarray | None
    solved: bool
    status: str


def _daqp_bounds(problem: QuadraticProgram) -> tuple[np.ndarray, np.ndarray]:
    """DAQP's layout: (upper, lower) over the bounds of every variable, then the rows."""
    lower = np.concatenate([problem.lower_bounds, problem.constraint_lower])
    upper = np.concatenate([problem.upper_bounds, problem.constraint_upper])
    np.maximum(lower, -_INF, out=lower)
    np.minimum(upper, _INF, out=upper)
    return upper, lower


def _daqp_sense(problem: QuadraticProgram) -> np.ndarray:
    """DAQP's constraint types, same layout: the equality rows flagged."""
    n = problem.hessian.shape[0]
    sense = np.zeros(n + problem.constraint_lower.shape[0], dtype=np.intc)
    sense[n : n + problem.n_eq] = _DAQP_EQUALITY
    return sense


class _DaqpWarm:
    """DAQP workspaces by problem shape, each warm-started from its last active set."""

    def __init__(self) -> None:
        self._models: dict[tuple[int, int, int], Any] = {}

    def solve(self, problem: QuadraticProgram) -> QPSolution:
        import daqp

        upper, lower = _daqp_bounds(problem)
        rows = problem.constraint_matrix
        shape = (problem.hessian.shape[0], rows.shape[0], problem.n_eq)
        model = self._models.get(shape)
        if model is not None:
            flag = model.update(
                H=problem.hessian,
                f=problem.gradient,
                A=rows if rows.shape[0] else None,
                bupper=upper,
                blower=lower,
            )
            if flag >= 0:
                x, _, exitflag, _ = model.solve()
                if exitflag >= 1:  # 1 optimal, 2 soft optimal
                    return QPSolution(x, True, f"daqp exitflag {exitflag} (warm)")
        model = daqp.Model()  # from scratch: a fresh workspace and the problem's own sense
        self._models[shape] = model
        flag, _ = model.setup(
            problem.hessian, problem.gradient, rows, upper, lower, _daqp_sense(problem)
        )
        if flag < 0:
            del self._models[shape]
            return QPSolution(None, False, f"daqp setup flag {flag}")
        x, _, exitflag, _ = model.solve()
        solved = exitflag >= 1
        if not solved:
            del self._models[shape]  # no active set worth starting from
        return QPSolution(x if solved else None, solved, f"daqp exitflag {exitflag}")


def _solve_proxqp(problem: QuadraticProgram) -> QPSolution:
    import proxsuite

    n = problem.hessian.shape[0]
    n_eq = problem.n_eq
    n_in = problem.constraint_lower.shape[0] - n_eq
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


def check_solver(name: str) -> None:
    """Raise InvalidInputError unless ``name`` is one of :data:`SOLVERS`."""
    if name not in SOLVERS:
        raise InvalidInputError(
            f"QP solver must be one of {', '.join(sorted(SOLVERS))}, got {name!r}"
        )


class QPSolver:
    """The named solver for a sequence of problems (see the module docstring)."""

    def __init__(self, name: str = "daqp") -> None:
        self.name = name  # checked at the first solve (a config is checked where it is used)
        self._daqp = _DaqpWarm()

    def reset(self) -> None:
        """Forget the warm starts: the next solves are those of a fresh solver."""
        self._daqp = _DaqpWarm()

    def solve(self, problem: QuadraticProgram) -> QPSolution:
        if self.name == "daqp":
            return self._daqp.solve(problem)
        check_solver(self.name)
        return _solve_proxqp(problem)


def solve(problem: QuadraticProgram, solver: str = "daqp") -> QPSolution:
    """Solve ``problem`` once, from scratch, with the named solver."""
    return QPSolver(solver).solve(problem)
