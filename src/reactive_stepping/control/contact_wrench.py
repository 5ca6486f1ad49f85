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

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.linalg import lapack
from scipy.optimize import nnls

from .. import jit
from ..frozen import LazyFields, frozen_from_fields, frozen_with_lazy_fields
from ..model.description import FootDescription, RobotDescription
from ..model.dynamics import DynamicsSnapshot
from . import kernels
from .config import MomentumControllerConfig
from .inputs import MomentumInputs, RespectedMomentum

GRAVITY_IN_WORLD = np.array([0.0, 0.0, -9.81])
LEXICOGRAPHIC_WEIGHT = 1.0e4
#: Whether stage 1 runs its compiled kernels (:mod:`.kernels`); ``REACTIVE_STEPPING_JIT=0``
#: turns them off (the NumPy implementation of the same computation then runs, e.g. to compare
#: the two).
_USE_KERNELS = jit.ENABLED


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
class ContactWrenchSolution(LazyFields):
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
    description: RobotDescription, feet: tuple[str, ...], config: MomentumControllerConfig
) -> _SupportConstants:
    """The cached :class:`_SupportConstants` of ``feet`` (built on first use): the friction
    pyramid of μ × ``friction_margin`` with ``friction_basis_per_corner`` edges at the sole
    corners inset by ``cop_margin_m``."""
    mu = description.friction_coefficient * config.friction_margin
    count, margin_m = config.friction_basis_per_corner, config.cop_margin_m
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
    gravity_wrench, weights = _gravity_and_weights(dynamics.mass_kg, inputs.respected, config)
    # ξ_d = ḣ_d − [m g; 0]: only the vertical force differs from ḣ_d.
    target = np.concatenate([inputs.linear_momentum_rate_n, inputs.angular_momentum_rate_nm])
    target[2] -= gravity_wrench[2]
    return gravity_wrench, target, weights


