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

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import scipy.linalg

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
    norm = float(np.linalg.norm(vector))
    return vector if norm <= limit else vector * (limit / norm)


def level_heading_rotation(rotations: list[np.ndarray]) -> np.ndarray:
    """A level rotation (yaw only) whose heading is the mean of the given frames' x axes."""
    heading = np.sum([r[:, 0] for r in rotations], axis=0)
    yaw = float(np.arctan2(heading[1], heading[0]))
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class JointAccelerationTasks:
    """Precomputed index maps for assembling stage 2 on one robot."""

    def __init__(self, model: RobotModel) -> None:
        self.model = model
        description = model.description
        self.upper_body_indices = model.velocity_indices(description.upper_body_joints)
        self.default_joint_positions = model.default_joint_positions()
        self.torque_limits_nm = model.torque_limits_nm
        self.nv = model.nv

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
        rows_a: list[np.ndarray] = []
        rows_b: list[np.ndarray] = []
        weights: list[float] = []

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
            rows_a.append(kin.jacobian)
            rows_b.append(a_sw - kin.bias_acceleration)
            weights.append(config.swing_weight)

        # Pelvis kept level, heading that of the feet. v[3:6] is ω in the pelvis frame and, for a
        # free flyer, v̇[3:6] = Rᵀ ω̇_world.
        rot = dynamics.base_rotation_in_world
        desired = level_heading_rotation([k.rotation_in_world for k in dynamics.feet.values()])
        omega_world = rot @ v[3:6]
        alpha_world = (
            config.pelvis_kp * rotation_error(desired, rot) - config.pelvis_kd * omega_world
        )
        pelvis_a = np.zeros((3, nv))
        pelvis_a[:, 3:6] = np.eye(3)
        rows_a.append(pelvis_a)
        rows_b.append(rot.T @ alpha_world)
        weights.append(config.pelvis_weight)

        n_u = self.upper_body_indices.size
        upper_a = np.zeros((n_u, nv))
        upper_a[np.arange(n_u), self.upper_body_indices] = 1.0
        rows_a.append(upper_a)
        rows_b.append(np.asarray(inputs.upper_body_accelerations_radps2, dtype=float))
        weights.append(config.upper_body_weight)

        joints_q = dynamics.q[7:]
        joints_v = v[6:]
        posture_a = np.zeros((nv - 6, nv))
        posture_a[:, 6:] = np.eye(nv - 6)
        rows_a.append(posture_a)
        rows_b.append(
            config.posture_kp * (self.default_joint_positions - joints_q)
            - config.posture_kd * joints_v
        )
        weights.append(config.posture_weight)

        if config.torque_weight > 0.0 and contact_generalized_force is not None:
            scale = 1.0 / self.torque_limits_nm[:, None]
            rows_a.append(scale * dynamics.mass_matrix[6:])
            rows_b.append(
                scale[:, 0] * (contact_generalized_force[6:] - dynamics.nonlinear_effects[6:])
            )
            weights.append(config.torque_weight)

        momentum_rhs = admissible_momentum_rate - dynamics.centroidal_bias
        soft = np.asarray(
            config.momentum_weights_linear_respected
            if inputs.respected is RespectedMomentum.LINEAR
            else config.momentum_weights_angular_respected,
            dtype=float,
        )
        soft_rows = soft > 0.0
        if np.any(soft_rows):
            rows_a.append(dynamics.centroidal_matrix[soft_rows])
            rows_b.append(momentum_rhs[soft_rows])
            weights.append(1.0)  # per-row weights folded in below
        hessian = 2.0 * config.acceleration_regularization * np.eye(nv)
        gradient = np.zeros(nv)
        for a, b, w in zip(rows_a, rows_b, weights, strict=True):
            if a is rows_a[-1] and np.any(soft_rows):
                wa = soft[soft_rows][:, None] * a
                hessian += 2.0 * (a.T @ wa)
                gradient += 2.0 * (wa.T @ b)
                continue
            hessian += 2.0 * w * (a.T @ a)
            gradient += 2.0 * w * (a.T @ b)

        constraint_rows = [dynamics.feet[f].jacobian for f in inputs.support_feet]
        constraint_rhs = [-dynamics.feet[f].bias_acceleration for f in inputs.support_feet]
        hard_rows = ~soft_rows
        constraint_rows.append(dynamics.centroidal_matrix[hard_rows])
        constraint_rhs.append(momentum_rhs[hard_rows])
        return JointAccelerationProblem(
            hessian=hessian,
            gradient=gradient,
            constraint_matrix=np.vstack(constraint_rows),
            constraint_vector=np.concatenate(constraint_rhs),
        )


def solve_joint_accelerations(problem: JointAccelerationProblem) -> np.ndarray:
    """Solve the KKT system (LAPACK symmetric indefinite factorisation)."""
    nv = problem.hessian.shape[0]
    nc = problem.constraint_matrix.shape[0]
    kkt = np.zeros((nv + nc, nv + nc))
    kkt[:nv, :nv] = problem.hessian
    kkt[:nv, nv:] = problem.constraint_matrix.T
    kkt[nv:, :nv] = problem.constraint_matrix
    kkt[nv:, nv:] = -KKT_DUAL_REGULARIZATION * np.eye(nc)
    rhs = np.concatenate([problem.gradient, problem.constraint_vector])
    solution = scipy.linalg.solve(kkt, rhs, assume_a="sym", check_finite=False)
    return solution[:nv]
