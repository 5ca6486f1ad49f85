"""Stage 1: admissible ground reaction forces and CoPs (Lee & Goswami 2012, DESIGN.md §3.1).

Each supporting foot's ground reaction is a non-negative combination of friction-pyramid edges
``β_e`` applied at its sole corners ``c_j``. Column ``(j, e)`` of the basis matrix Φ (6 × n_ρ) is
the wrench about the CoM ``r_G`` of a unit force along ``β_e`` at ``c_j``:

    Φ_{je} = [ β_e ; (c_j − r_G) × β_e ].

Because ρ ≥ 0, every foot's force lies in its (inscribed) friction pyramid and every foot's CoP in
its sole, by construction. The corners are inset by a safety margin (``cop_margin_m``): a planned
CoP exactly on the sole's edge leaves nothing for modelling error, and the foot tips over it.
The weights solve the non-negative least squares

    min_ρ≥0  ‖W (Φ ρ − ξ_d)‖² + ε ‖ρ‖²,    ξ_d = [ l̇_d − m g ; k̇_d ],  g = (0, 0, −9.81),

with W large on the respected components (see :class:`RespectedMomentum`). The admissible
momentum rate is ḣ_a = Φ ρ + [m g; 0].

Each supporting foot carries at least ``min_normal_force_n``: a foot on the ground is kept
pressed down (an unloaded foot rolls off the ground as soon as the other sole's CoP reaches
its edge, e.g. under a 50 N lateral push).

The problem is built (:func:`build_contact_wrench_problem`) apart from solved
(:func:`solve_contact_wrench`), so that solvers can be swapped and problems inspected.

Speed (``docs/performance.md``). Everything that does not change between ticks (the pyramid
edges and inset corners in the sole frame, and the wrenches they make about the sole origin) is
computed once per robot and configuration. Per tick, a foot's columns are the sole-frame wrenches
moved to the CoM: ``Φ_f = [R F; [p − r_G]× R F + R T]`` with ``F = (β_e)``, ``T = (c_j × β_e)``,
all of a foot's per-tick quantities one product with a cached map (:class:`_SupportConstants`).
The second (spreading) least squares is solved from a warm start through its 6-dimensional dual
(see :func:`solve_contact_wrench`); the exact NNLS of the two stages is the fallback.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.linalg import lapack
from scipy.optimize import nnls

from ..model.description import FootDescription, RobotDescription
from ..model.dynamics import DynamicsSnapshot
from .config import MomentumControllerConfig
from .inputs import MomentumInputs, RespectedMomentum

try:  # compiled kernels (docs/performance.md); without numba the NumPy code below runs
    import numba
except ImportError:  # pragma: no cover - numba is a dependency
    numba = None  # type: ignore[assignment]

GRAVITY_IN_WORLD = np.array([0.0, 0.0, -9.81])
LEXICOGRAPHIC_WEIGHT = 1.0e4
#: Whether stage 1 runs its compiled kernels (numba); ``REACTIVE_STEPPING_JIT=0`` turns them off
#: (the NumPy implementation of the same computation then runs, e.g. to compare the two).
_USE_KERNELS = numba is not None and os.environ.get("REACTIVE_STEPPING_JIT", "1") != "0"


def _njit(function: Any) -> Any:
    """``numba.njit`` with an on-disk cache (compiled once per machine), if numba is here."""
    if numba is None:  # pragma: no cover
        return function
    # error_model="numpy": a division by zero gives inf/NaN (caught by the callers' finiteness
    # checks) instead of raising inside the control tick.
    return numba.njit(cache=True, nogil=True, error_model="numpy")(function)


def _nnls_core_or_none() -> Callable[[np.ndarray, np.ndarray, int], tuple] | None:
    """SciPy's Lawson-Hanson kernel without its wrapper, if this SciPy has it and it agrees
    with :func:`scipy.optimize.nnls` on a small problem (the wrapper's input conversion and
    checks cost more than the kernel at stage 1's sizes); None otherwise."""
    try:
        from scipy.optimize import _nnls as module

        core = module._nnls
        a = np.array([[1.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
        b = np.array([2.0, 1.0, -1.0])
        x, _, info = core(a, b, 6)
        if info == 1 and np.array_equal(np.asarray(x), nnls(a, b)[0]):
            return core
    except Exception:  # any other SciPy: the public function
        pass
    return None


_NNLS_CORE = _nnls_core_or_none()


def _nnls(a: np.ndarray, b: np.ndarray, maxiter: int) -> np.ndarray:
    """argmin_{x ≥ 0} ‖a x − b‖ (SciPy's NNLS; ``a`` C-contiguous float64, finite)."""
    if _NNLS_CORE is None:
        return np.asarray(nnls(a, b, maxiter=maxiter)[0])
    x, _, info = _NNLS_CORE(a, b, maxiter)
    if info == 3:
        raise RuntimeError("Maximum number of iterations reached.")
    return np.asarray(x)


def _read_only(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


#: ``[m g; 0]`` per total mass, and the diagonal of W per (respected, weight): shared, read-only.
_GRAVITY_WRENCHES: dict[float, np.ndarray] = {}
_RESPECTED_WEIGHTS: dict[tuple[RespectedMomentum, float], np.ndarray] = {}


def friction_pyramid_edges(mu: float, count: int) -> np.ndarray:
    """Unit edges (count, 3) of a friction pyramid inscribed in the cone of coefficient ``mu``.

    Edge e is normalise((μ cos θ_e, μ sin θ_e, 1)) with θ_e = 2π e / count in the sole frame.
    """
    angles = 2.0 * np.pi * np.arange(count) / count
    edges = np.column_stack([mu * np.cos(angles), mu * np.sin(angles), np.ones(count)])
    return edges / np.linalg.norm(edges, axis=1, keepdims=True)


def inset_sole_corners(foot: FootDescription, margin_m: float) -> np.ndarray:
    """The sole corners moved ``margin_m`` inward along both sole axes (a CoP safety margin)."""
    a = max(foot.sole_half_length_m - margin_m, 0.0)
    b = max(foot.sole_half_width_m - margin_m, 0.0)
    return np.array([[a, b, 0.0], [-a, b, 0.0], [-a, -b, 0.0], [a, -b, 0.0]])


def respected_weights(respected: RespectedMomentum, weight: float) -> np.ndarray:
    """Diagonal of W: ``weight`` on the kept components, 1 on those given up.

    LINEAR keeps (l̇_x, l̇_y, l̇_z); ANGULAR keeps (l̇_z, k̇_x, k̇_y, k̇_z): the vertical force
    carries the robot in both behaviours, only the horizontal linear rate is given up.
    """
    if respected is RespectedMomentum.LINEAR:
        return np.array([weight, weight, weight, 1.0, 1.0, 1.0])
    return np.array([1.0, 1.0, weight, weight, weight, weight])


@dataclass(frozen=True)
class ContactWrenchProblem:
    """The stage-1 least squares, ready to solve.

    Attributes:
        basis: Φ (6, n_ρ), wrench about the CoM of each unit basis force.
        target: ξ_d (6,).
        weights: diagonal of W (6,).
        regularization: ε.
        feet: supporting feet, in column-block order.
        corners_in_world: (n_feet, n_corners, 3) sole corners.
        edges_in_world: (n_feet, n_edges, 3) pyramid edges.
        sole_origins_in_world: (n_feet, 3).
        gravity_wrench: [m g; 0] (6,).
        minimum_weights: ρ₀ (n_ρ,), the lower bound of ρ that gives every supporting foot its
            minimum normal force.
        sole_wrench_basis: optional (n_feet, 6, n_c n_e): per foot, the wrench about its sole
            origin (world axes) of each of its unit basis forces; the solution's per-foot
            wrenches are then one product (computed from the corners and edges without it).
        readout: optional (n_feet, 6 + 3 n_c, n_c n_e): per foot, ``sole_wrench_basis`` with
            the force of each basis column at its own corner below it (rows 6 + 3 j .. 8 + 3 j:
            corner j's force, world axes), so that a foot's wrench and corner forces are one
            product with its weights.
    """

    basis: np.ndarray
    target: np.ndarray
    weights: np.ndarray
    regularization: float
    feet: tuple[str, ...]
    corners_in_world: np.ndarray
    edges_in_world: np.ndarray
    sole_origins_in_world: np.ndarray
    gravity_wrench: np.ndarray
    minimum_weights: np.ndarray
    sole_wrench_basis: np.ndarray | None = None
    readout: np.ndarray | None = None


@dataclass(frozen=True)
class FootReaction:
    """One supporting foot's admissible ground reaction.

    Attributes:
        force_in_world_n: total force (3,).
        torque_at_sole_in_world_nm: moment about the sole-frame origin (3,).
        cop_in_world_m: centre of pressure (3,), on the sole.
        corner_forces_in_world_n: force at each sole corner (n_corners, 3).
    """

    force_in_world_n: np.ndarray
    torque_at_sole_in_world_nm: np.ndarray
    cop_in_world_m: np.ndarray
    corner_forces_in_world_n: np.ndarray

    @property
    def wrench(self) -> np.ndarray:
        """[force; moment about the sole origin] (6,), dual of a LOCAL_WORLD_ALIGNED twist."""
        return np.concatenate([self.force_in_world_n, self.torque_at_sole_in_world_nm])


@dataclass(frozen=True)
class ContactWrenchSolution:
    """Stage-1 result.

    Attributes:
        weights: ρ (n_ρ,) ≥ 0.
        admissible_momentum_rate: ḣ_a (6,).
        reactions: per supporting foot.
        cop_in_world_m: the net CoP of all supporting feet (3,), or None without support.
        foot_wrenches: optional (n_feet, 6), row i the wrench of ``reactions``' i-th foot
            (``FootReaction.wrench``), all feet's in one array (Σ J_iᵀ w_i is one product).
    """

    weights: np.ndarray
    admissible_momentum_rate: np.ndarray
    reactions: dict[str, FootReaction]
    cop_in_world_m: np.ndarray | None
    foot_wrenches: np.ndarray | None = None


@dataclass(frozen=True)
class _SupportConstants:
    """Per robot, configuration and support set: the tick-invariant parts of Φ.

    Everything stage 1 builds per foot is linear in the features ``x = [vec R, vec S R, p]``
    (21; R the sole rotation, S = [p − r_G]×, p the sole origin), so it is one product
    ``x @ feature_map`` per foot. The columns of the product are, in this order:

    - the readout (6 + 3 n_c rows, row-major (6 + 3 n_c, m)): the world wrench about the sole
      origin of each unit basis force, ``[R F; R T]``, where column (j, e) of F is ``β_e`` and
      of T is ``c_j × β_e``, in the sole frame, m = n_c n_e; then, per corner j, ``R F`` on
      corner j's columns and zero elsewhere (the corner forces are ``readout @ ρ`` too);
    - the wrench about the CoM, ``[R F; S R F + R T]``: the foot's block of Φ (6 m);
    - the inset corners in the world, ``p + R c_j`` (3 n_c).

    Attributes:
        description: the robot the constants belong to (checked by identity on lookup).
        feature_map: (n_feet, 21, (12 + 3 n_c) m + 3 n_c).
        n_corners, n_edges: n_c, n_e.
        corners_in_sole: (n_feet, n_c, 3) the inset corners c_j, sole frame.
        edges_in_sole: (n_e, 3) the pyramid edges β_e, sole frame.
    """

    description: RobotDescription
    feature_map: np.ndarray
    n_corners: int
    n_edges: int
    corners_in_sole: np.ndarray
    edges_in_sole: np.ndarray


_SUPPORT_CONSTANTS: dict[tuple[int, tuple[str, ...], float, int, float], _SupportConstants] = {}
#: ``skew(x) = (x @ _SKEW_GENERATORS).reshape(3, 3)``, i.e. ``skew(x) @ y = x × y``.
_SKEW_GENERATORS = np.array(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0],
        [0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    ]
)
#: Flat indices into a 3 × 3 matrix P with (P[_CROSS_PLUS] − P[_CROSS_MINUS]) = vec of P − Pᵀ.
_CROSS_PLUS = np.array([5, 6, 1])
_CROSS_MINUS = np.array([7, 2, 3])


def _foot_outputs(
    rot: np.ndarray,
    skew_rot: np.ndarray,
    origin: np.ndarray,
    corners: np.ndarray,
    edges: np.ndarray,
) -> np.ndarray:
    """The per-foot outputs of :class:`_SupportConstants`, from R, S R and p (linear in them)."""
    n_c, n_e = corners.shape[0], edges.shape[0]
    force = np.tile(edges, (n_c, 1)).T  # (3, m), columns (corner, edge)
    torque = np.cross(np.repeat(corners, n_e, axis=0), force.T).T
    world_force = rot @ force
    on_corner = np.repeat(np.eye(n_c), n_e, axis=1)  # (n_c, m): column (j, e) belongs to j
    corner_rows = (on_corner[:, None, :] * world_force[None, :, :]).reshape(3 * n_c, -1)
    readout = np.concatenate([world_force, rot @ torque, corner_rows])
    about_com = np.concatenate([world_force, skew_rot @ force + rot @ torque])
    corners_in_world = origin + corners @ rot.T
    return np.concatenate([readout.ravel(), about_com.ravel(), corners_in_world.ravel()])


def _support_constants(
    description: RobotDescription,
    feet: tuple[str, ...],
    mu: float,
    count: int,
    margin_m: float,
) -> _SupportConstants:
    """The cached :class:`_SupportConstants` of ``feet`` (built on first use)."""
    key = (id(description), feet, mu, count, margin_m)
    cached = _SUPPORT_CONSTANTS.get(key)
    if cached is not None and cached.description is description:
        return cached
    edges = friction_pyramid_edges(mu, count)
    maps = []
    all_corners = []
    for name in feet:
        corners = inset_sole_corners(description.foot(name), margin_m)
        all_corners.append(corners)
        unit = np.eye(21)
        maps.append(
            [
                _foot_outputs(x[:9].reshape(3, 3), x[9:18].reshape(3, 3), x[18:], corners, edges)
                for x in unit
            ]
        )
    constants = _SupportConstants(
        description=description,
        feature_map=np.asarray(maps, dtype=float),
        n_corners=corners.shape[0],
        n_edges=edges.shape[0],
        corners_in_sole=np.ascontiguousarray(all_corners, dtype=float),
        edges_in_sole=np.ascontiguousarray(edges, dtype=float),
    )
    if len(_SUPPORT_CONSTANTS) > 64:  # many descriptions or configurations: start over
        _SUPPORT_CONSTANTS.clear()
    _SUPPORT_CONSTANTS[key] = constants
    return constants


def _targets_and_weights(
    dynamics: DynamicsSnapshot, inputs: MomentumInputs, config: MomentumControllerConfig
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """[m g; 0] (shared, read-only), ξ_d = ḣ_d − [m g; 0] (new) and the diagonal of W."""
    gravity_wrench = _GRAVITY_WRENCHES.get(dynamics.mass_kg)
    if gravity_wrench is None:
        gravity_wrench = _read_only(
            np.array([0.0, 0.0, dynamics.mass_kg * GRAVITY_IN_WORLD[2], 0.0, 0.0, 0.0])
        )
        if len(_GRAVITY_WRENCHES) > 64:
            _GRAVITY_WRENCHES.clear()
        _GRAVITY_WRENCHES[dynamics.mass_kg] = gravity_wrench
    # ξ_d = ḣ_d − [m g; 0]: only the vertical force differs from ḣ_d.
    target = np.concatenate([inputs.linear_momentum_rate_n, inputs.angular_momentum_rate_nm])
    target[2] -= gravity_wrench[2]
    weights_key = (inputs.respected, config.respected_weight)
    weights = _RESPECTED_WEIGHTS.get(weights_key)
    if weights is None:
        weights = _read_only(respected_weights(inputs.respected, config.respected_weight))
        _RESPECTED_WEIGHTS[weights_key] = weights
    return gravity_wrench, target, weights


def build_contact_wrench_problem(
    description: RobotDescription,
    dynamics: DynamicsSnapshot,
    inputs: MomentumInputs,
    config: MomentumControllerConfig,
) -> ContactWrenchProblem:
    """Assemble Φ, ξ_d and W for the supporting feet of ``inputs``."""
    feet = inputs.support_feet
    n_feet = len(feet)
    gravity_wrench, target, weights = _targets_and_weights(dynamics, inputs, config)
    if n_feet == 0:
        n_c = description.feet[0].sole_corners_in_sole.shape[0]
        n_e = config.friction_basis_per_corner
        return ContactWrenchProblem(
            basis=np.zeros((6, 0)),
            target=target,
            weights=weights,
            regularization=config.force_regularization,
            feet=feet,
            corners_in_world=np.zeros((0, n_c, 3)),
            edges_in_world=np.zeros((0, n_e, 3)),
            sole_origins_in_world=np.zeros((0, 3)),
            gravity_wrench=gravity_wrench,
            minimum_weights=np.zeros(0),
        )
    constants = _support_constants(
        description,
        feet,
        description.friction_coefficient * config.friction_margin,
        config.friction_basis_per_corner,
        config.cop_margin_m,
    )
    n_c, n_e = constants.n_corners, constants.n_edges
    m = n_c * n_e
    kins = [dynamics.feet[name] for name in feet]
    # ρ₀: min_normal_force_n per foot, spread evenly over its n_c n_e columns (world z of β_e).
    per_column = config.min_normal_force_n / m
    if _USE_KERNELS:
        basis, readout, corners, rho0, origins = _k_stage1_problem(
            tuple(k.rotation_in_world for k in kins),
            tuple(k.position_in_world_m for k in kins),
            dynamics.com_position_in_world_m,
            constants.corners_in_sole,
            constants.edges_in_sole,
            per_column,
        )
        return ContactWrenchProblem(
            basis=basis,
            target=target,
            weights=weights,
            regularization=config.force_regularization,
            feet=feet,
            corners_in_world=corners,
            edges_in_world=readout[:, :3, :n_e].transpose(0, 2, 1),
            sole_origins_in_world=origins,
            gravity_wrench=gravity_wrench,
            minimum_weights=rho0,
            sole_wrench_basis=readout[:, :6],
            readout=readout,
        )
    rot = np.array([k.rotation_in_world for k in kins])  # (n_feet, 3, 3)
    origins = np.array([k.position_in_world_m for k in kins])  # (n_feet, 3)
    skew = ((origins - dynamics.com_position_in_world_m) @ _SKEW_GENERATORS).reshape(n_feet, 3, 3)
    features = np.concatenate(
        [rot.reshape(n_feet, 9), (skew @ rot).reshape(n_feet, 9), origins], axis=1
    )
    outputs = (features[:, None, :] @ constants.feature_map)[:, 0, :]
    k = (6 + 3 * n_c) * m
    readout = outputs[:, :k].reshape(n_feet, 6 + 3 * n_c, m)
    # Φ, columns ordered (foot, corner, edge).
    basis = outputs[:, k : k + 6 * m].reshape(n_feet, 6, m).transpose(1, 0, 2).reshape(6, -1)
    return ContactWrenchProblem(
        basis=basis,
        target=target,
        weights=weights,
        regularization=config.force_regularization,
        feet=feet,
        corners_in_world=outputs[:, k + 6 * m :].reshape(n_feet, n_c, 3),
        edges_in_world=readout[:, :3, :n_e].transpose(0, 2, 1),
        sole_origins_in_world=origins,
        gravity_wrench=gravity_wrench,
        minimum_weights=(per_column / readout[:, 2, :]).reshape(-1),
        sole_wrench_basis=readout[:, :6],
        readout=readout,
    )


class ContactWrenchWarmStart:
    """What one tick's stage-1 solve leaves for the next one (a warm start).

    Attributes:
        feet: the support set it was computed for (a new set starts cold).
        free: (n_ρ,) the columns with ρ' > 0 last time, or None.
        all_free: whether ``free`` is all True.
        admissible: whether ξ_d − Φ ρ₀ lay in the cone of Φ last time (the first least squares
            then has zero residual and needs no solve).
        first_free: the first least squares' positive set last time (its warm start).
    """

    def __init__(self) -> None:
        self.feet: tuple[str, ...] | None = None
        self.free: np.ndarray | None = None
        self.all_free = False
        self.admissible = True
        #: The first least squares' positive set last time (its warm start), or None.
        self.first_free: np.ndarray | None = None

    def match(self, feet: tuple[str, ...], n_rho: int) -> None:
        """Start cold unless the warm start is of this support set and size."""
        if self.feet != feet or self.free is None or self.free.shape != (n_rho,):
            self.feet = feet
            self.free = np.ones(n_rho, dtype=bool)
            self.all_free = True
            self.admissible = True
            self.first_free = None


#: The fast path's dual iterations before it gives way to the NNLS.
_DUAL_MAX_ITERATIONS = 4
#: The fast path accepts a problem as admissible when the regularised solution misses the target
#: by at most this fraction of it (admissible targets: ~1e-14; inadmissible ones: ≥ 1e-5).
_ADMISSIBLE_TOLERANCE = 1e-11
#: The fast path is used only while its 6 × 6 dual system is this well conditioned (an estimate
#: from the Cholesky pivots): its error is about the condition number times the rounding error.
_DUAL_MAX_CONDITION = 1e8
#: Sign tolerance of the dual's active-set test, relative to the largest weight.
_DUAL_SIGN_TOLERANCE = 1e-12
#: The trailing arguments of :func:`_k_spread_weights_dual`.
_DUAL_KERNEL_CONSTANTS = (
    _DUAL_MAX_ITERATIONS,
    _DUAL_MAX_CONDITION,
    _DUAL_SIGN_TOLERANCE,
    _ADMISSIBLE_TOLERANCE,
)
#: The trailing arguments of :func:`_k_solve_stage1`.
_STAGE1_KERNEL_CONSTANTS = (
    LEXICOGRAPHIC_WEIGHT,
    _ADMISSIBLE_TOLERANCE**2,
    *_DUAL_KERNEL_CONSTANTS,
)


def _spread_weights_dual(
    basis: np.ndarray, wrench: np.ndarray, delta: float, free: np.ndarray, all_free: bool = False
) -> tuple[np.ndarray, np.ndarray] | None:
    """ρ' = argmin_{ρ≥0} ‖Φ ρ − w‖² + δ ‖ρ‖², by its dual, from the free-set guess ``free``.

    Optimality: ρ' = max(0, Φᵀ y) with (Φ_F Φ_Fᵀ + δ I) y = w, F = {Φᵀ y > 0}; for a given F
    that is one 6 × 6 Cholesky solve (the primal-dual active-set / semismooth Newton iteration
    on the free set). Returns (ρ', y), or None if it does not settle within
    :data:`_DUAL_MAX_ITERATIONS` or the 6 × 6 system is too badly conditioned to trust.
    ``all_free`` says that ``free`` is all True (saves masking the columns).
    """
    for _ in range(_DUAL_MAX_ITERATIONS):
        gram = (basis * free) @ basis.T if not all_free else basis @ basis.T
        gram.flat[::7] += delta
        factor, y, info = lapack.dposv(gram, wrench)
        if info != 0:
            return None
        pivots = factor.diagonal().tolist()  # G = UᵀU: the pivots are diag(U)²
        if min(pivots) ** 2 * _DUAL_MAX_CONDITION < max(pivots) ** 2:
            return None
        s = y @ basis
        positive = s > 0.0
        mismatch = positive ^ free
        if not mismatch.any():
            return s * positive, y
        # Columns within rounding of zero do not count as a change of the free set.
        tol = _DUAL_SIGN_TOLERANCE * float(np.abs(s).max())
        if not (np.abs(s[mismatch]) > tol).any():
            return s * (positive & free), y
        free = positive
        all_free = False
    return None


def solve_contact_wrench(
    problem: ContactWrenchProblem,
    warm_start: ContactWrenchWarmStart | None = None,
    target: np.ndarray | None = None,
) -> ContactWrenchSolution:
    """Solve stage 1 lexicographically (two non-negative least squares).

    With ρ = ρ₀ + ρ', where ρ₀ ≥ 0 spreads each supporting foot's minimum normal force evenly
    over its basis columns, and ρ' ≥ 0:

    1. w* = Φ ρ'₁ with ρ'₁ = argmin ‖W (Φ ρ' − (ξ_d − Φ ρ₀))‖²: the closest admissible wrench;
    2. ρ' = argmin K² ‖Φ ρ' − w*‖² + ε ‖ρ'‖²: the most evenly spread weights producing it.

    The regulariser thus never biases ḣ_a (a single regularised solve would, by ε |ρ| / W²).

    Solvers. Both steps have an exact active-set solution, SciPy's NNLS (Lawson-Hanson), used
    as the reference and fallback. Faster, from ``warm_start`` (the previous tick's free set):
    when ξ_d − Φ ρ₀ is admissible (in the cone of Φ), w* is that target itself and step 1 needs
    no solve; step 2's unique solution is found through its 6-dimensional dual
    (:func:`_spread_weights_dual`) and accepted only if it satisfies the optimality conditions,
    misses the target by no more than rounding, and its 6 × 6 system is well conditioned. The
    result equals the NNLS one to solver tolerance (~1e-11 relative; tests/control/
    test_speed_equivalence.py). ``warm_start`` is updated in place.

    ``target``, if given, replaces ``problem.target`` (ξ_d): the same feet, weights and
    dynamics asked for another wrench (the stepping refit), without rebuilding the problem.
    """
    n_rho = problem.basis.shape[1]
    if n_rho == 0:  # flight: no admissible wrench but gravity
        return ContactWrenchSolution(
            np.zeros(0), problem.gravity_wrench.copy(), {}, None, np.zeros((0, 6))
        )
    basis = problem.basis
    rho0 = problem.minimum_weights
    delta = problem.regularization / LEXICOGRAPHIC_WEIGHT**2
    if warm_start is None:
        warm_start = ContactWrenchWarmStart()
    warm_start.match(problem.feet, n_rho)
    assert warm_start.free is not None
    if _USE_KERNELS:
        return _solve_in_one_kernel(
            problem, warm_start, problem.target if target is None else target, delta
        )
    target = (problem.target if target is None else target) - basis @ rho0
    spread = None
    if warm_start.admissible:
        dual = _spread_weights_dual(basis, target, delta, warm_start.free, warm_start.all_free)
        if dual is not None:
            weights, y = dual
            # Φ ρ' = target − δ y: admissible when δ |y| is rounding-level.
            if delta * delta * float(y @ y) <= _ADMISSIBLE_TOLERANCE**2 * float(target @ target):
                spread = weights
    if spread is None:
        weighted = problem.weights[:, None] * basis
        first = _nnls(weighted, problem.weights * target, 50 * n_rho)
        best = basis @ first
        miss = best - target
        admissible = float(miss @ miss) <= _ADMISSIBLE_TOLERANCE**2 * float(target @ target)
        warm_start.admissible = admissible
        dual = (
            _spread_weights_dual(basis, best, delta, warm_start.free, warm_start.all_free)
            if admissible
            else None
        )
        if dual is not None:
            spread = dual[0]
        else:
            # [K Φ; √ε I] ρ' ≈ [K w*; 0]: the √ε I block is the same for every tick.
            a = np.concatenate(
                [LEXICOGRAPHIC_WEIGHT * basis, _root_regularizer(n_rho, problem.regularization)]
            )
            b = np.zeros(6 + n_rho)
            np.multiply(best, LEXICOGRAPHIC_WEIGHT, out=b[:6])
            spread = _nnls(a, b, 50 * n_rho)
    free = spread > 0.0
    warm_start.free = free
    warm_start.all_free = bool(free.all())
    rho = spread + rho0
    return _solution(problem, rho)


def _solve_with_kernels(
    problem: ContactWrenchProblem,
    warm_start: ContactWrenchWarmStart,
    full_target: np.ndarray,
    delta: float,
) -> ContactWrenchSolution:
    """:func:`solve_contact_wrench` (same steps, same NNLS fallback) on the compiled kernels."""
    basis = problem.basis
    rho0 = problem.minimum_weights
    n_rho = basis.shape[1]
    assert warm_start.free is not None
    status = 0
    if warm_start.admissible:
        status, spread, target = _k_spread_weights_dual(
            basis, rho0, full_target, delta, warm_start.free, True, *_DUAL_KERNEL_CONSTANTS
        )
    else:
        target = full_target - basis @ rho0
    if status == 0:
        weighted = problem.weights[:, None] * basis
        weighted_target = problem.weights * target
        first_free = warm_start.first_free
        if first_free is None or first_free.shape != (n_rho,):
            first_free = np.zeros(n_rho, dtype=bool)
        solved, first, first_free = _k_nnls(weighted, weighted_target, first_free, 50 * n_rho)
        if solved:
            warm_start.first_free = first_free
        else:
            first = _nnls(weighted, weighted_target, 50 * n_rho)
            warm_start.first_free = first > 0.0
        best = basis @ first
        miss = best - target
        admissible = float(miss @ miss) <= _ADMISSIBLE_TOLERANCE**2 * float(target @ target)
        warm_start.admissible = admissible
        if admissible:
            status, spread, _ = _k_spread_weights_dual(
                basis, _zeros(n_rho), best, delta, warm_start.free, False, *_DUAL_KERNEL_CONSTANTS
            )
        if status == 0:
            # [K Φ; √ε I] ρ' ≈ [K w*; 0]: the √ε I block is the same for every tick.
            a = np.concatenate(
                [LEXICOGRAPHIC_WEIGHT * basis, _root_regularizer(n_rho, problem.regularization)]
            )
            b = np.zeros(6 + n_rho)
            np.multiply(best, LEXICOGRAPHIC_WEIGHT, out=b[:6])
            status, spread, _ = _k_nnls(a, b, warm_start.free, 50 * n_rho)
            if status == 0:
                spread = _nnls(a, b, 50 * n_rho)
    free = spread > 0.0
    warm_start.free = free
    warm_start.all_free = bool(free.all())
    spread += rho0
    return _solution(problem, spread)


def _solve_in_one_kernel(
    problem: ContactWrenchProblem,
    warm_start: ContactWrenchWarmStart,
    full_target: np.ndarray,
    delta: float,
) -> ContactWrenchSolution:
    """:func:`_solve_with_kernels` and :func:`_solution` as one compiled call
    (:func:`_k_solve_stage1`, the same arithmetic bit for bit); when one of its NNLS does not
    settle, the whole solve goes through :func:`_solve_with_kernels` (SciPy's NNLS fallback).
    """
    readout = problem.readout
    if readout is None:  # a problem built by hand, without the readout: the long way
        return _solve_with_kernels(problem, warm_start, full_target, delta)
    assert warm_start.free is not None
    result = _k_solve_stage1(
        problem.basis,
        problem.minimum_weights,
        full_target,
        problem.weights,
        delta,
        warm_start.free,
        warm_start.admissible,
        _first_free(warm_start, problem.basis.shape[1]),
        _root_regularizer(problem.basis.shape[1], problem.regularization),
        problem.gravity_wrench,
        readout,
        problem.corners_in_world,
        *_STAGE1_KERNEL_CONSTANTS,
    )
    return _finish_solve(problem, warm_start, full_target, delta, result)


def _first_free(warm_start: ContactWrenchWarmStart, n_rho: int) -> np.ndarray:
    """The first least squares' warm start (no column if there is none of this size)."""
    first_free = warm_start.first_free
    if first_free is None or first_free.shape != (n_rho,):
        return _no_columns(n_rho)
    return first_free


def _finish_solve(
    problem: ContactWrenchProblem,
    warm_start: ContactWrenchWarmStart,
    full_target: np.ndarray,
    delta: float,
    result: tuple[Any, ...],
) -> ContactWrenchSolution:
    """The solution of :func:`_k_solve_stage1`'s ``result``, with the warm start updated;
    :func:`_solve_with_kernels` if an NNLS of the kernel did not settle."""
    (
        status,
        rho,
        free,
        all_free,
        admissible,
        new_first_free,
        admissible_rate,
        per_foot,
        cops,
        net_cop,
        has_net,
    ) = result
    if status < 0:
        return _solve_with_kernels(problem, warm_start, full_target, delta)
    warm_start.free = free
    warm_start.all_free = all_free
    warm_start.admissible = admissible
    if status == _FIRST_STEP_SOLVED:
        warm_start.first_free = new_first_free
    n_feet = per_foot.shape[0]
    corner_forces = per_foot[:, 6:].reshape(n_feet, -1, 3)
    wrenches = per_foot[:, :6]
    reactions = {
        name: FootReaction(wrenches[i, :3], wrenches[i, 3:], cops[i], corner_forces[i])
        for i, name in enumerate(problem.feet)
    }
    return ContactWrenchSolution(
        rho, admissible_rate, reactions, net_cop if has_net else None, wrenches
    )


def build_and_solve_contact_wrench(
    description: RobotDescription,
    dynamics: DynamicsSnapshot,
    inputs: MomentumInputs,
    config: MomentumControllerConfig,
    warm_start: ContactWrenchWarmStart,
) -> tuple[ContactWrenchProblem, ContactWrenchSolution]:
    """:func:`build_contact_wrench_problem`, then :func:`solve_contact_wrench` from
    ``warm_start``; with the compiled kernels both are one call (:func:`_k_stage1`: the same
    numbers, bit for bit)."""
    feet = inputs.support_feet
    if not _USE_KERNELS or not feet:
        problem = build_contact_wrench_problem(description, dynamics, inputs, config)
        return problem, solve_contact_wrench(problem, warm_start)
    gravity_wrench, target, weights = _targets_and_weights(dynamics, inputs, config)
    constants = _support_constants(
        description,
        feet,
        description.friction_coefficient * config.friction_margin,
        config.friction_basis_per_corner,
        config.cop_margin_m,
    )
    n_e = constants.n_edges
    m = constants.n_corners * n_e
    n_rho = len(feet) * m
    warm_start.match(feet, n_rho)
    assert warm_start.free is not None
    regularization = config.force_regularization
    delta = regularization / LEXICOGRAPHIC_WEIGHT**2
    kins = [dynamics.feet[name] for name in feet]
    basis, readout, corners, rho0, origins, *result = _k_stage1(
        tuple(k.rotation_in_world for k in kins),
        tuple(k.position_in_world_m for k in kins),
        dynamics.com_position_in_world_m,
        constants.corners_in_sole,
        constants.edges_in_sole,
        config.min_normal_force_n / m,
        target,
        weights,
        delta,
        warm_start.free,
        warm_start.admissible,
        _first_free(warm_start, n_rho),
        _root_regularizer(n_rho, regularization),
        gravity_wrench,
        *_STAGE1_KERNEL_CONSTANTS,
    )
    problem = ContactWrenchProblem(
        basis=basis,
        target=target,
        weights=weights,
        regularization=regularization,
        feet=feet,
        corners_in_world=corners,
        edges_in_world=readout[:, :3, :n_e].transpose(0, 2, 1),
        sole_origins_in_world=origins,
        gravity_wrench=gravity_wrench,
        minimum_weights=rho0,
        sole_wrench_basis=readout[:, :6],
        readout=readout,
    )
    return problem, _finish_solve(problem, warm_start, target, delta, tuple(result))


_NO_COLUMNS: dict[int, np.ndarray] = {}


def _no_columns(n: int) -> np.ndarray:
    """A shared all-False column mask of length n (never written to)."""
    mask = _NO_COLUMNS.get(n)
    if mask is None:
        mask = _NO_COLUMNS[n] = np.zeros(n, dtype=bool)
    return mask


_ZEROS: dict[int, np.ndarray] = {}


def _zeros(n: int) -> np.ndarray:
    """A shared zero vector of length n (never written to)."""
    zeros = _ZEROS.get(n)
    if zeros is None:
        zeros = _ZEROS[n] = np.zeros(n)
    return zeros


_ROOT_REGULARIZERS: dict[tuple[int, float], np.ndarray] = {}


def _root_regularizer(n_rho: int, regularization: float) -> np.ndarray:
    """√ε I (n_ρ × n_ρ), cached per size and ε (read-only)."""
    key = (n_rho, regularization)
    block = _ROOT_REGULARIZERS.get(key)
    if block is None:
        block = _read_only(np.sqrt(regularization) * np.eye(n_rho))
        if len(_ROOT_REGULARIZERS) > 64:
            _ROOT_REGULARIZERS.clear()
        _ROOT_REGULARIZERS[key] = block
    return block


def _solution(problem: ContactWrenchProblem, rho: np.ndarray) -> ContactWrenchSolution:
    """ḣ_a, the per-foot reactions and the net CoP of the weights ``rho``."""
    if problem.readout is not None:
        if _USE_KERNELS:
            return _solution_from_kernel(problem, problem.readout, rho)
        return _solution_from_readout(problem, problem.readout, rho)
    admissible = problem.basis @ rho + problem.gravity_wrench
    corners_in_world = problem.corners_in_world
    edges_in_world = problem.edges_in_world
    origins = problem.sole_origins_in_world
    n_feet, n_c, _ = corners_in_world.shape
    n_e = edges_in_world.shape[1]
    # Per foot, the corner forces (n_c, 3) and their sum and moment about the sole origin.
    corner_forces = rho.reshape(n_feet, n_c, n_e) @ edges_in_world
    if problem.sole_wrench_basis is not None:
        wrenches = (problem.sole_wrench_basis @ rho.reshape(n_feet, -1, 1))[:, :, 0]
        forces, torques = wrenches[:, :3], wrenches[:, 3:]
    else:
        forces = corner_forces.sum(axis=1)
        # Σ_j l_j × f_j (l_j = c_j − o) from P = Σ_j l_j f_jᵀ: (P₁₂ − P₂₁, P₂₀ − P₀₂, P₀₁ − P₁₀).
        levers = (corners_in_world - origins[:, None, :]).transpose(0, 2, 1)
        outer = (levers @ corner_forces).reshape(n_feet, 9)
        torques = outer[:, _CROSS_PLUS] - outer[:, _CROSS_MINUS]
    corner_fz = corner_forces[:, :, 2]
    fz = corner_fz.sum(axis=1)
    fz_list = fz.tolist()
    cops = (corner_fz[:, None, :] @ corners_in_world)[:, 0, :]
    if min(fz_list) > 1e-9:
        cops /= fz[:, None]
    else:
        for i, fz_i in enumerate(fz_list):
            cops[i] = cops[i] / fz_i if fz_i > 1e-9 else corners_in_world[i].mean(axis=0)
    reactions = {
        name: FootReaction(forces[i], torques[i], cops[i], corner_forces[i])
        for i, name in enumerate(problem.feet)
    }
    loads = [max(fz_i, 0.0) for fz_i in fz_list]
    total_fz = sum(loads)
    net_cop = (np.array(loads) @ cops) / total_fz if total_fz > 1e-9 else None
    return ContactWrenchSolution(
        rho, admissible, reactions, net_cop, np.concatenate([forces, torques], axis=1)
    )


def _solution_from_kernel(
    problem: ContactWrenchProblem, readout: np.ndarray, rho: np.ndarray
) -> ContactWrenchSolution:
    """:func:`_solution_from_readout` on the compiled kernel."""
    admissible, per_foot, cops, net_cop, has_net = _k_solution(
        problem.basis, problem.gravity_wrench, readout, problem.corners_in_world, rho
    )
    n_feet = per_foot.shape[0]
    corner_forces = per_foot[:, 6:].reshape(n_feet, -1, 3)
    wrenches = per_foot[:, :6]
    reactions = {
        name: FootReaction(wrenches[i, :3], wrenches[i, 3:], cops[i], corner_forces[i])
        for i, name in enumerate(problem.feet)
    }
    return ContactWrenchSolution(rho, admissible, reactions, net_cop if has_net else None, wrenches)


def _solution_from_readout(
    problem: ContactWrenchProblem, readout: np.ndarray, rho: np.ndarray
) -> ContactWrenchSolution:
    """:func:`_solution` with the per-foot readout: per foot, ``readout_f @ ρ_f`` is its wrench
    about the sole origin (6) followed by its corner forces (3 n_c), all feet in one product.

    The CoP of foot f is Σ_j f_z,j c_j / Σ_j f_z,j over its corners c_j (world), with the
    foot's f_z taken as the z of its force (the same sum).
    """
    admissible = problem.basis @ rho
    admissible += problem.gravity_wrench
    n_feet, n_rows, m = readout.shape
    n_c = (n_rows - 6) // 3
    per_foot = (readout @ rho.reshape(n_feet, m, 1)).reshape(n_feet, n_rows)
    corner_forces = per_foot[:, 6:].reshape(n_feet, n_c, 3)
    corners_in_world = problem.corners_in_world
    cops = (corner_forces[:, None, :, 2] @ corners_in_world).reshape(n_feet, 3)
    fz_list = per_foot[:, 2].tolist()
    if min(fz_list) > 1e-9:
        cops /= per_foot[:, 2:3]
    else:
        for i, fz_i in enumerate(fz_list):
            cops[i] = cops[i] / fz_i if fz_i > 1e-9 else corners_in_world[i].mean(axis=0)
    wrenches = per_foot[:, :6]
    reactions = {
        name: FootReaction(wrenches[i, :3], wrenches[i, 3:], cops[i], corner_forces[i])
        for i, name in enumerate(problem.feet)
    }
    if n_feet == 1:
        net_cop = cops[0].copy() if fz_list[0] > 1e-9 else None
    else:
        loads = [max(fz_i, 0.0) for fz_i in fz_list]
        total_fz = sum(loads)
        net_cop = (np.array(loads) @ cops) / total_fz if total_fz > 1e-9 else None
    return ContactWrenchSolution(rho, admissible, reactions, net_cop, wrenches)


# ------------------------------------------------------------------------- compiled kernels
# The same computations as the NumPy code above, as loops over the few numbers involved: at
# stage 1's sizes (6 rows, 16-32 columns) a tick is otherwise some 40 NumPy calls whose fixed
# cost, not their arithmetic, is the time (docs/performance.md). tests/control/
# test_speed_equivalence.py checks both against the reference.


@_njit
def _k_stage1_problem(  # pragma: no cover - compiled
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
def _k_spread_weights_dual(  # pragma: no cover - compiled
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
    for _ in range(max_iterations):
        for i in range(6):
            for k in range(i + 1):
                acc = 0.0
                for c in range(n):
                    if free[c]:
                        acc += basis[i, c] * basis[k, c]
                gram[i, k] = acc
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
def _k_solution(  # pragma: no cover - compiled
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


@_njit
def _k_least_squares(  # pragma: no cover - compiled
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
def _k_nnls(  # pragma: no cover - compiled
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
        z, ok = _k_least_squares(a, b, warm)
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
    for _ in range(max_iterations):
        for i in range(m):
            acc = b[i]
            for j in range(n):
                acc -= a[i, j] * x[j]
            residual[i] = acc
        entering = -1
        largest = 0.0
        for j in range(n):
            if passive[j] or excluded[j]:
                continue
            w = 0.0
            for i in range(m):
                w += a[i, j] * residual[i]
            if w > _NNLS_ROUNDING * norms[j] * b_norm and w > largest:
                largest = w
                entering = j
        if entering < 0:
            return 1, x, passive
        passive[entering] = True
        for _ in range(n + 1):  # each pass drops a column from P (or ends)
            z, ok = _k_least_squares(a, b, passive)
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


#: :func:`_k_solve_stage1`'s status: the dual fast path settled (step 1 needed no solve), or
#: step 1 ran the compiled NNLS (its positive set is the next warm start); below zero: an NNLS
#: did not settle, run :func:`_solve_with_kernels` (SciPy's NNLS) instead.
_DUAL_SOLVED = 1
_FIRST_STEP_SOLVED = 2
_NEEDS_SCIPY = -1


@_njit
def _stage1_failure(  # pragma: no cover - compiled
    rho0: np.ndarray, free: np.ndarray, first_free: np.ndarray, target: np.ndarray
) -> tuple[
    int, np.ndarray, np.ndarray, bool, bool, np.ndarray,
    np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool,
]:  # fmt: skip
    """:func:`_k_solve_stage1`'s answer when an NNLS did not settle (placeholders but status)."""
    empty = np.empty((0, 0))
    return _NEEDS_SCIPY, rho0, free, False, False, first_free, target, empty, empty, target, False


@_njit
def _k_solve_stage1(  # pragma: no cover - compiled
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
    """:func:`_solve_with_kernels` then :func:`_k_solution`, step for step (``np.dot`` where
    that uses ``@``: the same BLAS calls, so the same bits).

    Returns (status, ρ, free set, all free, admissible, step 1's positive set, ḣ_a, per-foot
    readout, CoPs, net CoP, has net CoP); status as :data:`_DUAL_SOLVED`.
    """
    n = basis.shape[1]
    status = 0
    if admissible_last:
        status, spread, target = _k_spread_weights_dual(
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
        solved, first, new_first_free = _k_nnls(weighted, weighted_target, first_free, 50 * n)
        if not solved:
            return _stage1_failure(rho0, free, first_free, target)
        best = np.dot(basis, first)
        miss = best - target
        admissible = np.dot(miss, miss) <= admissible_tolerance_squared * np.dot(target, target)
        if admissible:
            status, spread, _ = _k_spread_weights_dual(
                basis, np.zeros(n), best, delta, free, False,
                max_iterations, max_condition, sign_tolerance, admissible_tolerance,
            )  # fmt: skip
        if status == 0:
            a = np.concatenate((lexicographic_weight * basis, root_regularizer))
            b = np.zeros(6 + n)
            b[:6] = best * lexicographic_weight
            status, spread, _ = _k_nnls(a, b, free, 50 * n)
            if status == 0:
                return _stage1_failure(rho0, free, first_free, target)
        status = _FIRST_STEP_SOLVED
    else:
        status = _DUAL_SOLVED
    new_free = spread > 0.0
    all_free = True
    for c in range(n):
        if not new_free[c]:
            all_free = False
            break
    spread += rho0
    admissible_rate, per_foot, cops, net, has_net = _k_solution(
        basis, gravity_wrench, readout, corners_in_world, spread
    )
    return (
        status, spread, new_free, all_free, admissible, new_first_free,
        admissible_rate, per_foot, cops, net, has_net,
    )  # fmt: skip


@_njit
def _k_stage1(  # pragma: no cover - compiled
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
    """:func:`_k_stage1_problem`, then :func:`_k_solve_stage1` on it: the problem's five
    arrays followed by the solve's eleven results."""
    basis, readout, corners, rho0, sole_origins = _k_stage1_problem(
        rotations, origins, com, corners_in_sole, edges_in_sole, per_column
    )
    solved = _k_solve_stage1(
        basis, rho0, full_target, weights, delta, free, admissible_last, first_free,
        root_regularizer, gravity_wrench, readout, corners,
        lexicographic_weight, admissible_tolerance_squared,
        max_iterations, max_condition, sign_tolerance, admissible_tolerance,
    )  # fmt: skip
    return (basis, readout, corners, rho0, sole_origins) + solved  # noqa: RUF005 (numba)
