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

import numpy as np
import pinocchio as pin
import scipy.linalg
from scipy.linalg import lapack

from ..model.dynamics import DynamicsSnapshot, RobotModel
from .config import MomentumControllerConfig
from .inputs import MomentumInputs, RespectedMomentum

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
        heading_x += float(r[0, 0])
        heading_y += float(r[1, 0])
    yaw = math.atan2(heading_y, heading_x)
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class _TaskConstants:
    """What stage 2 needs of one configuration that does not change between ticks.

    Attributes:
        config: the configuration (kept, so that the identity check on lookup is sound).
        diagonal: (nv, nv) diag(2 ε + the selection tasks' 2 w): their whole part of H.
        selection: (nv, 3 + n_u + 2 nv − 6) the selection tasks' part of g is
            ``selection @ [log3(Rᵀ R_d); θ̈_d^u; θ; v] + selection_offset``.
        selection_offset: (nv,) the constant part (posture toward the default pose).
        torque_scale: (nv − 6,) √(2 w_τ) / τ_max.
        soft: per respected momentum, (row weights, soft rows, hard rows) or None if all hard.
    """

    config: MomentumControllerConfig
    diagonal: np.ndarray
    selection: np.ndarray
    selection_offset: np.ndarray
    torque_scale: np.ndarray
    soft: dict[RespectedMomentum, tuple[np.ndarray, np.ndarray, np.ndarray] | None]


