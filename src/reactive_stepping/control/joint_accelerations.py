"""Stage 2: joint accelerations realising the admissible momentum rate (DESIGN.md §3.2).

Unknown: the generalised acceleration v̇ (nv,). Hard equality constraints, the supporting feet do
not accelerate and the admissible momentum rate ḣ_a of stage 1 is produced exactly (the limit of
an infinite momentum weight, which makes stage 3's torques consistent with stage 1's forces):

    J_s v̇ = −J̇_s v,        A_G v̇ = ḣ_a − Ȧ_G v.

Secondary objectives, weighted least squares Σ_t w_t ‖A_t v̇ − b_t‖² + ε ‖v̇‖²:

- swing foot: J_sw v̇ = a_sw − J̇_sw v, a_sw = K_p (T_d ⊖ T) + K_d (v_d − v_sw)
  (T_d ⊖ T: position difference and the rotation vector log(R_d Rᵀ), world frame), its linear
  and angular parts each clipped to a maximum norm: a PD on a far target would otherwise ask
  for hundreds of m/s², which the momentum constraint can only meet by flailing the upper body;
- pelvis upright: ω̇_pelvis = Rᵀ (K_p log(R_d Rᵀ) − K_d ω), R_d = the feet's mean heading, level;
- upper body: θ̈^u = θ̈_d^u (the paper's input);
- posture (weak): θ̈ = K_p (θ_default − θ) − K_d θ̇ for every joint; it only fixes the null space;
- torque (not in the paper): ‖(S (M v̇ + b − Σ J_iᵀ w_i)) / τ_max‖², the stage-3 torques scaled by
  the motor limits, with the stage-1 wrenches w_i. Without it, the hard angular-momentum
  constraint is met by whipping the lightest links (neck, clavicles) at several times their
  torque limits; the clipped torques then no longer produce the planned momentum.

Solved through the KKT system of the equality-constrained least squares,

    [ H   Cᵀ ] [ v̇ ]   [ g ]
    [ C  −δI ] [ λ  ] = [ d ],     H = 2 Σ w_t A_tᵀ A_t + 2 ε I,  g = 2 Σ w_t A_tᵀ b_t,

whose small −δI block keeps it solvable when C loses rank (a stretched knee).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
import scipy.linalg
from scipy.linalg import lapack

from .. import jit
from ..model.dynamics import DynamicsSnapshot, FootKinematics, RobotModel
from . import kernels
from .config import MomentumControllerConfig
from .inputs import MomentumInputs, RespectedMomentum, SwingFootTarget

KKT_DUAL_REGULARIZATION = 1e-12


@dataclass(frozen=True)
class JointAccelerationProblem:
    """Equality-constrained least squares in v̇: min ½ v̇ᵀ H v̇ − gᵀ v̇ s.t. C v̇ = d."""

    hessian: np.ndarray
    gradient: np.ndarray
    constraint_matrix: np.ndarray
    constraint_vector: np.ndarray


def rotation_error(desired: np.ndarray, current: np.ndarray) -> np.ndarray:
    """Rotation vector log(R_d Rᵀ) (world frame): the rotation taking ``current`` to ``desired``."""
    return np.asarray(pin.log3(desired @ current.T))


def clip_norm(vector: np.ndarray, limit: float) -> np.ndarray:
    """``vector`` scaled down to norm ``limit`` if longer (direction kept)."""
    norm = math.sqrt(float(vector @ vector))
    return vector if norm <= limit else vector * (limit / norm)


def level_heading_rotation(rotations: list[np.ndarray]) -> np.ndarray:
    """A level rotation (yaw only) whose heading is the mean of the given frames' x axes."""
    heading_x = 0.0
    heading_y = 0.0
    for r in rotations:
        heading_x += r.item(0, 0)
        heading_y += r.item(1, 0)
    yaw = math.atan2(heading_y, heading_x)
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class _TaskConstants:
    """What stage 2 needs of one configuration that does not change between ticks.

    Attributes:
        config: the configuration (kept, so that the identity check on lookup is sound).
        diagonal: (nv,) diag(2 ε + the selection tasks' 2 w): their whole part of H.
        selection: (nv, 3 + n_u + 2 nv − 6) the selection tasks' part of g is
            ``selection @ [log3(Rᵀ R_d); θ̈_d^u; θ; v] + selection_offset``.
        selection_offset: (nv,) the constant part (posture toward the default pose).
        torque_scale: (nv − 6,) √(2 w_τ) / τ_max.
        torque_scale_column: the same as a column (nv − 6, 1).
        soft: per respected momentum, (√(2 w) of the soft rows as a column, soft rows, hard
            rows) or None if all hard.
        soft_root_weights: per respected momentum, (6,) √(2 w) of each momentum row (0: hard).
    """

    config: MomentumControllerConfig
    diagonal: np.ndarray
    selection: np.ndarray
    selection_offset: np.ndarray
    torque_scale: np.ndarray
    torque_scale_column: np.ndarray
    soft: dict[RespectedMomentum, tuple[np.ndarray, np.ndarray, np.ndarray] | None]
    soft_root_weights: dict[RespectedMomentum, np.ndarray]


