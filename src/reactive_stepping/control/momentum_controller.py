"""The momentum controller (paper Sec. II, after Lee & Goswami 2012): inputs -> torques.

    ḣ_d, θ̈_d^u, T_d, v_d, respected
      -> stage 1  admissible foot GRFs / CoPs and ḣ_a      (:mod:`.contact_wrench`)
      -> stage 2  joint accelerations v̇ realising ḣ_a      (:mod:`.joint_accelerations`)
      -> stage 3  torques τ by inverse dynamics            (:mod:`.inverse_dynamics`)

The controller never returns a non-finite torque: if a stage produces NaN or infinity (which a
finite, well-formed input should never cause) the torques fall back to gravity-and-bias
compensation with zero acceleration, and the result says so.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import ControllerError
from ..model.dynamics import DynamicsSnapshot, RobotModel
from .config import MomentumControllerConfig
from .contact_wrench import (
    ContactWrenchSolution,
    build_contact_wrench_problem,
    solve_contact_wrench,
)
from .inputs import MomentumInputs, RespectedMomentum
from .inverse_dynamics import InverseDynamicsResult, inverse_dynamics
from .joint_accelerations import JointAccelerationTasks, solve_joint_accelerations


@dataclass(frozen=True)
class MomentumControlResult:
    """Everything one tick of the momentum controller decided.

    Attributes:
        torques_nm: actuated joint torques (nv − 6,), finite, within limits.
        joint_accelerations: v̇ of stage 2 (nv,).
        contact: stage-1 solution (admissible ḣ_a, per-foot reactions and CoPs).
        inverse_dynamics: stage-3 details.
        stage_times_us: wall time of each stage (µs), keys "stage1", "stage2", "stage3".
        fallback: True if a stage failed numerically and the safe fallback was used.
    """

    torques_nm: np.ndarray
    joint_accelerations: np.ndarray
    contact: ContactWrenchSolution
    inverse_dynamics: InverseDynamicsResult
    stage_times_us: dict[str, float] = field(default_factory=dict)
    fallback: bool = False


class MomentumController:
    """Stages 1-3 for one robot model."""

    def __init__(self, model: RobotModel, config: MomentumControllerConfig | None = None) -> None:
        self.model = model
        self.config = config or MomentumControllerConfig()
        self._tasks = JointAccelerationTasks(model)
        self._n_upper = len(model.description.upper_body_joints)
        self._known_feet = set(model.description.foot_names)

    def _check_inputs(self, inputs: MomentumInputs) -> None:
        unknown = [f for f in inputs.support_feet if f not in self._known_feet]
        if inputs.swing is not None and inputs.swing.foot not in self._known_feet:
            unknown.append(inputs.swing.foot)
        if unknown:
            raise ControllerError(
                f"unknown feet {unknown}; this robot has {sorted(self._known_feet)}"
            )
        if inputs.swing is not None and inputs.swing.foot in inputs.support_feet:
            raise ControllerError(f"foot {inputs.swing.foot!r} cannot both swing and support")
        if np.shape(inputs.upper_body_accelerations_radps2) != (self._n_upper,):
            raise ControllerError(
                f"upper_body_accelerations_radps2 must have {self._n_upper} values, "
                f"got shape {np.shape(inputs.upper_body_accelerations_radps2)}"
            )
        values = [inputs.momentum_rate, inputs.upper_body_accelerations_radps2]
        if inputs.swing is not None:
            values += [inputs.swing.position_in_world_m, inputs.swing.velocity_in_world]
        if not all(np.all(np.isfinite(x)) for x in values):
            raise ControllerError("momentum-controller inputs contain NaN or infinite values")

    def _has_soft_rows(self, inputs: MomentumInputs) -> bool:
        weights = (
            self.config.momentum_weights_linear_respected
            if inputs.respected is RespectedMomentum.LINEAR
            else self.config.momentum_weights_angular_respected
        )
        return any(w > 0.0 for w in weights)

    def compute(self, dynamics: DynamicsSnapshot, inputs: MomentumInputs) -> MomentumControlResult:
        """Torques realising ``inputs`` as closely as the contacts allow."""
        self._check_inputs(inputs)
        cfg = self.config
        limits = self.model.torque_limits_nm
        t0 = time.perf_counter()
        problem = build_contact_wrench_problem(self.model.description, dynamics, inputs, cfg)
        contact = solve_contact_wrench(problem)
        t1 = time.perf_counter()
        contact_force = np.zeros(self.model.nv)
        for name, reaction in contact.reactions.items():
            contact_force += dynamics.feet[name].jacobian.T @ reaction.wrench
        accel_problem = self._tasks.build(
            dynamics, inputs, contact.admissible_momentum_rate, cfg, contact_force
        )
        vdot = solve_joint_accelerations(accel_problem)
        t2 = time.perf_counter()
        fallback = False
        if not np.all(np.isfinite(vdot)):
            vdot = np.zeros(self.model.nv)
            fallback = True
        reactions = contact.reactions
        if self._has_soft_rows(inputs) and inputs.support_feet:
            # Stage 2 traded part of ḣ_a for its tasks: give stage 3 the admissible wrenches
            # closest to the momentum rate v̇ actually produces, so that the torques and the
            # contact forces stay consistent.
            produced = dynamics.centroidal_matrix @ vdot + dynamics.centroidal_bias
            refit_inputs = dataclasses.replace(
                inputs,
                linear_momentum_rate_n=produced[:3],
                angular_momentum_rate_nm=produced[3:],
            )
            refit = solve_contact_wrench(
                build_contact_wrench_problem(self.model.description, dynamics, refit_inputs, cfg)
            )
            reactions = refit.reactions
        id_result = inverse_dynamics(dynamics, vdot, reactions, limits)
        if not np.all(np.isfinite(id_result.torques_nm)):
            fallback = True
            zero = np.zeros(limits.shape)
            id_result = InverseDynamicsResult(zero, zero, float("nan"), False)
        t3 = time.perf_counter()
        return MomentumControlResult(
            torques_nm=id_result.torques_nm,
            joint_accelerations=vdot,
            contact=contact,
            inverse_dynamics=id_result,
            stage_times_us={
                "stage1": (t1 - t0) * 1e6,
                "stage2": (t2 - t1) * 1e6,
                "stage3": (t3 - t2) * 1e6,
            },
            fallback=fallback,
        )
