"""The compiled kernels (numba) of the control layer, in one module: the momentum
controller's stages 1-3, then the behaviour layer's (support polygon, postural balance, the
stepping phases, the upper-body PD, the sole heights).

Each kernel is the same computation as the NumPy code of its stage module
(:mod:`.contact_wrench`, :mod:`.joint_accelerations`, :mod:`.inverse_dynamics`), written as
loops over the few numbers involved: at these sizes (6 × 16-32 stage-1 bases, a 49-57 KKT
system) the NumPy code's time is the fixed cost of its calls, not their arithmetic
(docs/performance.md). Where the NumPy code uses ``@`` the kernels use ``np.dot``: the same
BLAS calls, so the same bits. ``tests/control/test_speed_equivalence.py`` checks both paths
against references written out in the test.

Why one module: kernels call each other (:func:`k_momentum_tick` runs the three stages,
postural balance clamps with the polygon's kernel, every corner product uses :func:`_fma`), and
numba's on-disk cache (``cache=True``: compiled once per machine into ``__pycache__``) notices
a change of a function's own source file only, not of the functions it calls in other files.

``dsysv`` and ``clock_gettime`` are called by name through symbols registered with LLVM
(SciPy's own LAPACK, ``scipy.linalg.cython_lapack``; the C library's clock), so that the
compiled code stays cacheable.
"""

from __future__ import annotations

import ctypes
import functools
import math
import time
from collections.abc import Callable
from typing import Any, cast

import llvmlite.binding as _llvm
import numba
import numpy as np
from llvmlite import ir as _llvm_ir
from numba import types as _nb_types
from numba.core import cgutils as _cgutils
from numba.extending import get_cython_function_address
from numba.extending import intrinsic as _intrinsic

from .desired_cop import STANDARD_GRAVITY


def _njit(function: Any) -> Any:
    """``numba.njit`` with an on-disk cache (compiled once per machine)."""
    # error_model="numpy": a division by zero gives inf/NaN (caught by the callers' finiteness
    # checks) instead of raising inside the control tick.
    return numba.njit(cache=True, nogil=True, error_model="numpy")(function)