def _gravity_and_weights(
    mass_kg: float, respected: RespectedMomentum, config: MomentumControllerConfig
) -> tuple[np.ndarray, np.ndarray]:
    """[m g; 0] and the diagonal of W, shared and read-only."""
    gravity_wrench = _GRAVITY_WRENCHES.get(mass_kg)
    if gravity_wrench is None:
        gravity_wrench = _read_only(
            np.array([0.0, 0.0, mass_kg * GRAVITY_IN_WORLD[2], 0.0, 0.0, 0.0])
        )
        if len(_GRAVITY_WRENCHES) > 64:
            _GRAVITY_WRENCHES.clear()
        _GRAVITY_WRENCHES[mass_kg] = gravity_wrench
    weights_key = (respected, config.respected_weight)
    weights = _RESPECTED_WEIGHTS.get(weights_key)
    if weights is None:
        weights = _read_only(respected_weights(respected, config.respected_weight))
        _RESPECTED_WEIGHTS[weights_key] = weights
    return gravity_wrench, weights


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
    constants = _support_constants(description, feet, config)
    n_c, n_e = constants.n_corners, constants.n_edges
    m = n_c * n_e
    kins = [dynamics.feet[name] for name in feet]
    # ρ₀: min_normal_force_n per foot, spread evenly over its n_c n_e columns (world z of β_e).
    per_column = config.min_normal_force_n / m
    if _USE_KERNELS:
        basis, readout, corners, rho0, origins = kernels.k_stage1_problem(
            tuple(k.rotation_in_world for k in kins),
            tuple(k.position_in_world_m for k in kins),
            dynamics.com_position_in_world_m,
            constants.corners_in_sole,
            constants.edges_in_sole,
            per_column,
        )
        return _problem_of_kernel(
            feet, target, weights, config, gravity_wrench, basis, readout, corners, rho0, origins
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

    def first_free_mask(self, n_rho: int) -> np.ndarray:
        """:attr:`first_free`, or no column if there is none of this size (do not write)."""
        first_free = self.first_free
        if first_free is None or first_free.shape != (n_rho,):
            return _no_columns(n_rho)
        return first_free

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
#: The trailing arguments of :func:`.kernels.k_spread_weights_dual`.
_DUAL_KERNEL_CONSTANTS = (
    _DUAL_MAX_ITERATIONS,
    _DUAL_MAX_CONDITION,
    _DUAL_SIGN_TOLERANCE,
    _ADMISSIBLE_TOLERANCE,
)
#: The trailing arguments of :func:`.kernels.k_solve_stage1`.
STAGE1_KERNEL_CONSTANTS = (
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
        status, spread, target = kernels.k_spread_weights_dual(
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
        solved, first, first_free = kernels.k_nnls(
            weighted, weighted_target, first_free, 50 * n_rho
        )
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
            status, spread, _ = kernels.k_spread_weights_dual(
                basis, _zeros(n_rho), best, delta, warm_start.free, False, *_DUAL_KERNEL_CONSTANTS
            )
        if status == 0:
            # [K Φ; √ε I] ρ' ≈ [K w*; 0]: the √ε I block is the same for every tick.
            a = np.concatenate(
                [LEXICOGRAPHIC_WEIGHT * basis, _root_regularizer(n_rho, problem.regularization)]
            )
            b = np.zeros(6 + n_rho)
            np.multiply(best, LEXICOGRAPHIC_WEIGHT, out=b[:6])
            status, spread, _ = kernels.k_nnls(a, b, warm_start.free, 50 * n_rho)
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
    (:func:`.kernels.k_solve_stage1`, the same arithmetic bit for bit); when one of its NNLS
    does not settle, the whole solve goes through :func:`_solve_with_kernels` (SciPy's NNLS).
    """
    readout = problem.readout
    if readout is None:  # a problem built by hand, without the readout: the long way
        return _solve_with_kernels(problem, warm_start, full_target, delta)
    assert warm_start.free is not None
    result = kernels.k_solve_stage1(
        problem.basis,
        problem.minimum_weights,
        full_target,
        problem.weights,
        delta,
        warm_start.free,
        warm_start.admissible,
        warm_start.first_free_mask(problem.basis.shape[1]),
        _root_regularizer(problem.basis.shape[1], problem.regularization),
        problem.gravity_wrench,
        readout,
        problem.corners_in_world,
        *STAGE1_KERNEL_CONSTANTS,
    )
    return _finish_solve(problem, warm_start, full_target, delta, result)


def _finish_solve(
    problem: ContactWrenchProblem,
    warm_start: ContactWrenchWarmStart,
    full_target: np.ndarray,
    delta: float,
    result: tuple[Any, ...],
) -> ContactWrenchSolution:
    """The solution of :func:`.kernels.k_solve_stage1`'s ``result``, with the warm start updated;
    :func:`_solve_with_kernels` if an NNLS of the kernel did not settle."""
    if result[0] < 0:
        return _solve_with_kernels(problem, warm_start, full_target, delta)
    return accept_kernel_solution(warm_start, problem.feet, result)


def accept_kernel_solution(
    warm_start: ContactWrenchWarmStart, feet: tuple[str, ...], result: tuple[Any, ...]
) -> ContactWrenchSolution:
    """The solution of a settled :func:`.kernels.k_solve_stage1` ``result`` (status ≥ 0), with
    ``warm_start`` moved on as :func:`solve_contact_wrench` does."""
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
    warm_start.free = free
    warm_start.all_free = all_free
    warm_start.admissible = admissible
    if status == kernels.FIRST_STEP_SOLVED:
        warm_start.first_free = new_first_free
    return frozen_with_lazy_fields(
        ContactWrenchSolution,
        {
            "weights": rho,
            "admissible_momentum_rate": admissible_rate,
            "cop_in_world_m": net_cop if has_net else None,
            "foot_wrenches": per_foot[:, :6],
        },
        _LAZY_REACTIONS,
        _reactions,
        feet,
        per_foot,
        cops,
    )


#: The field of a kernel's :class:`ContactWrenchSolution` computed when first read.
_LAZY_REACTIONS = frozenset(("reactions",))


def _reactions(
    feet: tuple[str, ...], per_foot: np.ndarray, cops: np.ndarray
) -> dict[str, dict[str, FootReaction]]:
    """``{"reactions": ...}`` of the kernel's per-foot readout and CoPs."""
    n_feet = per_foot.shape[0]
    corner_forces = per_foot[:, 6:].reshape(n_feet, -1, 3)
    return {
        "reactions": {
            name: frozen_from_fields(
                FootReaction,
                {
                    "force_in_world_n": per_foot[i, :3],
                    "torque_at_sole_in_world_nm": per_foot[i, 3:6],
                    "cop_in_world_m": cops[i],
                    "corner_forces_in_world_n": corner_forces[i],
                },
            )
            for i, name in enumerate(feet)
        }
    }


def stage1_kernel_arguments(
    description: RobotDescription,
    dynamics: DynamicsSnapshot,
    inputs: MomentumInputs,
    config: MomentumControllerConfig,
    warm_start: ContactWrenchWarmStart,
) -> tuple[Any, ...]:
    """The first 14 arguments of :func:`.kernels.k_stage1` for the supporting feet of
    ``inputs`` (at least one), with ``warm_start`` matched to them. The remaining arguments
    are :data:`STAGE1_KERNEL_CONSTANTS`."""
    feet = inputs.support_feet
    static = _stage1_static(description, dynamics.mass_kg, feet, inputs.respected, config)
    corners, edges, per_column, delta, root_regularizer, gravity_wrench, weights, n_rho = static
    # ξ_d = ḣ_d − [m g; 0]: only the vertical force differs from ḣ_d.
    target = np.concatenate([inputs.linear_momentum_rate_n, inputs.angular_momentum_rate_nm])
    target[2] -= gravity_wrench[2]
    warm_start.match(feet, n_rho)
    assert warm_start.free is not None
    kins = [dynamics.feet[name] for name in feet]
    arguments = (
        tuple([k.rotation_in_world for k in kins]),
        tuple([k.position_in_world_m for k in kins]),
        dynamics.com_position_in_world_m,
        corners,
        edges,
        per_column,
        target,
        weights,
        delta,
        warm_start.free,
        warm_start.admissible,
        warm_start.first_free_mask(n_rho),
        root_regularizer,
        gravity_wrench,
    )
    return arguments


#: Per (description, mass, feet, respected, config): what :func:`stage1_kernel_arguments` takes
#: from the configuration (the objects are kept, so that the identity checks are sound).
_STAGE1_STATIC: dict[tuple[int, float, tuple[str, ...], RespectedMomentum, int], tuple[Any, ...]]
_STAGE1_STATIC = {}


def _stage1_static(
    description: RobotDescription,
    mass_kg: float,
    feet: tuple[str, ...],
    respected: RespectedMomentum,
    config: MomentumControllerConfig,
) -> tuple[Any, ...]:
    """The tick-invariant arguments of stage 1's kernel for one support set (cached)."""
    key = (id(description), mass_kg, feet, respected, id(config))
    cached = _STAGE1_STATIC.get(key)
    if cached is not None and cached[-2] is description and cached[-1] is config:
        return cached[:-2]
    constants = _support_constants(description, feet, config)
    m = constants.n_corners * constants.n_edges
    n_rho = len(feet) * m
    gravity_wrench, weights = _gravity_and_weights(mass_kg, respected, config)
    regularization = config.force_regularization
    static = (
        constants.corners_in_sole,
        constants.edges_in_sole,
        config.min_normal_force_n / m,
        regularization / LEXICOGRAPHIC_WEIGHT**2,
        _root_regularizer(n_rho, regularization),
        gravity_wrench,
        weights,
        n_rho,
    )
    if len(_STAGE1_STATIC) > 64:
        _STAGE1_STATIC.clear()
    _STAGE1_STATIC[key] = (*static, description, config)
    return static


def build_and_solve_contact_wrench(
    description: RobotDescription,
    dynamics: DynamicsSnapshot,
    inputs: MomentumInputs,
    config: MomentumControllerConfig,
    warm_start: ContactWrenchWarmStart,
) -> tuple[ContactWrenchProblem, ContactWrenchSolution]:
    """:func:`build_contact_wrench_problem`, then :func:`solve_contact_wrench` from
    ``warm_start``; with the compiled kernels both are one call (:func:`.kernels.k_stage1`: the
    same numbers, bit for bit)."""
    feet = inputs.support_feet
    if not _USE_KERNELS or not feet:
        problem = build_contact_wrench_problem(description, dynamics, inputs, config)
        return problem, solve_contact_wrench(problem, warm_start)
    arguments = stage1_kernel_arguments(description, dynamics, inputs, config, warm_start)
    basis, readout, corners, rho0, origins, *result = kernels.k_stage1(
        *arguments, *STAGE1_KERNEL_CONSTANTS
    )
    target, weights, delta, gravity_wrench = arguments[6], arguments[7], arguments[8], arguments[13]
    problem = _problem_of_kernel(
        feet, target, weights, config, gravity_wrench, basis, readout, corners, rho0, origins
    )
    return problem, _finish_solve(problem, warm_start, target, delta, tuple(result))


def _problem_of_kernel(
    feet: tuple[str, ...],
    target: np.ndarray,
    weights: np.ndarray,
    config: MomentumControllerConfig,
    gravity_wrench: np.ndarray,
    basis: np.ndarray,
    readout: np.ndarray,
    corners: np.ndarray,
    rho0: np.ndarray,
    origins: np.ndarray,
) -> ContactWrenchProblem:
    """The problem of :func:`.kernels.k_stage1_problem`'s arrays."""
    n_e = config.friction_basis_per_corner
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
    admissible, per_foot, cops, net_cop, has_net = kernels.k_solution(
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
