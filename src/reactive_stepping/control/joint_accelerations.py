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


class JointAccelerationTasks:
    """Precomputed index maps for assembling stage 2 on one robot.

    The pelvis, upper-body and posture tasks select coordinates of v̇, so their part of H is
    diagonal and is added on the diagonal directly (cached per configuration); only the swing,
    torque and soft-momentum terms are dense products.
    """

    def __init__(self, model: RobotModel) -> None:
        self.model = model
        description = model.description
        self.upper_body_indices = model.velocity_indices(description.upper_body_joints)
        self.default_joint_positions = model.default_joint_positions()
        self.torque_limits_nm = model.torque_limits_nm
        self.nv = model.nv
        self._upper_unique = np.unique(self.upper_body_indices).size == self.upper_body_indices.size
        self._diagonal_key: tuple[float, ...] | None = None
        self._diagonal = np.zeros(self.nv)
        self._torque_key: float | None = None
        self._torque_scale = np.zeros(self.nv - 6)

    def _hessian_diagonal(self, config: MomentumControllerConfig) -> np.ndarray:
        """2 ε + the selection tasks' 2 w on the diagonal of H (cached per weights)."""
        key = (
            config.acceleration_regularization,
            config.pelvis_weight,
            config.upper_body_weight,
            config.posture_weight,
        )
        if key != self._diagonal_key:
            diagonal = np.full(self.nv, 2.0 * config.acceleration_regularization)
            diagonal[3:6] += 2.0 * config.pelvis_weight
            np.add.at(diagonal, self.upper_body_indices, 2.0 * config.upper_body_weight)
            diagonal[6:] += 2.0 * config.posture_weight
            self._diagonal = diagonal
            self._diagonal_key = key
        return self._diagonal

    def _torque_row_scale(self, weight: float) -> np.ndarray:
        """√(2 w_τ) / τ_max per actuated joint (cached per weight)."""
        if weight != self._torque_key:
            self._torque_scale = np.sqrt(2.0 * weight) / self.torque_limits_nm
            self._torque_key = weight
        return self._torque_scale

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
        nv = self.nv
        v = dynamics.v
        diagonal = self._hessian_diagonal(config)

        # Torque task (dense): with A = √(2 w) D M[6:], b = √(2 w) D (Σ Jᵀ w − b)[6:], D = 1/τ_max,
        # it adds Aᵀ A to H and Aᵀ b to g.
        if config.torque_weight > 0.0 and contact_generalized_force is not None:
            scale = self._torque_row_scale(config.torque_weight)
            rows = dynamics.mass_matrix[6:] * scale[:, None]
            hessian = rows.T @ rows
            gradient = rows.T @ (
                scale * (contact_generalized_force[6:] - dynamics.nonlinear_effects[6:])
            )
            hessian.flat[:: nv + 1] += diagonal
        else:
            hessian = np.diag(diagonal)
            gradient = np.zeros(nv)

        # Selection tasks: 2 w b on their coordinates of g (their H part is in ``diagonal``).
        # Pelvis kept level, heading that of the feet. v[3:6] is ω in the pelvis frame and, for a
        # free flyer, v̇[3:6] = Rᵀ ω̇_world.
        rot = dynamics.base_rotation_in_world
        desired = level_heading_rotation([k.rotation_in_world for k in dynamics.feet.values()])
        omega_world = rot @ v[3:6]
        alpha_world = (
            config.pelvis_kp * rotation_error(desired, rot) - config.pelvis_kd * omega_world
        )
        gradient[3:6] += (2.0 * config.pelvis_weight) * (rot.T @ alpha_world)
        upper = (2.0 * config.upper_body_weight) * np.asarray(
            inputs.upper_body_accelerations_radps2, dtype=float
        )
        if self._upper_unique:
            gradient[self.upper_body_indices] += upper
        else:
            np.add.at(gradient, self.upper_body_indices, upper)
        gradient[6:] += (2.0 * config.posture_weight) * (
            config.posture_kp * (self.default_joint_positions - dynamics.q[7:])
            - config.posture_kd * v[6:]
        )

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

        momentum_rhs = admissible_momentum_rate - dynamics.centroidal_bias
        soft = np.asarray(
            config.momentum_weights_linear_respected
            if inputs.respected is RespectedMomentum.LINEAR
            else config.momentum_weights_angular_respected,
            dtype=float,
        )
        soft_rows = soft > 0.0
        support = inputs.support_feet
        if soft_rows.any():
            a = dynamics.centroidal_matrix[soft_rows]
            wa = soft[soft_rows][:, None] * a
            hessian += 2.0 * (a.T @ wa)
            gradient += 2.0 * (wa.T @ momentum_rhs[soft_rows])
            hard_rows = ~soft_rows
            momentum_rows = dynamics.centroidal_matrix[hard_rows]
            momentum_rhs = momentum_rhs[hard_rows]
        else:
            momentum_rows = dynamics.centroidal_matrix

        constraint_rows = [dynamics.feet[f].jacobian for f in support]
        constraint_rows.append(momentum_rows)
        constraint_rhs = [-dynamics.feet[f].bias_acceleration for f in support]
        constraint_rhs.append(momentum_rhs)
        return JointAccelerationProblem(
            hessian=hessian,
            gradient=gradient,
            constraint_matrix=np.concatenate(constraint_rows),
            constraint_vector=np.concatenate(constraint_rhs),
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