class JointAccelerationTasks:
    """Precomputed index maps for assembling stage 2 on one robot.

    The pelvis, upper-body and posture tasks select coordinates of v̇: their part of H is a
    constant diagonal and their part of g one product with a constant matrix (both cached per
    configuration). The dense tasks (torque, swing foot, soft momentum rows) are one stacked
    least squares ``‖A v̇ − b‖²`` with the square roots of their weights folded into the rows
    of A and b, so that their part of H is one ``Aᵀ A`` and of g one ``Aᵀ b``.
    """

    def __init__(self, model: RobotModel) -> None:
        self.model = model
        description = model.description
        self.upper_body_indices = model.velocity_indices(description.upper_body_joints)
        self.default_joint_positions = model.default_joint_positions()
        self.torque_limits_nm = model.torque_limits_nm
        self.nv = model.nv
        self._constants: _TaskConstants | None = None

    def _task_constants(self, config: MomentumControllerConfig) -> _TaskConstants:
        """The :class:`_TaskConstants` of ``config`` (cached for the last configuration)."""
        cached = self._constants
        if cached is not None and cached.config is config:
            return cached
        nv, n_j = self.nv, self.nv - 6
        upper = self.upper_body_indices
        n_u = upper.size
        w_p, w_u, w_q = (
            2.0 * config.pelvis_weight,
            2.0 * config.upper_body_weight,
            2.0 * (config.posture_weight),
        )
        diagonal = np.full(nv, 2.0 * config.acceleration_regularization)
        diagonal[3:6] += w_p
        np.add.at(diagonal, upper, w_u)
        diagonal[6:] += w_q
        # Columns: pelvis rotation error (3), θ̈_d^u (n_u), θ (n_j), v (nv).
        selection = np.zeros((nv, 3 + n_u + n_j + nv))
        selection[3:6, 0:3] = w_p * config.pelvis_kp * np.eye(3)
        selection[3:6, 3 + n_u + n_j + 3 : 3 + n_u + n_j + 6] = -w_p * config.pelvis_kd * np.eye(3)
        np.add.at(selection, (upper, 3 + np.arange(n_u)), w_u)
        joints = np.arange(6, nv)
        selection[joints, 3 + n_u + np.arange(n_j)] = -w_q * config.posture_kp
        selection[joints, 3 + n_u + n_j + joints] = -w_q * config.posture_kd
        offset = np.zeros(nv)
        offset[6:] = w_q * config.posture_kp * self.default_joint_positions
        soft: dict[RespectedMomentum, tuple[np.ndarray, np.ndarray, np.ndarray] | None] = {}
        soft_root_weights: dict[RespectedMomentum, np.ndarray] = {}
        for respected, weights in (
            (RespectedMomentum.LINEAR, config.momentum_weights_linear_respected),
            (RespectedMomentum.ANGULAR, config.momentum_weights_angular_respected),
        ):
            row_weights = np.asarray(weights, dtype=float)
            soft_rows = row_weights > 0.0
            soft_root_weights[respected] = np.where(
                soft_rows, np.sqrt(2.0 * np.maximum(row_weights, 0.0)), 0.0
            )
            soft[respected] = (
                (np.sqrt(2.0 * row_weights[soft_rows])[:, None], soft_rows, ~soft_rows)
                if soft_rows.any()
                else None
            )
        torque_scale = (
            np.sqrt(2.0 * config.torque_weight) / self.torque_limits_nm
            if config.torque_weight > 0.0
            else np.zeros(n_j)
        )
        constants = _TaskConstants(
            config=config,
            diagonal=diagonal,
            selection=selection,
            selection_offset=offset,
            torque_scale=torque_scale,
            torque_scale_column=torque_scale[:, None].copy(),
            soft=soft,
            soft_root_weights=soft_root_weights,
        )
        self._constants = constants
        return constants

    def build(
        self,
        dynamics: DynamicsSnapshot,
        inputs: MomentumInputs,
        admissible_momentum_rate: np.ndarray,
        config: MomentumControllerConfig,
        contact_generalized_force: np.ndarray | None = None,
        support_jacobian: np.ndarray | None = None,
    ) -> JointAccelerationProblem:
        """Assemble H, g, C, d for this tick.

        ``contact_generalized_force`` is Σ J_iᵀ w_i of the stage-1 wrenches; with it, the torque
        term penalises τ(v̇) = S (M v̇ + b − Σ J_iᵀ w_i) relative to the motor limits.
        ``support_jacobian``, if given, is the supporting feet's Jacobians stacked in
        ``inputs.support_feet`` order (the caller has it already).
        """
        constants = self._task_constants(config)
        if _USE_KERNELS:
            return JointAccelerationProblem(
                *kernels.k_build(
                    *_kernel_arguments(
                        self,
                        constants,
                        dynamics,
                        inputs,
                        admissible_momentum_rate,
                        config,
                        contact_generalized_force,
                        support_jacobian,
                    )
                )
            )
        nv = self.nv
        swing = inputs.swing
        soft = constants.soft[inputs.respected]
        support = inputs.support_feet
        bias_minus_admissible = dynamics.centroidal_bias - admissible_momentum_rate

        # The dense tasks, stacked: ‖A v̇ − b‖² adds Aᵀ A to H and Aᵀ b to g.
        # - torque: A = √(2 w) D M[6:], b = √(2 w) D (Σ Jᵀ w − b)[6:], D = 1/τ_max;
        # - swing foot: A = √(2 w) J_sw, b = √(2 w) (a_sw − J̇_sw v);
        # - soft momentum rows r: A = √(2 w_r) A_G[r], b = √(2 w_r) (ḣ_a − Ȧ_G v)[r].
        torque = config.torque_weight > 0.0 and contact_generalized_force is not None
        n_torque = nv - 6 if torque else 0
        n_rows = n_torque + (6 if swing is not None else 0)
        if soft is not None:
            n_rows += soft[0].shape[0]
        rows = np.empty((n_rows, nv))
        rhs = np.empty(n_rows)
        if torque and contact_generalized_force is not None:
            scale = constants.torque_scale_column
            np.multiply(dynamics.mass_matrix[6:], scale, out=rows[:n_torque])
            np.subtract(
                contact_generalized_force[6:], dynamics.nonlinear_effects[6:], out=rhs[:n_torque]
            )
            rhs[:n_torque] *= constants.torque_scale
        k = n_torque
        if swing is not None:
            kin = dynamics.feet[swing.foot]
            root_weight = math.sqrt(2.0 * config.swing_weight)
            np.multiply(kin.jacobian, root_weight, out=rows[k : k + 6])
            rhs[k : k + 6] = _swing_acceleration(swing, kin, config)
            rhs[k : k + 6] -= kin.bias_acceleration
            rhs[k : k + 6] *= root_weight
            k += 6
        if soft is not None:
            root_weights, soft_rows, _ = soft
            np.multiply(dynamics.centroidal_matrix[soft_rows], root_weights, out=rows[k:])
            np.multiply(bias_minus_admissible[soft_rows], root_weights[:, 0], out=rhs[k:])
            np.negative(rhs[k:], out=rhs[k:])  # √(2 w) (ḣ_a − Ȧ_G v)
        if n_rows:
            hessian = rows.T @ rows
            gradient = rows.T @ rhs
        else:
            hessian = np.zeros((nv, nv))
            gradient = np.zeros(nv)
        hessian.flat[:: nv + 1] += constants.diagonal

        # Selection tasks (their H part is constants.diagonal):
        # - pelvis kept level, heading that of the feet: ω̇_pelvis = Kp log3(Rᵀ R_d) − Kd ω in the
        #   pelvis frame (v[3:6] is ω in the pelvis frame and v̇[3:6] = Rᵀ ω̇_world for a free
        #   flyer; Rᵀ log3(R_d Rᵀ) = log3(Rᵀ R_d));
        # - upper body: θ̈^u = θ̈_d^u;
        # - posture (weak): θ̈ = Kp (θ_default − θ) − Kd θ̇.
        gradient += constants.selection @ _selection_task_values(dynamics, inputs)
        gradient += constants.selection_offset

        # Momentum rows: hard (constraints) or soft (weighted objective, above).
        # Constraint right-hand side d = −[J̇_s v ...; Ȧ_G v − ḣ_a].
        if soft is None:
            momentum_rows = dynamics.centroidal_matrix
        else:
            momentum_rows = dynamics.centroidal_matrix[soft[2]]
            bias_minus_admissible = bias_minus_admissible[soft[2]]
        if support_jacobian is None:
            constraint_rows = [dynamics.feet[f].jacobian for f in support]
            constraint_rows.append(momentum_rows)
            constraint_matrix = np.concatenate(constraint_rows)
        else:
            constraint_matrix = np.concatenate([support_jacobian, momentum_rows])
        constraint_rhs = [dynamics.feet[f].bias_acceleration for f in support]
        constraint_rhs.append(bias_minus_admissible)
        constraint_vector = np.concatenate(constraint_rhs)
        np.negative(constraint_vector, out=constraint_vector)
        return JointAccelerationProblem(
            hessian=hessian,
            gradient=gradient,
            constraint_matrix=constraint_matrix,
            constraint_vector=constraint_vector,
        )

    def tick_arguments(
        self,
        dynamics: DynamicsSnapshot,
        inputs: MomentumInputs,
        config: MomentumControllerConfig,
        support_jacobian: np.ndarray | None = None,
        constants: _TaskConstants | None = None,
    ) -> tuple[Any, ...]:
        """This tick's stage-2 data that does not depend on stage 1, for the kernels: the
        arguments of :func:`.kernels.k_build` without ``contact_force`` and with
        ``centroidal_bias`` in place of ``bias_minus_admissible`` (15 values)."""
        if constants is None:
            constants = self._task_constants(config)
        nv = self.nv
        swing = inputs.swing
        if swing is not None:
            kin = dynamics.feet[swing.foot]
            swing_jacobian = kin.jacobian
            swing_rhs = (
                kernels.k_swing_rhs_rotations(  # e_R = log3(R_d Rᵀ) inside, NumPy's/pin's bits
                    swing.position_in_world_m,
                    kin.position_in_world_m,
                    swing.rotation_in_world,
                    kin.rotation_in_world,
                    kernels.transposed_product_matches_numpy(),  # else R_d Rᵀ by BLAS
                    swing.velocity_in_world,
                    kin.velocity_in_world,
                    kin.bias_acceleration,
                    *_swing_gains(config),
                )
                if _USE_KERNELS
                else np.subtract(_swing_acceleration(swing, kin, config), kin.bias_acceleration)
            )
            root_weight = math.sqrt(2.0 * config.swing_weight)
        else:
            swing_jacobian = _empty_rows(nv)
            swing_rhs = _EMPTY
            root_weight = 0.0
        support = inputs.support_feet
        if support_jacobian is None:
            support_jacobian = (
                np.concatenate([dynamics.feet[f].jacobian for f in support])
                if support
                else _empty_rows(nv)
            )
        support_bias = (
            np.concatenate([dynamics.feet[f].bias_acceleration for f in support])
            if len(support) > 1
            else dynamics.feet[support[0]].bias_acceleration
            if support
            else _EMPTY
        )
        return (
            dynamics.mass_matrix,
            dynamics.nonlinear_effects,
            constants.torque_scale,
            swing_jacobian,
            swing_rhs,
            root_weight,
            dynamics.centroidal_matrix,
            dynamics.centroidal_bias,
            constants.soft_root_weights[inputs.respected],
            constants.diagonal,
            constants.selection,
            _selection_task_values(dynamics, inputs),
            constants.selection_offset,
            support_jacobian,
            support_bias,
        )

    def tick_ingredients(
        self,
        dynamics: DynamicsSnapshot,
        inputs: MomentumInputs,
        config: MomentumControllerConfig,
    ) -> tuple[Any, ...]:
        """This tick's stage-2 data that does not depend on stage 1, before any arithmetic, for
        :func:`.kernels.k_momentum_tick` (which derives the swing rhs, the selection task values
        and the stacked J_s, J̇_s v in :func:`.kernels.k_stage2_tick_values`, as
        :meth:`tick_arguments` does before its call). 21 values: M, b, torque scale, the swing
        Jacobian (no rows without a swing foot), its root weight, the swing target and foot
        (R_d, p_d, ... as :func:`.kernels.k_swing_rhs_rotations` takes them; placeholders without
        a swing foot), the swing gains, whether R_d Rᵀ is NumPy's FMA chain, A_G, Ȧ_G v, the soft
        row weights, the selection diagonal, matrix and offset, R_base, the feet's rotations,
        θ̈_d^u, q, v, and the supporting feet's Jacobians and biases (tuples)."""
        constants = self._task_constants(config)
        swing = inputs.swing
        if swing is not None:
            kin = dynamics.feet[swing.foot]
            swing_jacobian = kin.jacobian
            swing_parts: tuple[np.ndarray, ...] = (
                _float_array(swing.position_in_world_m),
                kin.position_in_world_m,
                _float_array(swing.rotation_in_world),
                kin.rotation_in_world,
                _float_array(swing.velocity_in_world),
                kin.velocity_in_world,
                kin.bias_acceleration,
            )
            root_weight = math.sqrt(2.0 * config.swing_weight)
        else:
            swing_jacobian = _empty_rows(self.nv)
            swing_parts = _NO_SWING
            root_weight = 0.0
        feet = dynamics.feet
        support = inputs.support_feet
        return (
            dynamics.mass_matrix,
            dynamics.nonlinear_effects,
            constants.torque_scale,
            swing_jacobian,
            root_weight,
            swing_parts,
            _swing_gains(config),
            kernels.transposed_product_matches_numpy(),
            dynamics.centroidal_matrix,
            dynamics.centroidal_bias,
            constants.soft_root_weights[inputs.respected],
            constants.diagonal,
            constants.selection,
            constants.selection_offset,
            dynamics.base_rotation_in_world,
            tuple([f.rotation_in_world for f in feet.values()]),
            np.asarray(inputs.upper_body_accelerations_radps2, dtype=float),  # any sequence
            dynamics.q,
            dynamics.v,
            tuple([feet[f].jacobian for f in support]),
            tuple([feet[f].bias_acceleration for f in support]),
        )

    def solve(
        self,
        dynamics: DynamicsSnapshot,
        inputs: MomentumInputs,
        admissible_momentum_rate: np.ndarray,
        config: MomentumControllerConfig,
        contact_generalized_force: np.ndarray | None = None,
        support_jacobian: np.ndarray | None = None,
    ) -> np.ndarray:
        """v̇ of this tick: :func:`solve_joint_accelerations` of :meth:`build` (same arguments).

        With the compiled kernels both run in one call (the same arithmetic, bit for bit,
        without handing H, g, C, d back and forth); a singular KKT system goes the long way.
        """
        if _USE_KERNELS:
            arguments = _kernel_arguments(
                self,
                self._task_constants(config),
                dynamics,
                inputs,
                admissible_momentum_rate,
                config,
                contact_generalized_force,
                support_jacobian,
            )
            vdot, info = kernels.k_build_and_solve(KKT_DUAL_REGULARIZATION, *arguments)
            if info == 0:
                return np.asarray(vdot)
        problem = self.build(
            dynamics,
            inputs,
            admissible_momentum_rate,
            config,
            contact_generalized_force,
            support_jacobian,
        )
        return solve_joint_accelerations(problem)