@_njit
def k_stage1_problem(  # pragma: no cover - compiled
    rotations: Any,
    origins: Any,
    com: np.ndarray,
    corners_in_sole: np.ndarray,
    edges_in_sole: np.ndarray,
    per_column: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Φ, the readout, the world corners, ρ₀ and the sole origins of the supporting feet.

    Per foot (R, p) and column (j, e): β = R β_e, a = R c_j, c = p + a;
    Φ column = [β; (c − r_G) × β]; readout column = [β; a × β] and β again on corner j's
    rows; ρ₀ = per_column / β_z.
    """
    n_feet = len(rotations)
    n_c = corners_in_sole.shape[1]
    n_e = edges_in_sole.shape[0]
    m = n_c * n_e
    basis = np.empty((6, n_feet * m))
    readout = np.zeros((n_feet, 6 + 3 * n_c, m))
    corners = np.empty((n_feet, n_c, 3))
    rho0 = np.empty(n_feet * m)
    sole_origins = np.empty((n_feet, 3))
    for f in range(n_feet):
        r = rotations[f]
        p = origins[f]
        for i in range(3):
            sole_origins[f, i] = p[i]
        edges = np.empty((n_e, 3))
        for e in range(n_e):
            for i in range(3):
                edges[e, i] = (
                    r[i, 0] * edges_in_sole[e, 0]
                    + r[i, 1] * edges_in_sole[e, 1]
                    + r[i, 2] * edges_in_sole[e, 2]
                )
        for j in range(n_c):
            c = corners_in_sole[f, j]
            a0 = r[0, 0] * c[0] + r[0, 1] * c[1] + r[0, 2] * c[2]
            a1 = r[1, 0] * c[0] + r[1, 1] * c[1] + r[1, 2] * c[2]
            a2 = r[2, 0] * c[0] + r[2, 1] * c[1] + r[2, 2] * c[2]
            corners[f, j, 0] = p[0] + a0
            corners[f, j, 1] = p[1] + a1
            corners[f, j, 2] = p[2] + a2
            g0 = corners[f, j, 0] - com[0]
            g1 = corners[f, j, 1] - com[1]
            g2 = corners[f, j, 2] - com[2]
            for e in range(n_e):
                b0, b1, b2 = edges[e, 0], edges[e, 1], edges[e, 2]
                col = j * n_e + e
                out = f * m + col
                basis[0, out] = b0
                basis[1, out] = b1
                basis[2, out] = b2
                basis[3, out] = g1 * b2 - g2 * b1
                basis[4, out] = g2 * b0 - g0 * b2
                basis[5, out] = g0 * b1 - g1 * b0
                readout[f, 0, col] = b0
                readout[f, 1, col] = b1
                readout[f, 2, col] = b2
                readout[f, 3, col] = a1 * b2 - a2 * b1
                readout[f, 4, col] = a2 * b0 - a0 * b2
                readout[f, 5, col] = a0 * b1 - a1 * b0
                readout[f, 6 + 3 * j, col] = b0
                readout[f, 7 + 3 * j, col] = b1
                readout[f, 8 + 3 * j, col] = b2
                rho0[out] = per_column / b2
    return basis, readout, corners, rho0, sole_origins


@_njit
def k_spread_weights_dual(  # pragma: no cover - compiled
    basis: np.ndarray,
    rho0: np.ndarray,
    target: np.ndarray,
    delta: float,
    free_in: np.ndarray,
    check_admissible: bool,
    max_iterations: int,
    max_condition: float,
    sign_tolerance: float,
    admissible_tolerance: float,
) -> tuple[int, np.ndarray, np.ndarray]:
    """:func:`_spread_weights_dual` of w = target − Φ ρ₀ (and, with ``check_admissible``,
    the fast path's admissibility test). Returns (1, ρ', w) on success, else (0, ., w)."""
    n = basis.shape[1]
    wrench = np.empty(6)
    for i in range(6):
        acc = target[i]
        for c in range(n):
            acc -= basis[i, c] * rho0[c]
        wrench[i] = acc
    free = free_in.copy()
    gram = np.empty((6, 6))
    low = np.empty((6, 6))
    y = np.empty(6)
    s = np.empty(n)
    spread = np.zeros(n)
    products = np.empty(21)  # the lower triangle of Φ_F Φ_Fᵀ, row by row
    for _ in range(max_iterations):
        # All 21 sums at once, column by column: each keeps its order (c ascending), and
        # the independent sums overlap instead of waiting on one another.
        for t in range(21):
            products[t] = 0.0
        for c in range(n):
            if free[c]:
                t = 0
                for i in range(6):
                    bi = basis[i, c]
                    for k in range(i + 1):
                        products[t] += bi * basis[k, c]
                        t += 1
        t = 0
        for i in range(6):
            for k in range(i + 1):
                gram[i, k] = products[t]
                t += 1
            gram[i, i] += delta
        # Cholesky G = L Lᵀ; its pivots L_ii estimate the conditioning as dposv's do.
        for i in range(6):
            for k in range(i + 1):
                acc = gram[i, k]
                for t in range(k):
                    acc -= low[i, t] * low[k, t]
                if i == k:
                    if not acc > 0.0:
                        return 0, spread, wrench
                    low[i, i] = np.sqrt(acc)
                else:
                    low[i, k] = acc / low[k, k]
        smallest = low[0, 0]
        largest = low[0, 0]
        for i in range(1, 6):
            smallest = min(smallest, low[i, i])
            largest = max(largest, low[i, i])
        if smallest * smallest * max_condition < largest * largest:
            return 0, spread, wrench
        for i in range(6):  # L z = w, then Lᵀ y = z
            acc = wrench[i]
            for t in range(i):
                acc -= low[i, t] * y[t]
            y[i] = acc / low[i, i]
        for i in range(5, -1, -1):
            acc = y[i]
            for t in range(i + 1, 6):
                acc -= low[t, i] * y[t]
            y[i] = acc / low[i, i]
        largest_s = 0.0
        changed = False
        for c in range(n):
            acc = 0.0
            for i in range(6):
                acc += y[i] * basis[i, c]
            s[c] = acc
            largest_s = max(largest_s, abs(acc))
            if (acc > 0.0) != free[c]:
                changed = True
        settled = not changed
        if changed:
            # Columns within rounding of zero do not count as a change of the free set.
            tol = sign_tolerance * largest_s
            settled = True
            for c in range(n):
                if (s[c] > 0.0) != free[c] and abs(s[c]) > tol:
                    settled = False
                    break
        if settled:
            for c in range(n):
                spread[c] = s[c] if (s[c] > 0.0 and (free[c] or not changed)) else 0.0
            if check_admissible:
                yy = 0.0
                ww = 0.0
                for i in range(6):
                    yy += y[i] * y[i]
                    ww += wrench[i] * wrench[i]
                # Φ ρ' = w − δ y: admissible when δ |y| is rounding-level.
                if delta * delta * yy > admissible_tolerance * admissible_tolerance * ww:
                    return 0, spread, wrench
            return 1, spread, wrench
        for c in range(n):
            free[c] = s[c] > 0.0
    return 0, spread, wrench


@_njit
def k_solution(  # pragma: no cover - compiled
    basis: np.ndarray,
    gravity_wrench: np.ndarray,
    readout: np.ndarray,
    corners_in_world: np.ndarray,
    rho: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]:
    """ḣ_a, per foot ``readout_f @ ρ_f`` (wrench, corner forces), the CoPs and the net CoP.

    CoP of foot f: Σ_j f_z,j c_j / f_z (the corners' mean if f_z ≤ 1e-9); net CoP: the CoPs
    weighted by max(f_z, 0), if their sum exceeds 1e-9.
    """
    n_feet, n_rows, m = readout.shape
    n_c = (n_rows - 6) // 3
    admissible = np.empty(6)
    for i in range(6):
        acc = 0.0
        for c in range(basis.shape[1]):
            acc += basis[i, c] * rho[c]
        admissible[i] = acc + gravity_wrench[i]
    per_foot = np.empty((n_feet, n_rows))
    cops = np.empty((n_feet, 3))
    net = np.zeros(3)
    total = 0.0
    for f in range(n_feet):
        for r in range(n_rows):
            acc = 0.0
            for c in range(m):
                acc += readout[f, r, c] * rho[f * m + c]
            per_foot[f, r] = acc
        fz = per_foot[f, 2]
        for i in range(3):
            acc = 0.0
            for j in range(n_c):
                acc += per_foot[f, 8 + 3 * j] * corners_in_world[f, j, i]
            if fz > 1e-9:
                cops[f, i] = acc / fz
            else:
                mean = 0.0
                for j in range(n_c):
                    mean += corners_in_world[f, j, i]
                cops[f, i] = mean / n_c
        load = max(fz, 0.0)
        total += load
        for i in range(3):
            net[i] += load * cops[f, i]
    if total > 1e-9:
        for i in range(3):
            net[i] /= total
    return admissible, per_foot, cops, net, total > 1e-9


#: The NNLS kernel's optimality test: w_j ≤ this × ‖a_j‖ ‖b‖ counts as w_j ≤ 0. Zero, as in
#: Lawson and Hanson's: in stage 1's spreading step the multipliers that decide the positive
#: set can be below 1e-15 ‖a_j‖ ‖b‖ (ε/K² = 1e-12 times small weights).
_NNLS_ROUNDING = 0.0


#: From this many columns (and twice as many rows) on, a Householder reflection in
#: :func:`k_least_squares` runs row by row (vectorized); below, column by column (faster for a
#: few short columns). Both give the same bits.
_ROW_BY_ROW_WIDTH = 4


@_njit
def k_least_squares(  # pragma: no cover - compiled
    a: np.ndarray, b: np.ndarray, passive: np.ndarray
) -> tuple[np.ndarray, bool]:
    """argmin_z ‖a_P z_P − b‖ with z = 0 off P, by Householder QR of a_P (m × k).

    Returns (z, ok); ok is False if a_P does not have full column rank (k > m, or a column
    within 1e-12 of the span of the others, relative to its norm).
    """
    m, n = a.shape
    z = np.zeros(n)
    k = 0
    for j in range(n):
        if passive[j]:
            k += 1
    if k == 0:
        return z, True
    if k > m:
        return z, False
    columns = np.empty(k, dtype=np.int64)
    q = np.empty((m, k))
    norms = np.empty(k)
    c = 0
    for j in range(n):
        if passive[j]:
            columns[c] = j
            acc = 0.0
            for i in range(m):
                q[i, c] = a[i, j]
                acc += a[i, j] * a[i, j]
            norms[c] = np.sqrt(acc)
            c += 1
    rhs = b.copy()
    v = np.empty(m)
    sums = np.empty(k)
    for j in range(k):
        acc = 0.0
        for i in range(j, m):
            acc += q[i, j] * q[i, j]
        norm = np.sqrt(acc)
        if not norm > 1e-12 * norms[j]:
            return z, False
        alpha = -norm if q[j, j] > 0.0 else norm
        vv = 0.0
        for i in range(j, m):
            v[i] = q[i, j]
        v[j] -= alpha
        for i in range(j, m):
            vv += v[i] * v[i]
        if vv > 0.0:
            # Reflect columns j..: s_c = 2 vᵀ q_c / vᵀv, then q_c −= s_c v.
            width = k - j
            if width >= _ROW_BY_ROW_WIDTH and m - j >= 2 * _ROW_BY_ROW_WIDTH:
                # Row by row, all columns at once: each s_c still sums over i in order (the
                # same numbers as column by column), and the inner loops, over the columns of
                # a row view from 0, are ones LLVM vectorizes (2x faster at 32 columns).
                reflected = sums[j:]
                for c in range(width):
                    reflected[c] = 0.0
                for i in range(j, m):
                    vi = v[i]
                    row = q[i, j:]
                    for c in range(width):
                        reflected[c] += vi * row[c]
                for c in range(width):
                    reflected[c] *= 2.0 / vv
                for i in range(j, m):
                    vi = v[i]
                    row = q[i, j:]
                    for c in range(width):
                        row[c] -= reflected[c] * vi
            else:
                for col in range(j, k):
                    s = 0.0
                    for i in range(j, m):
                        s += v[i] * q[i, col]
                    s *= 2.0 / vv
                    for i in range(j, m):
                        q[i, col] -= s * v[i]
            s = 0.0
            for i in range(j, m):
                s += v[i] * rhs[i]
            s *= 2.0 / vv
            for i in range(j, m):
                rhs[i] -= s * v[i]
        q[j, j] = alpha
    solution = np.empty(k)
    for j in range(k - 1, -1, -1):
        acc = rhs[j]
        for col in range(j + 1, k):
            acc -= q[j, col] * solution[col]
        solution[j] = acc / q[j, j]
    for c in range(k):
        z[columns[c]] = solution[c]
    return z, True


@_njit
def k_nnls(  # pragma: no cover - compiled
    a: np.ndarray, b: np.ndarray, warm: np.ndarray, max_iterations: int
) -> tuple[int, np.ndarray, np.ndarray]:
    """argmin_{x ≥ 0} ‖a x − b‖ by Lawson and Hanson's active-set method, started from the
    passive set ``warm`` when the least squares on it is strictly positive (else from ∅).

    Optimality: x_P > 0 solves the least squares on P, and w = aᵀ (b − a x) ≤ 0 off P (see
    :data:`_NNLS_ROUNDING`). A column whose least squares does not keep it positive (a w_j of
    rounding size) or that depends on the others is left out until the next successful step.
    Returns (1, x, P) at the optimum, (0, x, P) if it did not settle within
    ``max_iterations`` (the caller then runs SciPy's).
    """
    m, n = a.shape
    x = np.zeros(n)
    passive = np.zeros(n, dtype=np.bool_)
    excluded = np.zeros(n, dtype=np.bool_)
    norms = np.empty(n)
    for j in range(n):
        acc = 0.0
        for i in range(m):
            acc += a[i, j] * a[i, j]
        norms[j] = np.sqrt(acc)
    b_norm = 0.0
    for i in range(m):
        b_norm += b[i] * b[i]
    b_norm = np.sqrt(b_norm)
    count = 0
    for j in range(n):
        if warm[j]:
            count += 1
    if 0 < count <= m:
        z, ok = k_least_squares(a, b, warm)
        if ok:
            positive = True
            for j in range(n):
                if warm[j] and not z[j] > 0.0:
                    positive = False
            if positive:
                for j in range(n):
                    x[j] = z[j]
                    passive[j] = warm[j]
    residual = np.empty(m)
    gradient = np.empty(n)
    nonzero = np.empty(n, dtype=np.int64)
    for _ in range(max_iterations):
        # r = b − a x over the nonzero x_j only, in order: a term a_ij · 0 could change a sum
        # only in the sign of a zero, which no test below sees (x is mostly zeros).
        n_nonzero = 0
        for j in range(n):
            if x[j] != 0.0:
                nonzero[n_nonzero] = j
                n_nonzero += 1
        for i in range(m):
            acc = b[i]
            for t in range(n_nonzero):
                j = nonzero[t]
                acc -= a[i, j] * x[j]
            residual[i] = acc
        # w = aᵀ r row by row: each w_j sums over i in order, all j at once (vectorized).
        for j in range(n):
            gradient[j] = 0.0
        for i in range(m):
            ri = residual[i]
            row = a[i]
            for j in range(n):
                gradient[j] += row[j] * ri
        entering = -1
        largest = 0.0
        for j in range(n):
            if passive[j] or excluded[j]:
                continue
            w = gradient[j]
            if w > _NNLS_ROUNDING * norms[j] * b_norm and w > largest:
                largest = w
                entering = j
        if entering < 0:
            return 1, x, passive
        passive[entering] = True
        for _ in range(n + 1):  # each pass drops a column from P (or ends)
            z, ok = k_least_squares(a, b, passive)
            if not ok:  # the entering column depends on the others: leave it out this time
                passive[entering] = False
                excluded[entering] = True
                break
            feasible = True
            for j in range(n):
                if passive[j] and not z[j] > 0.0:
                    feasible = False
            if feasible:
                for j in range(n):
                    x[j] = z[j] if passive[j] else 0.0
                    excluded[j] = False
                break
            # Move toward z until the first passive weight reaches zero; it leaves P.
            step = 1.0
            leaving = -1
            for j in range(n):
                if passive[j] and not z[j] > 0.0:
                    gap = x[j] - z[j]
                    ratio = x[j] / gap if gap > 0.0 else 0.0
                    if leaving < 0 or ratio < step:
                        step = ratio
                        leaving = j
            for j in range(n):
                if passive[j]:
                    x[j] += step * (z[j] - x[j])
                    if j == leaving or not x[j] > 0.0:
                        x[j] = 0.0
                        passive[j] = False
            if not passive[entering]:  # it left at once: rounding; do not pick it again now
                excluded[entering] = True
                break
    return 0, x, passive


#: :func:`k_solve_stage1`'s status: the dual fast path settled (step 1 needed no solve), or
#: step 1 ran the compiled NNLS (its positive set is the next warm start); below zero: an NNLS
#: did not settle, run :func:`_solve_with_kernels` (SciPy's NNLS) instead.
DUAL_SOLVED = 1
FIRST_STEP_SOLVED = 2
NEEDS_SCIPY = -1


@_njit
def k_stage1_failure(  # pragma: no cover - compiled
    rho0: np.ndarray, free: np.ndarray, first_free: np.ndarray, target: np.ndarray
) -> tuple[
    int, np.ndarray, np.ndarray, bool, bool, np.ndarray,
    np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool,
]:  # fmt: skip
    """:func:`k_solve_stage1`'s answer when an NNLS did not settle (placeholders but status)."""
    empty = np.empty((0, 0))
    return NEEDS_SCIPY, rho0, free, False, False, first_free, target, empty, empty, target, False


@_njit
def k_solve_stage1(  # pragma: no cover - compiled
    basis: np.ndarray,
    rho0: np.ndarray,
    full_target: np.ndarray,
    weights: np.ndarray,
    delta: float,
    free: np.ndarray,
    admissible_last: bool,
    first_free: np.ndarray,
    root_regularizer: np.ndarray,
    gravity_wrench: np.ndarray,
    readout: np.ndarray,
    corners_in_world: np.ndarray,
    lexicographic_weight: float,
    admissible_tolerance_squared: float,
    max_iterations: int,
    max_condition: float,
    sign_tolerance: float,
    admissible_tolerance: float,
) -> tuple[
    int, np.ndarray, np.ndarray, bool, bool, np.ndarray,
    np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool,
]:  # fmt: skip
    """:func:`_solve_with_kernels` then :func:`k_solution`, step for step (``np.dot`` where
    that uses ``@``: the same BLAS calls, so the same bits).

    Returns (status, ρ, free set, all free, admissible, step 1's positive set, ḣ_a, per-foot
    readout, CoPs, net CoP, has net CoP); status as :data:`DUAL_SOLVED`.
    """
    n = basis.shape[1]
    status = 0
    if admissible_last:
        status, spread, target = k_spread_weights_dual(
            basis, rho0, full_target, delta, free, True,
            max_iterations, max_condition, sign_tolerance, admissible_tolerance,
        )  # fmt: skip
    else:
        target = full_target - np.dot(basis, rho0)
    admissible = admissible_last
    new_first_free = first_free
    if status == 0:
        weighted = weights.reshape(6, 1) * basis
        weighted_target = weights * target
        solved, first, new_first_free = k_nnls(weighted, weighted_target, first_free, 50 * n)
        if not solved:
            return k_stage1_failure(rho0, free, first_free, target)
        best = np.dot(basis, first)
        miss = best - target
        admissible = np.dot(miss, miss) <= admissible_tolerance_squared * np.dot(target, target)
        if admissible:
            status, spread, _ = k_spread_weights_dual(
                basis, np.zeros(n), best, delta, free, False,
                max_iterations, max_condition, sign_tolerance, admissible_tolerance,
            )  # fmt: skip
        if status == 0:
            a = np.concatenate((lexicographic_weight * basis, root_regularizer))
            b = np.zeros(6 + n)
            b[:6] = best * lexicographic_weight
            status, spread, _ = k_nnls(a, b, free, 50 * n)
            if status == 0:
                return k_stage1_failure(rho0, free, first_free, target)
        status = FIRST_STEP_SOLVED
    else:
        status = DUAL_SOLVED
    new_free = spread > 0.0
    all_free = True
    for c in range(n):
        if not new_free[c]:
            all_free = False
            break
    spread += rho0
    admissible_rate, per_foot, cops, net, has_net = k_solution(
        basis, gravity_wrench, readout, corners_in_world, spread
    )
    return (
        status, spread, new_free, all_free, admissible, new_first_free,
        admissible_rate, per_foot, cops, net, has_net,
    )  # fmt: skip


@_njit
def k_stage1(  # pragma: no cover - compiled
    rotations: Any,
    origins: Any,
    com: np.ndarray,
    corners_in_sole: np.ndarray,
    edges_in_sole: np.ndarray,
    per_column: float,
    full_target: np.ndarray,
    weights: np.ndarray,
    delta: float,
    free: np.ndarray,
    admissible_last: bool,
    first_free: np.ndarray,
    root_regularizer: np.ndarray,
    gravity_wrench: np.ndarray,
    lexicographic_weight: float,
    admissible_tolerance_squared: float,
    max_iterations: int,
    max_condition: float,
    sign_tolerance: float,
    admissible_tolerance: float,
) -> tuple[Any, ...]:
    """:func:`k_stage1_problem`, then :func:`k_solve_stage1` on it: the problem's five
    arrays followed by the solve's eleven results."""
    basis, readout, corners, rho0, sole_origins = k_stage1_problem(
        rotations, origins, com, corners_in_sole, edges_in_sole, per_column
    )
    solved = k_solve_stage1(
        basis, rho0, full_target, weights, delta, free, admissible_last, first_free,
        root_regularizer, gravity_wrench, readout, corners,
        lexicographic_weight, admissible_tolerance_squared,
        max_iterations, max_condition, sign_tolerance, admissible_tolerance,
    )  # fmt: skip
    return (basis, readout, corners, rho0, sole_origins) + solved  # noqa: RUF005 (numba)


_llvm.add_symbol(
    "reactive_stepping_dsysv",
    get_cython_function_address("scipy.linalg.cython_lapack", "dsysv"),
)
_pointer = _nb_types.voidptr
_dsysv: Any = _nb_types.ExternalFunction(
    "reactive_stepping_dsysv", _nb_types.void(*([_pointer] * 11))
)


@_njit
def _clip3(  # pragma: no cover - compiled
    x: float, y: float, z: float, limit: float
) -> tuple[float, float, float]:
    """(x, y, z) scaled down to norm ``limit`` if longer (as ``_clip3`` of stage 2)."""
    norm = np.sqrt(x * x + y * y + z * z)
    if norm <= limit:
        return x, y, z
    scale = limit / norm
    return x * scale, y * scale, z * scale


@_njit
def k_swing_rhs(  # pragma: no cover - compiled
    desired_position: np.ndarray,
    position: np.ndarray,
    rotation_error: np.ndarray,
    desired_velocity: np.ndarray,
    velocity: np.ndarray,
    bias_acceleration: np.ndarray,
    kp: float,
    kd: float,
    max_acceleration: float,
    rotation_kp: float,
    rotation_kd: float,
    max_angular_acceleration: float,
) -> np.ndarray:
    """a_sw − J̇_sw v of the swing-foot task (``_swing_acceleration`` of stage 2, the same
    float operations in the same order): a_sw = [clip(K_p Δp + K_d Δv); clip(K_p,R e_R +
    K_d,R Δω)] with e_R = log(R_d Rᵀ) given."""
    px = desired_position[0] - position[0]
    py = desired_position[1] - position[1]
    pz = desired_position[2] - position[2]
    dv = np.empty(6)
    for i in range(6):
        dv[i] = desired_velocity[i] - velocity[i]
    lx, ly, lz = _clip3(
        kp * px + kd * dv[0], kp * py + kd * dv[1], kp * pz + kd * dv[2], max_acceleration
    )
    ax, ay, az = _clip3(
        rotation_kp * rotation_error[0] + rotation_kd * dv[3],
        rotation_kp * rotation_error[1] + rotation_kd * dv[4],
        rotation_kp * rotation_error[2] + rotation_kd * dv[5],
        max_angular_acceleration,
    )
    out = np.empty(6)
    out[0] = lx - bias_acceleration[0]
    out[1] = ly - bias_acceleration[1]
    out[2] = lz - bias_acceleration[2]
    out[3] = ax - bias_acceleration[3]
    out[4] = ay - bias_acceleration[4]
    out[5] = az - bias_acceleration[5]
    return out


@_njit
def k_heading_error_matrix(  # pragma: no cover - compiled
    base_rotation: np.ndarray, feet_rotations: Any
) -> np.ndarray:
    """Rᵀ R_d with R_d = ``level_heading_rotation(feet_rotations)`` of stage 2 (the yaw of the
    summed x axes of the feet, the same operations in the same order)."""
    heading_x = 0.0
    heading_y = 0.0
    for rotation in numba.literal_unroll(feet_rotations):
        heading_x += rotation[0, 0]
        heading_y += rotation[1, 0]
    yaw = np.arctan2(heading_y, heading_x)
    c, s = np.cos(yaw), np.sin(yaw)
    desired = np.empty((3, 3))
    desired[0, 0], desired[0, 1], desired[0, 2] = c, -s, 0.0
    desired[1, 0], desired[1, 1], desired[1, 2] = s, c, 0.0
    desired[2, 0], desired[2, 1], desired[2, 2] = 0.0, 0.0, 1.0
    return np.dot(base_rotation.T, desired)


# --------------------------------------------------------------- SO(3) logarithm (pin.log3)
# The same float operations as Pinocchio's ``log3_impl<double>::run`` (src/spatial/log.hxx)
# in the order its Eigen expressions evaluate them, so that the bits are ``pin.log3``'s: a
# 3-vector's squared norm is (x₀² + x₁²) + x₂² (a two-lane packet, then the last), a trace is
# d₀ + (d₁ + d₂) (Eigen's unrolled halving), cross products are plain a_i b_j − a_j b_i, and
# the binary has no fused multiply-adds. Of ``if_then_else``'s branches (all evaluated there)
# only the one selected is computed here: they are pure. NaN in, NaN out (the sign bit of a
# NaN may differ from Pinocchio's; nothing reads it).

_LOG3_EPS = float(np.finfo(np.float64).eps)
_LOG3_EPS2 = _LOG3_EPS * _LOG3_EPS
#: ``TaylorSeriesExpansion<double>::precision<2>()`` = ε^(1/3).
_LOG3_PREC = math.pow(_LOG3_EPS, 1.0 / 3.0)


@_njit
def _log3_singular(  # pragma: no cover - compiled
    i0: int, val: float, r: np.ndarray
) -> tuple[float, float, float]:
    """θ a of ``internal::compute_theta_axis<i0>`` (θ near π; ``val`` = 2 R_ii − tr + 1 of the
    largest diagonal entry i = i0): s = ±√(val + ε + ε²) (sign of R_{i2 i1} − R_{i1 i2}),
    a_i0 = s/2, a_ik = (R_{ik i0} + R_{i0 ik}) / (2s), w = (R_{i2 i1} − R_{i1 i2}) / (2s),
    θ = 2 atan2(|a|, w), a ← a / |a|."""
    i1 = (i0 + 1) % 3
    i2 = (i0 + 2) % 3
    s = math.sqrt(val + _LOG3_EPS + _LOG3_EPS2) * (1.0 if r[i2, i1] >= r[i1, i2] else -1.0)
    axis = np.empty(3)
    axis[i0] = s / 2.0
    half_inverse = 1.0 / (2.0 * s)
    axis[i1] = half_inverse * (r[i1, i0] + r[i0, i1])
    axis[i2] = half_inverse * (r[i2, i0] + r[i0, i2])
    w = half_inverse * (r[i2, i1] - r[i1, i2])
    norm = math.sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2])
    theta = 2.0 * math.atan2(norm, w)
    return theta * (axis[0] / norm), theta * (axis[1] / norm), theta * (axis[2] / norm)


@_njit
def _log3_xyz(m: np.ndarray) -> tuple[float, float, float]:  # pragma: no cover - compiled
    """:func:`k_log3` as three floats."""
    # R renormalised (``renormalize_rotation_matrix``): x = c₀/|c₀|, y = c₁/|c₁|, z = x × y,
    # then x = y × z.
    n0 = math.sqrt(m[0, 0] * m[0, 0] + m[1, 0] * m[1, 0] + m[2, 0] * m[2, 0])
    n1 = math.sqrt(m[0, 1] * m[0, 1] + m[1, 1] * m[1, 1] + m[2, 1] * m[2, 1])
    x0, x1, x2 = m[0, 0] / n0, m[1, 0] / n0, m[2, 0] / n0
    y0, y1, y2 = m[0, 1] / n1, m[1, 1] / n1, m[2, 1] / n1
    z0 = x1 * y2 - x2 * y1
    z1 = x2 * y0 - x0 * y2
    z2 = x0 * y1 - x1 * y0
    x0 = y1 * z2 - y2 * z1
    x1 = y2 * z0 - y0 * z2
    x2 = y0 * z1 - y1 * z0
    trace = x0 + (y1 + z2)
    cos_value = (trace - 1.0) / 2.0
    if cos_value >= -1.0 + _LOG3_PREC:
        # θ = acos((tr − 1)/2), or its expansion √(2 (1 − cos θ) + ε²) near 0 (and π − that
        # near π); log = t · unskew(R) with t = θ / sin θ, or 1 + n/6 + 3n²/40 (n = |unskew|²)
        # for θ < prec.
        if trace <= 3.0 - _LOG3_PREC:
            if trace >= -1.0 + _LOG3_PREC:
                theta = math.acos(cos_value)
            else:
                theta = math.pi - math.sqrt(2.0 * (1.0 - cos_value) + _LOG3_EPS2)
        else:
            theta = math.sqrt(2.0 * (1.0 - cos_value) + _LOG3_EPS2)
        w0 = 0.5 * (y2 - z1)
        w1 = 0.5 * (z0 - x2)
        w2 = 0.5 * (x1 - y0)
        if theta >= _LOG3_PREC:
            t = theta / math.sin(theta)
        else:
            n = w0 * w0 + w1 * w1 + w2 * w2
            t = 1.0 + n / 6.0 + n * n * 3.0 / 40.0
        return t * w0, t * w1, t * w2
    # θ near π: the axis from the largest of val_i = 2 R_ii − tr + 1 (the first on ties).
    v0 = 2.0 * x0 - trace + 1.0
    v1 = 2.0 * y1 - trace + 1.0
    v2 = 2.0 * z2 - trace + 1.0
    if v0 >= v1:
        i0, val = (0, v0) if v0 >= v2 else (2, v2)
    else:
        i0, val = (1, v1) if v1 >= v2 else (2, v2)
    r = np.empty((3, 3))
    r[0, 0], r[0, 1], r[0, 2] = x0, y0, z0
    r[1, 0], r[1, 1], r[1, 2] = x1, y1, z1
    r[2, 0], r[2, 1], r[2, 2] = x2, y2, z2
    return _log3_singular(i0, val, r)


@_njit
def k_log3(m: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """``pin.log3(m)`` bit for bit: the rotation vector θ u of the rotation matrix ``m``
    (renormalised first), θ ∈ [0, π]."""
    out = np.empty(3)
    out[0], out[1], out[2] = _log3_xyz(m)
    return out


@_njit
def _transposed_product(  # pragma: no cover - compiled
    a: np.ndarray, b: np.ndarray, fma: bool
) -> np.ndarray:
    """a bᵀ of two 3 × 3 matrices as NumPy's ``a @ b.T``: with ``fma``, each entry as the
    fused multiply-add chain from +0 that OpenBLAS's dgemm computes on FMA hardware (see
    :func:`transposed_product_matches_numpy`), else BLAS through ``np.dot``."""
    if not fma:
        return np.dot(a, b.T)
    out = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            out[i, j] = _fma(a[i, 2], b[j, 2], _fma(a[i, 1], b[j, 1], _fma(a[i, 0], b[j, 0], 0.0)))
    return out


@functools.cache
def transposed_product_matches_numpy() -> bool:
    """Whether :func:`_transposed_product`'s fma chain gives the bits of ``a @ b.T`` here
    (checked once a process, on fixed random matrices, yaw rotations with exact zeros and
    signed-zero entries)."""
    rng = np.random.default_rng(20240917)
    pairs = [(rng.normal(size=(3, 3)), rng.normal(size=(3, 3))) for _ in range(512)]
    for k in range(256):
        c, s = math.cos(0.1 * k), math.sin(0.1 * k)
        yaw = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        other = rng.normal(size=(3, 3))
        other[rng.random((3, 3)) < 0.4] = 0.0
        other[rng.random((3, 3)) < 0.3] *= -1.0
        pairs.append((yaw, other))
        pairs.append((other, -yaw))
    same = True
    for a, b in pairs:
        got = k_transposed_product(a, b)
        expected = a @ b.T
        same = same and bool(np.array_equal(got, expected))
        same = same and bool(np.array_equal(np.signbit(got), np.signbit(expected)))
    return same


@_njit
def k_transposed_product(a: np.ndarray, b: np.ndarray) -> np.ndarray:  # pragma: no cover
    """:func:`_transposed_product` with the fma chain (for the check and the tests)."""
    return _transposed_product(a, b, True)


@_njit
def k_swing_rhs_rotations(  # pragma: no cover - compiled
    desired_position: np.ndarray,
    position: np.ndarray,
    desired_rotation: np.ndarray,
    rotation: np.ndarray,
    fma_product: bool,
    desired_velocity: np.ndarray,
    velocity: np.ndarray,
    bias_acceleration: np.ndarray,
    kp: float,
    kd: float,
    max_acceleration: float,
    rotation_kp: float,
    rotation_kd: float,
    max_angular_acceleration: float,
) -> np.ndarray:
    """:func:`k_swing_rhs` with e_R = log3(R_d Rᵀ) computed here from R_d = ``desired_rotation``
    and R = ``rotation`` (``rotation_error`` of stage 2: the product as NumPy's, see
    :func:`_transposed_product`, then :func:`k_log3`)."""
    error = k_log3(_transposed_product(desired_rotation, rotation, fma_product))
    return k_swing_rhs(
        desired_position,
        position,
        error,
        desired_velocity,
        velocity,
        bias_acceleration,
        kp,
        kd,
        max_acceleration,
        rotation_kp,
        rotation_kd,
        max_angular_acceleration,
    )


@_njit
def k_selection_task_values(  # pragma: no cover - compiled
    base_rotation: np.ndarray,
    feet_rotations: Any,
    upper_body_accelerations: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
) -> np.ndarray:
    """[log3(Rᵀ R_d); θ̈_d^u; q[7:]; v], the selection tasks' inputs (``_selection_task_values``
    of stage 2): Rᵀ R_d by :func:`k_heading_error_matrix`, log3 by :func:`k_log3`."""
    lx, ly, lz = _log3_xyz(k_heading_error_matrix(base_rotation, feet_rotations))
    n_upper = upper_body_accelerations.shape[0]
    n_joints = q.shape[0] - 7
    nv = v.shape[0]
    out = np.empty(3 + n_upper + n_joints + nv)
    out[0], out[1], out[2] = lx, ly, lz
    k = 3
    for i in range(n_upper):
        out[k + i] = upper_body_accelerations[i]
    k += n_upper
    for i in range(n_joints):
        out[k + i] = q[7 + i]
    k += n_joints
    for i in range(nv):
        out[k + i] = v[i]
    return out


@_njit
def k_build(  # pragma: no cover - compiled
    mass_matrix: np.ndarray,
    nonlinear_effects: np.ndarray,
    contact_force: np.ndarray,
    torque_scale: np.ndarray,
    swing_jacobian: np.ndarray,
    swing_rhs: np.ndarray,
    swing_root_weight: float,
    centroidal_matrix: np.ndarray,
    bias_minus_admissible: np.ndarray,
    soft_root_weights: np.ndarray,
    diagonal: np.ndarray,
    selection: np.ndarray,
    task_values: np.ndarray,
    selection_offset: np.ndarray,
    support_jacobian: np.ndarray,
    support_bias: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """H, g, C, d of :meth:`JointAccelerationTasks.build` (its docstring has the math).

    ``contact_force`` empty: no torque term; ``swing_jacobian`` with no rows: no swing
    task; ``soft_root_weights[r] > 0``: momentum row r soft with weight (that)² / 2.
    """
    nv = mass_matrix.shape[0]
    n_torque = torque_scale.shape[0] if contact_force.shape[0] > 0 else 0
    n_swing = swing_jacobian.shape[0]
    n_soft = 0
    for r in range(6):
        if soft_root_weights[r] > 0.0:
            n_soft += 1
    n_rows = n_torque + n_swing + n_soft
    rows = np.empty((n_rows, nv))
    rhs = np.empty(n_rows)
    for i in range(n_torque):
        s = torque_scale[i]
        for c in range(nv):
            rows[i, c] = mass_matrix[6 + i, c] * s
        rhs[i] = (contact_force[6 + i] - nonlinear_effects[6 + i]) * s
    k = n_torque
    for i in range(n_swing):
        for c in range(nv):
            rows[k, c] = swing_jacobian[i, c] * swing_root_weight
        rhs[k] = swing_rhs[i] * swing_root_weight
        k += 1
    for r in range(6):
        w = soft_root_weights[r]
        if w > 0.0:
            for c in range(nv):
                rows[k, c] = centroidal_matrix[r, c] * w
            rhs[k] = -(bias_minus_admissible[r] * w)
            k += 1
    if n_rows > 0:
        hessian = np.dot(rows.T, rows)
        gradient = np.dot(rows.T, rhs)
    else:
        hessian = np.zeros((nv, nv))
        gradient = np.zeros(nv)
    for c in range(nv):
        hessian[c, c] += diagonal[c]
    gradient += np.dot(selection, task_values)
    gradient += selection_offset
    n_support = support_jacobian.shape[0]
    nc = n_support + 6 - n_soft
    constraints = np.empty((nc, nv))
    vector = np.empty(nc)
    for i in range(n_support):
        for c in range(nv):
            constraints[i, c] = support_jacobian[i, c]
        vector[i] = -support_bias[i]
    k = n_support
    for r in range(6):
        if not soft_root_weights[r] > 0.0:
            for c in range(nv):
                constraints[k, c] = centroidal_matrix[r, c]
            vector[k] = -bias_minus_admissible[r]
            k += 1
    return hessian, gradient, constraints, vector


@_njit
def k_solve(  # pragma: no cover - compiled
    hessian: np.ndarray,
    constraints: np.ndarray,
    gradient: np.ndarray,
    vector: np.ndarray,
    dual_regularization: float,
) -> tuple[np.ndarray, int]:
    """v̇ of the KKT system by LAPACK ``dsysv`` (upper triangle, lwork = n, as
    :func:`solve_joint_accelerations`); returns (v̇, info)."""
    nv = hessian.shape[0]
    nc = constraints.shape[0]
    n = nv + nc
    # C-ordered a[j, i] is the Fortran-ordered element (i, j): fill its upper triangle.
    a = np.zeros((n, n))
    for j in range(nv):
        for i in range(j + 1):
            a[j, i] = hessian[i, j]
    for r in range(nc):
        j = nv + r
        for i in range(nv):
            a[j, i] = constraints[r, i]
        a[j, j] = -dual_regularization
    b = np.empty(n)
    b[:nv] = gradient
    b[nv:] = vector
    uplo = np.array([85], dtype=np.uint8)  # "U"
    ints = np.array([n, 1, n, n, n, 0], dtype=np.int32)  # n, nrhs, lda, ldb, lwork, info
    pivots = np.empty(n, dtype=np.int32)
    work = np.empty(n)
    _dsysv(
        uplo.ctypes,
        ints[0:].ctypes,
        ints[1:].ctypes,
        a.ctypes,
        ints[2:].ctypes,
        pivots.ctypes,
        b.ctypes,
        ints[3:].ctypes,
        work.ctypes,
        ints[4:].ctypes,
        ints[5:].ctypes,
    )
    return b[:nv].copy(), int(ints[5])


@_njit
def k_build_and_solve(  # pragma: no cover - compiled
    dual_regularization: float,
    mass_matrix: np.ndarray,
    nonlinear_effects: np.ndarray,
    contact_force: np.ndarray,
    torque_scale: np.ndarray,
    swing_jacobian: np.ndarray,
    swing_rhs: np.ndarray,
    swing_root_weight: float,
    centroidal_matrix: np.ndarray,
    bias_minus_admissible: np.ndarray,
    soft_root_weights: np.ndarray,
    diagonal: np.ndarray,
    selection: np.ndarray,
    task_values: np.ndarray,
    selection_offset: np.ndarray,
    support_jacobian: np.ndarray,
    support_bias: np.ndarray,
) -> tuple[np.ndarray, int]:
    """:func:`k_solve` of :func:`k_build`: (v̇, LAPACK info)."""
    hessian, gradient, constraints, vector = k_build(
        mass_matrix,
        nonlinear_effects,
        contact_force,
        torque_scale,
        swing_jacobian,
        swing_rhs,
        swing_root_weight,
        centroidal_matrix,
        bias_minus_admissible,
        soft_root_weights,
        diagonal,
        selection,
        task_values,
        selection_offset,
        support_jacobian,
        support_bias,
    )
    return k_solve(hessian, constraints, gradient, vector, dual_regularization)


@_njit
def k_inverse_dynamics(  # pragma: no cover - compiled
    mass_matrix: np.ndarray,
    joint_accelerations: np.ndarray,
    nonlinear_effects: np.ndarray,
    contact_generalized_force: np.ndarray,
    torque_limits_nm: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, float, bool]:
    """(clipped τ, unclipped τ, base residual, saturated) of
    :func:`inverse_dynamics_from_contact_force`."""
    nv = mass_matrix.shape[0]
    generalized = np.dot(mass_matrix, joint_accelerations)
    raw = np.empty(nv - 6)
    clipped = np.empty(nv - 6)
    base = 0.0
    saturated = False
    for i in range(nv):
        value = generalized[i] + nonlinear_effects[i] - contact_generalized_force[i]
        if i < 6:
            base += value * value
        else:
            limit = torque_limits_nm[i - 6]
            raw[i - 6] = value
            # As np.minimum(np.maximum(...)): a NaN stays NaN (and counts as saturated).
            bounded = limit if value > limit else -limit if value < -limit else value
            clipped[i - 6] = bounded
            saturated = saturated or bounded != value
    return clipped, raw, np.sqrt(base), saturated


# ----------------------------------------------------------------- the clock, inside kernels
_libc = ctypes.CDLL(None)
_llvm.add_symbol(
    "reactive_stepping_clock_gettime",
    ctypes.cast(_libc.clock_gettime, ctypes.c_void_p).value,
)
_clock_gettime: Any = _nb_types.ExternalFunction(
    "reactive_stepping_clock_gettime", _nb_types.int32(_nb_types.int32, _nb_types.voidptr)
)
#: The clock of ``time.perf_counter`` on Linux, so that times taken inside a kernel and in
#: Python are on one time line (:func:`monotonic_ns`).
_CLOCK_MONOTONIC = time.CLOCK_MONOTONIC


def monotonic_ns() -> int:
    """Now on the kernels' clock (ns)."""
    return time.clock_gettime_ns(_CLOCK_MONOTONIC)


@_njit
def k_monotonic_ns() -> int:  # pragma: no cover - compiled
    """:func:`monotonic_ns` inside a kernel."""
    timespec = np.zeros(2, dtype=np.int64)  # struct timespec: seconds, nanoseconds
    _clock_gettime(_CLOCK_MONOTONIC, timespec.ctypes)
    return timespec[0] * 1_000_000_000 + timespec[1]


# --------------------------------------------------------------------- one tick, stages 1-3
#: :func:`k_momentum_tick`'s status: done; or the tick must be computed the long way (an NNLS
#: of stage 1 or of the refit did not settle, or the KKT system of stage 2 was singular).
TICK_DONE = 0
TICK_NEEDS_LONG_WAY = -1
#: :func:`k_momentum_tick`'s status when an input it checks is NaN or infinite.
TICK_INPUT_NOT_FINITE = -2


@_njit
def _all_finite_1d(values: np.ndarray) -> bool:  # pragma: no cover - compiled
    """Whether every value of the 1-D array is finite."""
    for value in values:  # noqa: SIM110 (all() of a generator is not compiled by numba)
        if not np.isfinite(value):
            return False
    return True


@_njit
def k_stage2_tick_values(  # pragma: no cover - compiled
    ingredients: Any,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(swing rhs, selection task values, J_s, J̇_s v) of stage 2 from ``JointAccelerationTasks.
    tick_ingredients`` (its docstring has the layout), by the kernels the Python form calls:
    :func:`k_swing_rhs_rotations` (no rows without a swing foot), :func:`k_selection_task_values`
    and the supporting feet's Jacobians and biases stacked."""
    (
        _, _, _, swing_jacobian, _, swing, gains, fma_product, _, _, _, _, _, _,
        base_rotation, feet_rotations, upper, q, v, support_jacobians, support_biases,
    ) = ingredients  # fmt: skip
    if swing_jacobian.shape[0] > 0:
        swing_rhs = k_swing_rhs_rotations(
            swing[0], swing[1], swing[2], swing[3], fma_product, swing[4], swing[5], swing[6],
            gains[0], gains[1], gains[2], gains[3], gains[4], gains[5],
        )  # fmt: skip
    else:
        swing_rhs = np.zeros(0)
    task_values = k_selection_task_values(base_rotation, feet_rotations, upper, q, v)
    return (
        swing_rhs,
        task_values,
        np.concatenate(support_jacobians),
        np.concatenate(support_biases),
    )


@_njit
def _contact_generalized_force(  # pragma: no cover - compiled
    support_jacobian: np.ndarray, per_foot: np.ndarray
) -> np.ndarray:
    """Σ_i J_iᵀ w_i = J_sᵀ vec(w), the wrenches being the first 6 readout rows per foot."""
    n_feet = per_foot.shape[0]
    wrenches = np.empty(6 * n_feet)
    for f in range(n_feet):
        for i in range(6):
            wrenches[6 * f + i] = per_foot[f, i]
    return np.dot(support_jacobian.T, wrenches)


@_njit
def k_momentum_tick(  # pragma: no cover - compiled
    stage1: Any,
    stage1_constants: Any,
    stage2: Any,
    dual_regularization: float,
    torque_term: bool,
    refit: bool,
    refit_free: np.ndarray,
    refit_admissible_last: bool,
    refit_first_free: np.ndarray,
    torque_limits_nm: np.ndarray,
) -> tuple[Any, ...]:
    """Stages 1-3 of :meth:`.MomentumController.compute` in one call, step for step.

    ``stage1``: the first 14 arguments of :func:`k_stage1`, ``stage1_constants`` its last 6;
    ``stage2``: ``JointAccelerationTasks.tick_ingredients``, from which
    :func:`k_stage2_tick_values` derives the rest of :func:`k_build`'s arguments but
    ``contact_force`` (computed here from stage 1's wrenches, used by the torque term if
    ``torque_term``) and ``bias_minus_admissible`` (from ``centroidal_bias`` and ḣ_a). With
    ``refit``, stage 1 is solved again for the momentum rate v̇ produces, from the refit warm
    start, and stage 3 uses those wrenches.

    First the inputs are checked: a NaN or infinite ξ_d (ḣ_d), θ̈_d^u or swing target (position,
    velocity) gives status :data:`TICK_INPUT_NOT_FINITE` and no solve.

    Returns (status, stage 1's eleven results, v̇, v̇ was not finite, the refit's status, free
    set, all free, admissible and step-1 positive set, then τ clipped, τ, base residual,
    saturated, and the clock after stage 1 and after stage 2).
    """
    (
        rotations, origins, com, corners_in_sole, edges_in_sole, per_column, full_target,
        weights, delta, free, admissible_last, first_free, root_regularizer, gravity_wrench,
    ) = stage1  # fmt: skip
    lexicographic_weight, tolerance_squared, iterations, condition, sign, tolerance = (
        stage1_constants
    )
    (
        mass_matrix, nonlinear_effects, torque_scale, swing_jacobian, swing_root_weight, swing,
        _, _, centroidal_matrix, centroidal_bias, soft_root_weights, diagonal, selection,
        selection_offset, _, _, upper, _, _, _, _,
    ) = stage2  # fmt: skip
    nv = mass_matrix.shape[0]
    empty_mask = np.zeros(0, dtype=np.bool_)
    if not (
        _all_finite_1d(full_target)
        and _all_finite_1d(upper)
        and _all_finite_1d(swing[0])
        and _all_finite_1d(swing[4])
    ):
        placeholder = k_stage1_failure(np.zeros(free.shape[0]), free, first_free, full_target)
        return _tick_failure(TICK_INPUT_NOT_FINITE, placeholder, nv, empty_mask, k_monotonic_ns())
    swing_rhs, task_values, support_jacobian, support_bias = k_stage2_tick_values(stage2)
    basis, readout, corners, rho0, _ = k_stage1_problem(
        rotations, origins, com, corners_in_sole, edges_in_sole, per_column
    )
    solved = k_solve_stage1(
        basis, rho0, full_target, weights, delta, free, admissible_last, first_free,
        root_regularizer, gravity_wrench, readout, corners,
        lexicographic_weight, tolerance_squared, iterations, condition, sign, tolerance,
    )  # fmt: skip
    after_stage1 = k_monotonic_ns()
    if solved[0] < 0:
        return _tick_failure(TICK_NEEDS_LONG_WAY, solved, nv, empty_mask, after_stage1)
    contact_force = _contact_generalized_force(support_jacobian, solved[7])
    vdot, info = k_build_and_solve(
        dual_regularization,
        mass_matrix,
        nonlinear_effects,
        contact_force if torque_term else np.zeros(0),
        torque_scale,
        swing_jacobian,
        swing_rhs,
        swing_root_weight,
        centroidal_matrix,
        centroidal_bias - solved[6],
        soft_root_weights,
        diagonal,
        selection,
        task_values,
        selection_offset,
        support_jacobian,
        support_bias,
    )
    after_stage2 = k_monotonic_ns()
    if info != 0:
        return _tick_failure(TICK_NEEDS_LONG_WAY, solved, nv, empty_mask, after_stage1)
    not_finite = False
    for c in range(nv):
        if not np.isfinite(vdot[c]):
            not_finite = True
    if not_finite:
        vdot = np.zeros(nv)
    refit_status = 0
    refit_all_free = False
    refit_admissible = refit_admissible_last
    new_refit_free = refit_free
    new_refit_first_free = refit_first_free
    if refit:
        produced = np.dot(centroidal_matrix, vdot)
        produced += centroidal_bias
        produced -= gravity_wrench
        again = k_solve_stage1(
            basis, rho0, produced, weights, delta, refit_free, refit_admissible_last,
            refit_first_free, root_regularizer, gravity_wrench, readout, corners,
            lexicographic_weight, tolerance_squared, iterations, condition, sign, tolerance,
        )  # fmt: skip
        if again[0] < 0:
            return _tick_failure(TICK_NEEDS_LONG_WAY, solved, nv, empty_mask, after_stage1)
        refit_status = again[0]
        new_refit_free = again[2]
        refit_all_free = again[3]
        refit_admissible = again[4]
        new_refit_first_free = again[5]
        contact_force = _contact_generalized_force(support_jacobian, again[7])
    clipped, raw, base_residual, saturated = k_inverse_dynamics(
        mass_matrix, vdot, nonlinear_effects, contact_force, torque_limits_nm
    )
    return (
        TICK_DONE, solved, vdot, not_finite,
        refit_status, new_refit_free, refit_all_free, refit_admissible, new_refit_first_free,
        clipped, raw, base_residual, saturated, after_stage1, after_stage2,
    )  # fmt: skip


@_njit
def _tick_failure(  # pragma: no cover - compiled
    status: int, solved: Any, nv: int, empty_mask: np.ndarray, now: int
) -> tuple[Any, ...]:
    """:func:`k_momentum_tick`'s answer with ``status`` when it computes no torques (the other
    values are placeholders)."""
    zeros = np.zeros(nv)
    return (
        status, solved, zeros, False,
        0, empty_mask, False, False, empty_mask,
        zeros, zeros, 0.0, False, now, now,
    )  # fmt: skip


# ==================================================================== the behaviour layer
# Kernels of the supervisor, postural balance, the stepping phases and the support polygon:
# the same algorithms as the Python code of those modules (``REACTIVE_STEPPING_JIT=0`` runs
# that), compiled, because the tick builds a hull, tests points against it and computes the
# swing geometry every tick, and in Python that is tens of µs of small calls. Where the Python
# code uses NumPy's small dots, norms or matrix products, the kernels write the chain of fused
# multiply-adds OpenBLAS computes for them on FMA hardware (:func:`_fma`), so that there the
# results are the same bit for bit, and within rounding elsewhere; plain float arithmetic is
# plain in both (numba does not contract a * b + c).

#: Three points count as collinear when |cross| ≤ this × the product of the two edge lengths
#: (an angle of 1e-12 rad): rounding must not turn a straight edge into a vertex.
COLLINEAR_TOLERANCE = 1e-12


def _fma_typer(typingctx, a, b, c):  # pragma: no cover - compiled
    """a * b + c rounded once (LLVM's fma: the FMA instruction, or libm's fma)."""
    signature = _nb_types.float64(_nb_types.float64, _nb_types.float64, _nb_types.float64)

    def codegen(context, builder, sig, args):
        double = _llvm_ir.DoubleType()
        function = _cgutils.get_or_insert_function(
            builder.module,
            _llvm_ir.FunctionType(double, (double, double, double)),
            "llvm.fma.f64",
        )
        return builder.call(function, args)

    return signature, codegen


#: The intrinsic, typed for mypy as what it is inside a kernel.
_fma = cast("Callable[[float, float, float], float]", _intrinsic(_fma_typer))


@_njit
def _turns_left(  # pragma: no cover - compiled
    ox: float, oy: float, ax: float, ay: float, bx: float, by: float, tolerance: float
) -> bool:
    ax, ay = ax - ox, ay - oy
    bx, by = bx - ox, by - oy
    cross = ax * by - ay * bx
    return cross > tolerance * math.sqrt((ax * ax + ay * ay) * (bx * bx + by * by))


@_njit
def _monotone_chain(  # pragma: no cover - compiled
    points: np.ndarray, tolerance: float
) -> np.ndarray:
    """``support_polygon._monotone_chain`` of (m, 2) points: the same hull vertices (k, 2)."""
    m = points.shape[0]
    order = np.arange(m)
    for i in range(1, m):  # insertion sort by (x, y), stable like sorted()
        j = i
        while j > 0:
            a, b = order[j - 1], order[j]
            if points[a, 0] > points[b, 0] or (
                points[a, 0] == points[b, 0] and points[a, 1] > points[b, 1]
            ):
                order[j - 1], order[j] = b, a
                j -= 1
            else:
                break
    chain = np.empty(2 * m + 1, dtype=np.int64)
    k = 0
    for i in range(m):  # lower hull
        p = order[i]
        while k >= 2 and not _turns_left(
            points[chain[k - 2], 0],
            points[chain[k - 2], 1],
            points[chain[k - 1], 0],
            points[chain[k - 1], 1],
            points[p, 0],
            points[p, 1],
            tolerance,
        ):
            k -= 1
        chain[k] = p
        k += 1
    lower = k
    start = k
    k_upper = 0
    for i in range(m - 1, -1, -1):  # upper hull
        p = order[i]
        while k_upper >= 2 and not _turns_left(
            points[chain[start + k_upper - 2], 0],
            points[chain[start + k_upper - 2], 1],
            points[chain[start + k_upper - 1], 0],
            points[chain[start + k_upper - 1], 1],
            points[p, 0],
            points[p, 1],
            tolerance,
        ):
            k_upper -= 1
        chain[start + k_upper] = p
        k_upper += 1
    n_lower = max(lower - 1, 0)
    n_upper = max(k_upper - 1, 0)
    vertices = np.empty((n_lower + n_upper, 2))
    for i in range(n_lower):
        vertices[i, 0] = points[chain[i], 0]
        vertices[i, 1] = points[chain[i], 1]
    for i in range(n_upper):
        vertices[n_lower + i, 0] = points[chain[start + i], 0]
        vertices[n_lower + i, 1] = points[chain[start + i], 1]
    return vertices


@_njit
def _drop_collinear(vertices: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """``support_polygon._drop_collinear`` of (k, 2) hull vertices: the same vertices kept."""
    kept = list(range(vertices.shape[0]))
    changed = True
    while changed and len(kept) > 3:
        changed = False
        n = len(kept)
        for i in range(n):
            o, a, b = kept[i - 1], kept[i], kept[(i + 1) % n]
            if not _turns_left(
                vertices[o, 0],
                vertices[o, 1],
                vertices[a, 0],
                vertices[a, 1],
                vertices[b, 0],
                vertices[b, 1],
                COLLINEAR_TOLERANCE,
            ):
                kept.pop(i)
                changed = True
                break
    out = np.empty((len(kept), 2))
    for i in range(len(kept)):
        out[i, 0] = vertices[kept[i], 0]
        out[i, 1] = vertices[kept[i], 1]
    return out


@_njit
def k_hull(points: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """The hull vertices of :meth:`SupportPolygon.from_points`' small-set path, (k, 2), from
    columns 0 and 1 of (m, ≥ 2) points; none (0, 2) if a coordinate is not finite."""
    for i in range(points.shape[0]):
        if not (np.isfinite(points[i, 0]) and np.isfinite(points[i, 1])):
            return np.empty((0, 2))
    return _drop_collinear(_monotone_chain(points, 0.0))


@_njit
def k_signed_distance(  # pragma: no cover - compiled
    vertices: np.ndarray, px: float, py: float
) -> float:
    """:meth:`SupportPolygon.signed_distance`."""
    n = vertices.shape[0]
    outside = False
    nearest_sq = math.inf
    x0, y0 = vertices[n - 1, 0], vertices[n - 1, 1]
    for i in range(n):
        x1, y1 = vertices[i, 0], vertices[i, 1]
        ex, ey = x1 - x0, y1 - y0
        dx, dy = px - x0, py - y0
        length_sq = ex * ex + ey * ey
        if ey * dx - ex * dy > 0.0:
            outside = True
        t = min(max((dx * ex + dy * ey) / length_sq, 0.0), 1.0)
        rx, ry = dx - t * ex, dy - t * ey
        nearest_sq = min(nearest_sq, rx * rx + ry * ry)
        x0, y0 = x1, y1
    distance = math.sqrt(nearest_sq)
    return distance if outside else -distance


@_njit
def k_clamp_xy(  # pragma: no cover - compiled
    vertices: np.ndarray, px: float, py: float
) -> tuple[float, float]:
    """``SupportPolygon.clamp``: the point if inside, else the nearest boundary point (the
    first edge's on a tie, as ``np.argmin``), as two floats."""
    if k_signed_distance(vertices, px, py) <= 0.0:
        return px, py
    n = vertices.shape[0]
    best = math.inf
    ox, oy = px, py
    for i in range(n):
        sx, sy = vertices[i, 0], vertices[i, 1]
        j = (i + 1) % n
        ex, ey = vertices[j, 0] - sx, vertices[j, 1] - sy
        t = ((px - sx) * ex + (py - sy) * ey) / (ex * ex + ey * ey)
        t = min(max(t, 0.0), 1.0)
        cx, cy = sx + t * ex, sy + t * ey
        distance = math.sqrt((cx - px) ** 2 + (cy - py) ** 2)
        if distance < best:
            best = distance
            ox, oy = cx, cy
    return ox, oy


@_njit
def k_clamp(  # pragma: no cover - compiled
    vertices: np.ndarray, px: float, py: float
) -> np.ndarray:
    """:func:`k_clamp_xy` as a (2,) array."""
    out = np.empty(2)
    out[0], out[1] = k_clamp_xy(vertices, px, py)
    return out


@_njit
def _sole_corners_xy(  # pragma: no cover - compiled
    out: np.ndarray, row: int, p: np.ndarray, r: np.ndarray, c: np.ndarray
) -> None:
    """Rows ``row``.. of ``out``: x, y of p + c Rᵀ, each product as OpenBLAS's fma chain."""
    for j in range(c.shape[0]):
        for i in range(2):
            out[row + j, i] = p[i] + _fma(
                c[j, 2], r[i, 2], _fma(c[j, 1], r[i, 1], c[j, 0] * r[i, 0])
            )


@_njit
def k_soles_hull1(  # pragma: no cover - compiled
    p0: np.ndarray, r0: np.ndarray, c0: np.ndarray
) -> np.ndarray:
    """``support_polygon.soles_polygon``'s vertices for one sole."""
    points = np.empty((c0.shape[0], 2))
    _sole_corners_xy(points, 0, p0, r0, c0)
    return k_hull(points)


@_njit
def k_soles_hull2(  # pragma: no cover - compiled
    p0: np.ndarray,
    r0: np.ndarray,
    c0: np.ndarray,
    p1: np.ndarray,
    r1: np.ndarray,
    c1: np.ndarray,
) -> np.ndarray:
    """``support_polygon.soles_polygon``'s vertices for two soles."""
    points = np.empty((c0.shape[0] + c1.shape[0], 2))
    _sole_corners_xy(points, 0, p0, r0, c0)
    _sole_corners_xy(points, c0.shape[0], p1, r1, c1)
    return k_hull(points)


@_njit
def k_postural_rates(  # pragma: no cover - compiled
    p0: np.ndarray,
    p1: np.ndarray,
    n_feet: int,
    com: np.ndarray,
    momentum: np.ndarray,
    mass: float,
    com_height: float,
    gains: np.ndarray,
    vertices: np.ndarray,
    clamp: bool,
) -> np.ndarray:
    """:func:`_postural_rates` for one (``p0``) or two (``p0``, ``p1``) support feet:
    (6,) = l̇_d, k̇_d; the clamp (:func:`clamp_horizontal_rate`) if ``clamp``."""
    tx, ty = p0[0], p0[1]
    if n_feet == 2:
        tx, ty = tx + p1[0], ty + p1[1]
    tx, ty = tx / n_feet, ty / n_feet
    rx, ry, rz = com[0], com[1], com[2]
    out = np.empty(6)
    out[0] = gains[0] * mass * (tx - rx) - gains[3] * momentum[0]
    out[1] = gains[1] * mass * (ty - ry) - gains[4] * momentum[1]
    out[2] = gains[2] * mass * (com_height - rz) - gains[5] * momentum[2]
    if clamp:
        fz = max(out[2] + mass * STANDARD_GRAVITY, 1e-6)
        height = max(rz, 1e-6)
        cx, cy = k_clamp_xy(vertices, rx - height * out[0] / fz, ry - height * out[1] / fz)
        out[0] = (rx - cx) * fz / height
        out[1] = (ry - cy) * fz / height
    out[3] = -gains[6] * momentum[3]
    out[4] = -gains[7] * momentum[4]
    out[5] = -gains[8] * momentum[5]
    return out


#: :func:`k_postural_tick`'s answers: postural rates computed, a step is needed, or the hull of a
#: support polygon was degenerate (the caller then takes the Python path, which handles it).
POSTURAL_RATES, POSTURAL_NEEDS_STEP, POSTURAL_FALLBACK = 0, 1, 2


@_njit
def k_postural_tick(  # pragma: no cover - compiled
    p0: np.ndarray,
    r0: np.ndarray,
    inset0: np.ndarray,
    corners0: np.ndarray,
    p1: np.ndarray,
    r1: np.ndarray,
    inset1: np.ndarray,
    corners1: np.ndarray,
    com: np.ndarray,
    momentum: np.ndarray,
    mass: float,
    com_height: float,
    gains: np.ndarray,
    trigger_linear: float,
    trigger_angular: float,
    test_trigger: bool,
    inset_is_inner: bool,
    clamp: bool,
) -> tuple[int, np.ndarray]:
    """A postural tick with both feet on the ground, as one call: ``(answer, rates)``.

    In the order of ``BalanceController.step``, with the same arithmetic: the support polygon of
    the sole corners inset by the CoP margin (``inset0``, ``inset1``; if ``clamp``); when
    ``test_trigger``, the supervisor's test (``supervisor.needs_step``: the trigger CoP
    r_xy + (d_l r_z l_xy + d_k [k_y, −k_x]) / (m g) inside the inset polygon if
    ``inset_is_inner``, else inside the polygon of the full soles ``corners0``, ``corners1``);
    then the postural rates (6,) of :func:`k_postural_rates` clamped to the inset polygon.
    ``answer`` is :data:`POSTURAL_RATES` (``rates`` valid), :data:`POSTURAL_NEEDS_STEP` or
    :data:`POSTURAL_FALLBACK` (``rates`` empty in both).
    """
    none = np.empty(0)
    inset = np.empty((0, 2))
    if clamp:
        inset = k_soles_hull2(p0, r0, inset0, p1, r1, inset1)
        if inset.shape[0] < 3:
            return POSTURAL_FALLBACK, none
    if test_trigger:
        fz = mass * STANDARD_GRAVITY
        rz = com[2]
        tx = com[0] + (trigger_linear * rz * momentum[0] + trigger_angular * momentum[4]) / fz
        ty = com[1] + (trigger_linear * rz * momentum[1] - trigger_angular * momentum[3]) / fz
        if not (inset_is_inner and k_signed_distance(inset, tx, ty) <= 0.0):
            full = k_soles_hull2(p0, r0, corners0, p1, r1, corners1)
            if full.shape[0] < 3:
                return POSTURAL_FALLBACK, none
            if not k_signed_distance(full, tx, ty) <= 0.0:
                return POSTURAL_NEEDS_STEP, none
    rates = k_postural_rates(p0, p1, 2, com, momentum, mass, com_height, gains, inset, clamp)
    return POSTURAL_RATES, rates


@_njit
def k_lowest_corner_z_blas(  # pragma: no cover - compiled
    p: np.ndarray, r: np.ndarray, c: np.ndarray
) -> float:
    """min_j of z of p + c Rᵀ (sole_corners_xyz), each product as OpenBLAS's fma chain."""
    lowest = np.inf
    for j in range(c.shape[0]):
        z = p[2] + _fma(c[j, 2], r[2, 2], _fma(c[j, 1], r[2, 1], c[j, 0] * r[2, 0]))
        lowest = min(lowest, z)
    return lowest


@_njit
def _norm3(x: float, y: float, z: float) -> float:  # pragma: no cover - compiled
    return math.sqrt(_fma(z, z, _fma(y, y, x * x)))


@_njit
def _nearest_on_segment(  # pragma: no cover - compiled
    px: float, py: float, ax: float, ay: float, bx: float, by: float
) -> tuple[float, float]:
    """collision_avoidance._nearest_on_segment."""
    ex, ey = bx - ax, by - ay
    dx, dy = px - ax, py - ay
    t = _fma(dy, ey, dx * ex) / _fma(ey, ey, ex * ex)
    t = min(max(t, 0.0), 1.0)
    return ax + t * ex, ay + t * ey


@_njit
def _swing_target(  # pragma: no cover - compiled
    com: np.ndarray,
    tx: float,
    ty: float,
    tz: float,
    support: np.ndarray,
    swing: np.ndarray,
    landing: bool,
    params: np.ndarray,
    out: np.ndarray,
) -> None:
    """ReactiveStep.swing_target into out[6:9]."""
    factor = params[8] if landing else params[7]
    length = factor * _norm3(com[0] - support[0], com[1] - support[1], com[2] - support[2])
    rx, ry, rz = tx - com[0], ty - com[1], tz - com[2]
    distance = max(_norm3(rx, ry, rz), 1e-9)
    if landing and params[9] != 0.0:
        length = max(length, distance)
    sx = com[0] + length * rx / distance
    sy = com[1] + length * ry / distance
    sz = min(com[2] + length * rz / distance, params[10])
    slope = params[11]
    if landing and slope > 0.0:
        gx, gy = sx - swing[0], sy - swing[1]
        remaining = math.sqrt(_fma(gy, gy, gx * gx))
        sz = max(sz, min(slope * remaining, params[10]))
    out[6], out[7], out[8] = sx, sy, sz


@_njit
def k_swing_geometry(  # pragma: no cover - compiled
    com: np.ndarray,
    momentum: np.ndarray,
    mass: float,
    support: np.ndarray,
    support_rotation: np.ndarray,
    swing: np.ndarray,
    apex: np.ndarray,
    params: np.ndarray,
    side: int,
    landing: bool,
    left_ground: bool,
) -> np.ndarray:
    """ReactiveStep._swing_geometry (without the minimum step width): out (27,) = raw s_des,
    s_des, s_proj, then avoided, side, switched-to-landing (1.0 / 0.0); then the support
    sole's level heading rotation (9,, row-major: joint_accelerations.level_heading_rotation),
    l̇_d and k̇_d (ReactiveStep._momentum_rates with r*_Gd: the feet midpoint, two feet)."""
    out = np.zeros(27)
    # raw s_des: desired_cop with the target gains
    rx, ry, rz = com[0], com[1], com[2]
    fz = mass * STANDARD_GRAVITY
    px = rx + (params[14] * rz * momentum[0] + params[15] * momentum[4]) / fz
    py = ry + (params[14] * rz * momentum[1] - params[15] * momentum[3]) / fz
    out[0], out[1] = px, py
    # at most max_step_length_m from the support foot
    sx, sy = support[0], support[1]
    ex, ey = px - sx, py - sy
    distance = math.sqrt(_fma(ey, ey, ex * ex))
    if distance > params[0]:
        k = params[0] / distance
        px, py = sx + ex * k, sy + ey * k
    avoided = False
    if params[1] != 0.0:
        # avoid_support_foot: the triangle, apex at ``apex``, axis toward the support foot
        ax, ay = apex[0], apex[1]
        ex, ey = sx - ax, sy - ay
        norm = math.sqrt(_fma(ey, ey, ex * ex))
        if norm > 1e-9:
            ux, uy = ex / norm, ey / norm
        else:
            ux, uy = 0.0, 1.0
        nx, ny = -uy, ux
        height, half_base = params[2], params[3]
        bx, by = ax + height * ux, ay + height * uy
        x1, y1 = bx + half_base * nx, by + half_base * ny
        x2, y2 = bx - half_base * nx, by - half_base * ny
        c0 = (x1 - ax) * (py - ay) - (y1 - ay) * (px - ax)
        c1 = (x2 - x1) * (py - y1) - (y2 - y1) * (px - x1)
        c2 = (ax - x2) * (py - y2) - (ay - y2) * (px - x2)
        if (c0 >= 0.0 and c1 >= 0.0 and c2 >= 0.0) or (c0 <= 0.0 and c1 <= 0.0 and c2 <= 0.0):
            if side == 0:
                qx, qy = _nearest_on_segment(px, py, ax, ay, x1, y1)
                dx, dy = qx - px, qy - py
                left = math.sqrt(_fma(dy, dy, dx * dx))
                qx, qy = _nearest_on_segment(px, py, ax, ay, x2, y2)
                dx, dy = qx - px, qy - py
                right = math.sqrt(_fma(dy, dy, dx * dx))
                side = -1 if right < left else 1
            if side == 1:
                px, py = _nearest_on_segment(px, py, ax, ay, x1, y1)
            else:
                px, py = _nearest_on_segment(px, py, ax, ay, x2, y2)
            avoided = True
        # keep_clear_of_support
        hx, hy = support_rotation[0, 0], support_rotation[1, 0]
        norm = max(math.sqrt(_fma(hy, hy, hx * hx)), 1e-9)
        ux, uy = hx / norm, hy / norm
        ox, oy = px - sx, py - sy
        along = _fma(oy, uy, ox * ux)
        across = _fma(oy, ux, ox * -uy)
        reach_x = 2.0 * params[4] + params[6]
        reach_y = 2.0 * params[5] + params[6]
        if not (abs(along) >= reach_x or abs(across) >= reach_y):
            along = reach_x if along >= 0.0 else -reach_x
            px = sx + along * ux + across * -uy
            py = sy + along * uy + across * ux
            avoided = True
    out[3], out[4] = px, py
    _swing_target(com, px, py, 0.0, support, swing, landing, params, out)
    switched = False
    if not landing and left_ground:
        # ReactiveStep._lifted
        dx, dy, dz = swing[0] - out[6], swing[1] - out[7], swing[2] - out[8]
        switched = _norm3(dx, dy, dz) < params[12] or (
            params[13] != 0.0 and swing[2] >= out[8] - params[12]
        )
        if switched:
            _swing_target(com, px, py, 0.0, support, swing, True, params, out)
    out[9] = 1.0 if avoided else 0.0
    out[10] = float(side)
    out[11] = 1.0 if switched else 0.0
    # level_heading_rotation([R_support]): yaw of the x axis (0.0 + as its sum from 0.0, so
    # that a -0.0 becomes 0.0 as there); math's atan2, cos and sin are libm's, as Python's.
    yaw = math.atan2(0.0 + support_rotation[1, 0], 0.0 + support_rotation[0, 0])
    c, s = math.cos(yaw), math.sin(yaw)
    out[12], out[13], out[14] = c, -s, 0.0
    out[15], out[16], out[17] = s, c, 0.0
    out[18], out[19], out[20] = 0.0, 0.0, 1.0
    # _momentum_rates: r*_Gd = (feet midpoint, standing height or r_z); a + b is b + a
    tx, ty = (support[0] + swing[0]) / 2, (support[1] + swing[1]) / 2
    tz = params[17] if params[16] != 0.0 else rz
    out[21] = params[18] * mass * (tx - rx)
    out[22] = params[19] * mass * (ty - ry)
    out[23] = params[20] * mass * (tz - rz) - params[21] * momentum[2]
    out[24] = -params[22] * momentum[3]
    out[25] = -params[23] * momentum[4]
    out[26] = -params[24] * momentum[5]
    return out


@_njit
def k_upper_body_pd(  # pragma: no cover - compiled
    q: np.ndarray, v: np.ndarray, first: int, default: np.ndarray, kp: float, kd: float
) -> np.ndarray:
    """kp (default − q[first + 1 :]) − kd v[first :], over ``default.size`` joints."""
    out = np.empty(default.shape[0])
    for i in range(default.shape[0]):
        out[i] = kp * (default[i] - q[first + 1 + i]) - kd * v[first + i]
    return out


@_njit
def k_lowest_corner_z(  # pragma: no cover - compiled
    position: np.ndarray, rotation: np.ndarray, corners: np.ndarray
) -> float:
    """:meth:`BalanceController._lowest_corner_z`: the same products and sums, in order."""
    r20, r21, r22 = rotation[2, 0], rotation[2, 1], rotation[2, 2]
    lowest = np.inf
    for j in range(corners.shape[0]):
        lowest = min(lowest, r20 * corners[j, 0] + r21 * corners[j, 1] + r22 * corners[j, 2])
    return position[2] + lowest
