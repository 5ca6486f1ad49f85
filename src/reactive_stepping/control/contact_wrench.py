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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import nnls

from ..model.description import FootDescription, RobotDescription
from ..model.dynamics import DynamicsSnapshot
from .config import MomentumControllerConfig
from .inputs import MomentumInputs, RespectedMomentum

GRAVITY_IN_WORLD = np.array([0.0, 0.0, -9.81])
LEXICOGRAPHIC_WEIGHT = 1.0e4


def friction_pyramid_edges(mu: float, count: int) -> np.ndarray:
    """Unit edges (count, 3) of a friction pyramid inscribed in the cone of coefficient ``mu``.

    Edge e is normalise((μ cos θ_e, μ sin θ_e, 1)) with θ_e = 2π e / count in the sole frame.
    """
    angles = 2.0 * np.pi * np.arange(count) / count
    edges = np.column_stack([mu * np.cos(angles), mu * np.sin(angles), np.ones(count)])
    return edges / np.linalg.norm(edges, axis=1, keepdims=True)


def _inset_corners(foot: FootDescription, margin_m: float) -> np.ndarray:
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
    """

    weights: np.ndarray
    admissible_momentum_rate: np.ndarray
    reactions: dict[str, FootReaction]
    cop_in_world_m: np.ndarray | None


def build_contact_wrench_problem(
    description: RobotDescription,
    dynamics: DynamicsSnapshot,
    inputs: MomentumInputs,
    config: MomentumControllerConfig,
) -> ContactWrenchProblem:
    """Assemble Φ, ξ_d and W for the supporting feet of ``inputs``."""
    mu = description.friction_coefficient * config.friction_margin
    edges_in_sole = friction_pyramid_edges(mu, config.friction_basis_per_corner)
    com = dynamics.com_position_in_world_m
    feet = inputs.support_feet
    corners, edges, origins = [], [], []
    for name in feet:
        kin = dynamics.feet[name]
        rot = kin.rotation_in_world
        corners.append(
            kin.position_in_world_m
            + _inset_corners(description.foot(name), config.cop_margin_m) @ rot.T
        )
        edges.append(edges_in_sole @ rot.T)
        origins.append(kin.position_in_world_m)
    n_e = edges_in_sole.shape[0]
    n_c = description.feet[0].sole_corners_in_sole.shape[0]
    corners_arr = np.asarray(corners).reshape(len(feet), n_c, 3)
    edges_arr = np.asarray(edges).reshape(len(feet), n_e, 3)
    # Columns ordered (foot, corner, edge).
    force_cols = np.broadcast_to(edges_arr[:, None, :, :], (len(feet), n_c, n_e, 3))
    lever = np.broadcast_to((corners_arr - com)[:, :, None, :], force_cols.shape)
    torque_cols = np.cross(lever, force_cols)
    basis = np.concatenate([force_cols.reshape(-1, 3), torque_cols.reshape(-1, 3)], axis=1).T
    mg = dynamics.mass_kg * GRAVITY_IN_WORLD
    gravity_wrench = np.concatenate([mg, np.zeros(3)])
    target = inputs.momentum_rate - gravity_wrench
    return ContactWrenchProblem(
        basis=np.ascontiguousarray(basis),
        target=target,
        weights=respected_weights(inputs.respected, config.respected_weight),
        regularization=config.force_regularization,
        feet=feet,
        corners_in_world=corners_arr,
        edges_in_world=edges_arr,
        sole_origins_in_world=np.asarray(origins).reshape(len(feet), 3),
        gravity_wrench=gravity_wrench,
        minimum_weights=_minimum_weights(edges_arr, n_c, config.min_normal_force_n),
    )


def _minimum_weights(edges_in_world: np.ndarray, n_corners: int, force_n: float) -> np.ndarray:
    """ρ₀: ``force_n`` of normal force per foot, spread evenly over its corners and edges."""
    n_feet, n_edges, _ = edges_in_world.shape
    per_column = force_n / (n_corners * n_edges)
    vertical = np.broadcast_to(edges_in_world[:, None, :, 2], (n_feet, n_corners, n_edges))
    return (per_column / vertical).reshape(-1)


def solve_contact_wrench(problem: ContactWrenchProblem) -> ContactWrenchSolution:
    """Solve stage 1 lexicographically with SciPy's active-set NNLS (Lawson-Hanson).

    With ρ = ρ₀ + ρ', where ρ₀ ≥ 0 spreads each supporting foot's minimum normal force evenly
    over its basis columns, and ρ' ≥ 0:

    1. w* = Φ ρ'₁ with ρ'₁ = argmin ‖W (Φ ρ' − (ξ_d − Φ ρ₀))‖²: the closest admissible wrench;
    2. ρ' = argmin K² ‖Φ ρ' − w*‖² + ε ‖ρ'‖²: the most evenly spread weights producing it.

    The regulariser thus never biases ḣ_a (a single regularised solve would, by ε |ρ| / W²).
    """
    n_rho = problem.basis.shape[1]
    if n_rho == 0:  # flight: no admissible wrench but gravity
        return ContactWrenchSolution(np.zeros(0), problem.gravity_wrench.copy(), {}, None)
    rho0 = problem.minimum_weights
    target = problem.target - problem.basis @ rho0
    weighted = problem.weights[:, None] * problem.basis
    first, _ = nnls(weighted, problem.weights * target, maxiter=50 * n_rho)
    best = problem.basis @ first
    a = np.vstack(
        [LEXICOGRAPHIC_WEIGHT * problem.basis, np.sqrt(problem.regularization) * np.eye(n_rho)]
    )
    b = np.concatenate([LEXICOGRAPHIC_WEIGHT * best, np.zeros(n_rho)])
    rho, _ = nnls(a, b, maxiter=50 * n_rho)
    rho = rho + rho0
    admissible = problem.basis @ rho + problem.gravity_wrench
    n_feet, n_c, _ = problem.corners_in_world.shape
    rho_fce = rho.reshape(n_feet, n_c, problem.edges_in_world.shape[1])
    corner_forces = np.einsum("fce,fek->fck", rho_fce, problem.edges_in_world)
    reactions: dict[str, FootReaction] = {}
    total_fz = 0.0
    cop_sum = np.zeros(3)
    for i, name in enumerate(problem.feet):
        forces = corner_forces[i]
        corners = problem.corners_in_world[i]
        force = forces.sum(axis=0)
        torque = np.cross(corners - problem.sole_origins_in_world[i], forces).sum(axis=0)
        fz = forces[:, 2].sum()
        cop = (corners * forces[:, 2:3]).sum(axis=0) / fz if fz > 1e-9 else corners.mean(axis=0)
        reactions[name] = FootReaction(force, torque, cop, forces)
        total_fz += max(fz, 0.0)
        cop_sum += cop * max(fz, 0.0)
    net_cop = cop_sum / total_fz if total_fz > 1e-9 else None
    return ContactWrenchSolution(rho, admissible, reactions, net_cop)
