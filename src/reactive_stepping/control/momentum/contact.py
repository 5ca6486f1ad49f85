"""Admissible contact wrenches (paper stage 1): friction-pyramid basis forces at the sole corners.

Each supporting foot's ground reaction is a non-negative combination ρ ≥ 0 of unit forces β_e
(the edges of a friction pyramid inscribed in the cone of coefficient μ) applied at its sole
corners c_j (inset by a CoP margin). Any such combination keeps the foot's CoP inside the inset
sole and its force inside the friction cone. For foot i with sole origin o, rotation R, and the
CoM at r_G, the column (j, e) of

- the wrench about the CoM, Φ (6, n_ρ): [R β_e; (o + R c_j − r_G) × R β_e];
- the wrench about the sole origin, world axes, B (6 n_feet, n_ρ, block diagonal):
  [R β_e; (R c_j) × R β_e], the dual of the sole's LOCAL_WORLD_ALIGNED twist, so that the
  generalised contact force is Σ_i J_iᵀ w_i = J_sᵀ B ρ.

The total wrench on the robot is Φ ρ + [m g; 0] = ḣ (Newton-Euler about the CoM).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...model.description import FootDescription
from ...model.dynamics import DynamicsSnapshot


def friction_pyramid_edges(mu: float, count: int) -> np.ndarray:
    """Unit edges (count, 3) of a friction pyramid inscribed in the cone of coefficient ``mu``:
    β_e = normalise(μ cos θ_e, μ sin θ_e, 1), θ_e = 2π e / count, sole frame."""
    angles = 2.0 * np.pi * np.arange(count) / count
    edges = np.column_stack([mu * np.cos(angles), mu * np.sin(angles), np.ones(count)])
    return edges / np.linalg.norm(edges, axis=1, keepdims=True)


def inset_sole_corners(foot: FootDescription, margin_m: float) -> np.ndarray:
    """The sole corners (4, 3) moved ``margin_m`` inward along both sole axes, sole frame."""
    a = max(foot.sole_half_length_m - margin_m, 0.0)
    b = max(foot.sole_half_width_m - margin_m, 0.0)
    return np.array([[a, b, 0.0], [-a, b, 0.0], [-a, -b, 0.0], [a, -b, 0.0]])


@dataclass(frozen=True)
class FootReaction:
    """One supporting foot's ground reaction (world axes).

    Attributes:
        force_in_world_n: total force (3,).
        torque_at_sole_in_world_nm: moment about the sole-frame origin (3,).
        cop_in_world_m: centre of pressure on the sole plane (3,).
    """

    force_in_world_n: np.ndarray
    torque_at_sole_in_world_nm: np.ndarray
    cop_in_world_m: np.ndarray

    @property
    def wrench(self) -> np.ndarray:
        """[force; moment about the sole origin] (6,)."""
        return np.concatenate([self.force_in_world_n, self.torque_at_sole_in_world_nm])


@dataclass(frozen=True)
class ContactBasis:
    """The basis forces of the supporting feet at one state.

    Attributes:
        feet: supporting feet, in column-block order.
        about_com: Φ (6, n_ρ).
        at_soles: B (6 n_feet, n_ρ), block diagonal.
        minimum_weights: ρ₀ (n_ρ,): each foot's minimum normal force spread evenly over its
            columns (ρ ≥ ρ₀ gives every supporting foot at least that normal force).
        sole_origins_in_world_m: (n_feet, 3); sole_normals_in_world: (n_feet, 3).
    """

    feet: tuple[str, ...]
    about_com: np.ndarray
    at_soles: np.ndarray
    minimum_weights: np.ndarray
    sole_origins_in_world_m: np.ndarray
    sole_normals_in_world: np.ndarray

    @property
    def size(self) -> int:
        return self.about_com.shape[1]

    def reactions(self, rho: np.ndarray) -> dict[str, FootReaction]:
        """Per foot: force, moment about the sole origin and CoP, from the weights ρ."""
        wrenches = (self.at_soles @ rho).reshape(-1, 6)
        out = {}
        # A few numbers per foot: plain floats (numpy's per-operation cost would dominate).
        normals = self.sole_normals_in_world.tolist()
        origins = self.sole_origins_in_world_m.tolist()
        for i, foot in enumerate(self.feet):
            force, torque = wrenches[i, :3], wrenches[i, 3:]
            fx, fy, fz, tx, ty, tz = wrenches[i].tolist()
            nx, ny, nz = normals[i]
            ox, oy, oz = origins[i]
            fn = nx * fx + ny * fy + nz * fz
            # The point of the sole plane about which the tangential moment vanishes:
            # o + (n × τ) / (n · f).
            if fn > 1e-9:
                cop = [
                    ox + (ny * tz - nz * ty) / fn,
                    oy + (nz * tx - nx * tz) / fn,
                    oz + (nx * ty - ny * tx) / fn,
                ]
            else:
                cop = [ox, oy, oz]
            out[foot] = FootReaction(force, torque, np.array(cop))
        return out


def skew(vector: np.ndarray) -> np.ndarray:
    """[v]× (3, 3): skew(v) @ u = v × u."""
    x, y, z = vector.tolist()
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


@dataclass(frozen=True)
class SoleBasis:
    """One foot's basis forces in its sole frame: columns (corner j, edge e).

    Attributes:
        forces: F (3, n_c n_e), column (j, e) = β_e.
        moments: T (3, n_c n_e), column (j, e) = c_j × β_e (about the sole origin).
        forces_and_moments: [F, T] (3, 2 n_c n_e), rotated to the world in one product.
    """

    forces: np.ndarray
    moments: np.ndarray
    forces_and_moments: np.ndarray

    @classmethod
    def of(cls, corners_in_sole: np.ndarray, edges_in_sole: np.ndarray) -> SoleBasis:
        n_e = edges_in_sole.shape[0]
        forces = np.tile(edges_in_sole, (corners_in_sole.shape[0], 1))
        levers = np.repeat(corners_in_sole, n_e, axis=0)
        moments = np.cross(levers, forces)
        return cls(forces.T.copy(), moments.T.copy(), np.hstack([forces.T, moments.T]))


def contact_basis(
    dynamics: DynamicsSnapshot,
    feet: tuple[str, ...],
    soles: dict[str, SoleBasis],
    min_normal_force_n: float,
) -> ContactBasis:
    """Φ, B and ρ₀ of ``feet`` at ``dynamics``: with R the sole rotation and d = o − r_G,
    B_i = [R F; R T] and Φ_i = [R F; [d]× R F + R T] (see the module docstring)."""
    if not feet:
        return ContactBasis(
            (), np.zeros((6, 0)), np.zeros((0, 0)), np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3))
        )
    com = dynamics.com_position_in_world_m
    m = soles[feet[0]].forces.shape[1]
    n_rho = m * len(feet)
    about_com = np.empty((6, n_rho))
    at_soles = np.zeros((6 * len(feet), n_rho))
    minimum = np.empty(n_rho)
    origins = np.empty((len(feet), 3))
    normals = np.empty((len(feet), 3))
    for i, name in enumerate(feet):
        kin, sole = dynamics.feet[name], soles[name]
        rot, origin = kin.rotation_in_world, kin.position_in_world_m
        cols = slice(i * m, (i + 1) * m)
        rotated = rot @ sole.forces_and_moments  # [R F, R T]
        force, moment = rotated[:, :m], rotated[:, m:]
        at_soles[6 * i : 6 * i + 3, cols] = force
        at_soles[6 * i + 3 : 6 * i + 6, cols] = moment
        about_com[:3, cols] = force
        np.add(skew(origin - com) @ force, moment, out=about_com[3:, cols])
        # Along the sole normal each unit force pushes β_e,z (sole frame, > 0).
        minimum[cols] = (min_normal_force_n / m) / sole.forces[2]
        origins[i] = origin
        normals[i] = rot[:, 2]
    return ContactBasis(feet, about_com, at_soles, minimum, origins, normals)