def _kernel_arguments(
    tasks: JointAccelerationTasks,
    constants: _TaskConstants,
    dynamics: DynamicsSnapshot,
    inputs: MomentumInputs,
    admissible_momentum_rate: np.ndarray,
    config: MomentumControllerConfig,
    contact_generalized_force: np.ndarray | None,
    support_jacobian: np.ndarray | None,
) -> tuple[Any, ...]:
    """The arguments of :func:`.kernels.k_build` (and of :func:`.kernels.k_build_and_solve`
    after its first)."""
    torque = config.torque_weight > 0.0 and contact_generalized_force is not None
    tick = tasks.tick_arguments(dynamics, inputs, config, support_jacobian, constants)
    force = (
        contact_generalized_force if torque and contact_generalized_force is not None else _EMPTY
    )
    # tick = (M, b, torque scale, swing J, rhs, weight, A_G, Ȧ_G v, soft weights, ...): insert the
    # contact force after b and turn Ȧ_G v into Ȧ_G v − ḣ_a.
    return (*tick[:2], force, *tick[2:7], tick[7] - admissible_momentum_rate, *tick[8:])


_EMPTY = np.zeros(0)
_EMPTY_ROWS: dict[int, np.ndarray] = {}
#: The swing-foot part of :meth:`JointAccelerationTasks.tick_ingredients` without a swing foot
#: (unused values of the types of a swing foot's).
_NO_SWING = (np.zeros(3), np.zeros(3), np.eye(3), np.eye(3), np.zeros(6), np.zeros(6), np.zeros(6))