class JointAccelerationTasks:
    """Precomputed index maps for assembling stage 2 on one robot.

    The pelvis, upper-body and posture tasks select coordinates of v̇: their part of H is a
    constant diagonal and their part of g one product with a constant matrix (both cached per
    configuration); only the swing, torque and soft-momentum terms are dense products per tick.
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
        for respected, weights in (
            (RespectedMomentum.LINEAR, config.momentum_weights_linear_respected),
            (RespectedMomentum.ANGULAR, config.momentum_weights_angular_respected),
        ):
            row_weights = np.asarray(weights, dtype=float)
            soft_rows = row_weights > 0.0
            soft[respected] = (
                (row_weights[soft_rows], soft_rows, ~soft_rows) if soft_rows.any() else None
            )
        constants = _TaskConstants(
            config=config,
            diagonal=np.diag(diagonal),
            selection=selection,
            selection_offset=offset,
            torque_scale=np.sqrt(2.0 * config.torque_weight) / self.torque_limits_nm
            if config.torque_weight > 0.0
            else np.zeros(n_j),
            soft=soft,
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
    ) -> JointAccelerationProblem:
        """Assemble H, g, C, d for this tick.

        ``contact_generalized_force`` is Σ J_iᵀ w_i of the stage-1 wrenches; with it, the torque
        term penalises τ(v̇) = S (M v̇ + b − Σ J_iᵀ w_i) relative to the motor limits.
        """
        constants = self._task_constants(config)
        v = dynamics.v

        # Torque task (dense): with A = √(2 w) D M[6:], b = √(2 w) D (Σ Jᵀ w − b)[6:], D = 1/τ_max,
        # it adds Aᵀ A to H and Aᵀ b to g.
        if config.torque_weight > 0.0 and contact_generalized_force is not None:
            scale = constants.torque_scale
            rows = dynamics.mass_matrix[6:] * scale[:, None]
            hessian = rows.T @ rows
            hessian += constants.diagonal
            gradient = rows.T @ (
                scale * (contact_generalized_force[6:] - dynamics.nonlinear_effects[6:])
            )
        else:
            hessian = constants.diagonal.copy()
            gradient = np.zeros(self.nv)

        # Selection tasks (their H part is constants.diagonal):
        # - pelvis kept level, heading that of the feet: ω̇_pelvis = Kp log3(Rᵀ R_d) − Kd ω in the
        #   pelvis frame (v[3:6] is ω in the pelvis frame and v̇[3:6] = Rᵀ ω̇_world for a free
        #   flyer; Rᵀ log3(R_d Rᵀ) = log3(Rᵀ R_d));
        # - upper body: θ̈^u = θ̈_d^u;
        # - posture (weak): θ̈ = Kp (θ_default − θ) − Kd θ̇.
        rot = dynamics.base_rotation_in_world
        desired = level_heading_rotation([k.rotation_in_world for k in dynamics.feet.values()])
        task_values = np.concatenate(
            [
                rotation_error(rot.T, desired.T),  # log3(Rᵀ R_d)
                inputs.upper_body_accelerations_radps2,
                dynamics.q[7:],
                v,
            ]
        )
        gradient += constants.selection @ task_values
        gradient += constants.selection_offset

        if inputs.swing is not None:
            target = inputs.swing
            kin = dynamics.feet[target.foot]
            pos_err = target.position_in_world_m - kin.position_in_world_m
            rot_err = rotation_error(target.rotation_in_world, kin.rotation_in_world)
            vel_err = target.velocity_in_world - kin.velocity_in_world
            a_sw = np.concatenate(
                [
                    clip_norm(
                        config.swing_kp * pos_err + config.swing_kd * vel_err[:3],
                        config.swing_max_acceleration_mps2,
                    ),
                    clip_norm(
                        config.swing_rotation_kp * rot_err + config.swing_rotation_kd * vel_err[3:],
                        config.swing_max_angular_acceleration_radps2,
                    ),
                ]
            )
            root_weight = math.sqrt(2.0 * config.swing_weight)
            weighted_jacobian = root_weight * kin.jacobian
            hessian += weighted_jacobian.T @ weighted_jacobian
            gradient += weighted_jacobian.T @ (root_weight * (a_sw - kin.bias_acceleration))

        # Momentum rows: hard (constraints) or soft (weighted objective), per configuration.
        # Constraint right-hand side d = −[J̇_s v ...; Ȧ_G v − ḣ_a].
        support = inputs.support_feet
        bias_minus_admissible = dynamics.centroidal_bias - admissible_momentum_rate
        soft = constants.soft[inputs.respected]
        if soft is None:
            momentum_rows = dynamics.centroidal_matrix
        else:
            row_weights, soft_rows, hard_rows = soft
            a = dynamics.centroidal_matrix[soft_rows]
            wa = row_weights[:, None] * a
            hessian += 2.0 * (a.T @ wa)
            gradient -= 2.0 * (wa.T @ bias_minus_admissible[soft_rows])
            momentum_rows = dynamics.centroidal_matrix[hard_rows]
            bias_minus_admissible = bias_minus_admissible[hard_rows]
        constraint_rows = [dynamics.feet[f].jacobian for f in support]
        constraint_rows.append(momentum_rows)
        constraint_rhs = [dynamics.feet[f].bias_acceleration for f in support]
        constraint_rhs.append(bias_minus_admissible)
        return JointAccelerationProblem(
            hessian=hessian,
            gradient=gradient,
            constraint_matrix=np.concatenate(constraint_rows),
            constraint_vector=-np.concatenate(constraint_rhs),
        )


def solve_joint_accelerations(problem: JointAccelerationProblem) -> np.ndarray:
    """Solve the KKT system (LAPACK symmetric indefinite factorisation, Bunch-Kaufman LDLᵀ).

    Only the upper triangle of the KKT matrix is filled: ``dsysv`` reads no other. A singular
    system goes to :func:`scipy.linalg.solve`, which raises as before.
    """
    hessian = problem.hessian
    constraints = problem.constraint_matrix
    nv = hessian.shape[0]
    nc = constraints.shape[0]
    n = nv + nc
    kkt = np.zeros((n, n))
    kkt[:nv, :nv] = hessian
    kkt[:nv, nv:] = constraints.T
    kkt.flat[nv * (n + 1) :: n + 1] = -KKT_DUAL_REGULARIZATION
    rhs = np.concatenate([problem.gradient, problem.constraint_vector])
    _, _, solution, info = lapack.dsysv(kkt, rhs, lower=0, overwrite_a=1, overwrite_b=1)
    if info != 0:
        kkt[nv:, :nv] = constraints
        kkt[:nv, :nv] = hessian
        kkt[:nv, nv:] = constraints.T
        kkt[nv:, nv:] = -KKT_DUAL_REGULARIZATION * np.eye(nc)
        rhs = np.concatenate([problem.gradient, problem.constraint_vector])
        solution = scipy.linalg.solve(kkt, rhs, assume_a="sym", check_finite=False)
    return np.asarray(solution[:nv])