def _float_array(values: Any) -> np.ndarray:
    """``values`` as a float64 array (itself if it is one: the usual case, kept cheap)."""
    if type(values) is np.ndarray and values.dtype == _FLOAT:  # == : numba's dtypes are equal
        return values
    return np.ascontiguousarray(values, dtype=float)


_FLOAT = np.dtype(float)


def _empty_rows(nv: int) -> np.ndarray:
    """A shared (0, nv) array."""
    rows = _EMPTY_ROWS.get(nv)
    if rows is None:
        rows = _EMPTY_ROWS[nv] = np.zeros((0, nv))
    return rows


def _selection_task_values(dynamics: DynamicsSnapshot, inputs: MomentumInputs) -> np.ndarray:
    """[log3(Rᵀ R_d); θ̈_d^u; θ; v], the selection tasks' inputs (R_d: the feet's level heading)."""
    rotations = [f.rotation_in_world for f in dynamics.feet.values()]
    if _USE_KERNELS:  # all of it in one compiled call (the same operations, the same bits)
        return kernels.k_selection_task_values(
            dynamics.base_rotation_in_world,
            tuple(rotations),
            np.asarray(inputs.upper_body_accelerations_radps2, dtype=float),  # any sequence
            dynamics.q,
            dynamics.v,
        )
    relative = dynamics.base_rotation_in_world.T @ level_heading_rotation(rotations)
    return np.concatenate(
        [
            pin.log3(relative),  # log3(Rᵀ R_d)
            inputs.upper_body_accelerations_radps2,
            dynamics.q[7:],
            dynamics.v,
        ]
    )


def _swing_acceleration(
    swing: SwingFootTarget, kin: FootKinematics, config: MomentumControllerConfig
) -> list[float]:
    """a_sw = [clip(K_p Δp + K_d Δv); clip(K_p,R log(R_d Rᵀ) + K_d,R Δω)] in plain floats."""
    px, py, pz = (swing.position_in_world_m - kin.position_in_world_m).tolist()
    rx, ry, rz = rotation_error(swing.rotation_in_world, kin.rotation_in_world).tolist()
    vx, vy, vz, wx, wy, wz = (swing.velocity_in_world - kin.velocity_in_world).tolist()
    kp, kd = config.swing_kp, config.swing_kd
    linear = _clip3(
        kp * px + kd * vx, kp * py + kd * vy, kp * pz + kd * vz, config.swing_max_acceleration_mps2
    )
    kp, kd = config.swing_rotation_kp, config.swing_rotation_kd
    angular = _clip3(
        kp * rx + kd * wx,
        kp * ry + kd * wy,
        kp * rz + kd * wz,
        config.swing_max_angular_acceleration_radps2,
    )
    return linear + angular


def _swing_gains(config: MomentumControllerConfig) -> tuple[float, ...]:
    """The swing PD's gains and limits, in :func:`.kernels.k_swing_rhs`'s order."""
    return (
        config.swing_kp,
        config.swing_kd,
        config.swing_max_acceleration_mps2,
        config.swing_rotation_kp,
        config.swing_rotation_kd,
        config.swing_max_angular_acceleration_radps2,
    )


def _clip3(x: float, y: float, z: float, limit: float) -> list[float]:
    """:func:`clip_norm` of the 3-vector (x, y, z), in plain floats."""
    norm = math.sqrt(x * x + y * y + z * z)
    if norm <= limit:
        return [x, y, z]
    scale = limit / norm
    return [x * scale, y * scale, z * scale]


def solve_joint_accelerations(problem: JointAccelerationProblem) -> np.ndarray:
    """Solve the KKT system (LAPACK symmetric indefinite factorisation, Bunch-Kaufman LDLᵀ).

    Only the upper triangle of the KKT matrix is filled: ``dsysv`` reads no other. A singular
    system goes to :func:`scipy.linalg.solve`, which raises as before.
    """
    hessian = problem.hessian
    constraints = problem.constraint_matrix
    nv = hessian.shape[0]
    nc = constraints.shape[0]
    if _USE_KERNELS:
        vdot, info = kernels.k_solve(
            hessian,
            constraints,
            problem.gradient,
            problem.constraint_vector,
            KKT_DUAL_REGULARIZATION,
        )
        if info == 0:
            return np.asarray(vdot)
    # Fortran-ordered, so that LAPACK factorises it in place (no transpose copy by the wrapper).
    kkt = np.zeros((nv + nc, nv + nc), order="F")
    kkt[:nv, :nv] = hessian
    kkt[:nv, nv:] = constraints.T
    kkt.flat[nv * (nv + nc + 1) :: nv + nc + 1] = -KKT_DUAL_REGULARIZATION
    rhs = np.concatenate([problem.gradient, problem.constraint_vector])
    _, _, solution, info = lapack.dsysv(kkt, rhs, lower=0, overwrite_a=1, overwrite_b=1)
    if info != 0:
        n = nv + nc
        full = np.zeros((n, n))
        full[nv:, :nv] = constraints
        full[:nv, :nv] = hessian
        full[:nv, nv:] = constraints.T
        full[nv:, nv:] = -KKT_DUAL_REGULARIZATION * np.eye(nc)
        rhs = np.concatenate([problem.gradient, problem.constraint_vector])
        solution = scipy.linalg.solve(full, rhs, assume_a="sym", check_finite=False)
    return np.array(solution[:nv])


#: Whether stage 2 runs its compiled kernels (:mod:`.kernels`; ``REACTIVE_STEPPING_JIT=0``: the
#: NumPy code).
_USE_KERNELS = jit.ENABLED
