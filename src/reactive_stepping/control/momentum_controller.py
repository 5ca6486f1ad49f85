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

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import jit
from ..errors import ControllerError
from ..frozen import frozen_from_fields
from ..model.dynamics import DynamicsSnapshot, RobotModel
from ..model.state import k_all_finite
from . import kernels
from .config import MomentumControllerConfig
from .contact_wrench import (
    STAGE1_KERNEL_CONSTANTS,
    ContactWrenchSolution,
    ContactWrenchWarmStart,
    FootReaction,
    accept_kernel_solution,
    build_and_solve_contact_wrench,
    solve_contact_wrench,
    stage1_kernel_arguments,
)
from .inputs import MomentumInputs, RespectedMomentum
from .inverse_dynamics import InverseDynamicsResult, inverse_dynamics_from_contact_force
from .joint_accelerations import KKT_DUAL_REGULARIZATION, JointAccelerationTasks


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
    """Stages 1-3 for one robot model.

    It keeps the previous tick's stage-1 free set as a warm start (a speed-up only: the
    result does not depend on it beyond solver tolerance, see docs/performance.md).
    """

    def __init__(self, model: RobotModel, config: MomentumControllerConfig | None = None) -> None:
        self.model = model
        self.config = config or MomentumControllerConfig()
        self._tasks = JointAccelerationTasks(model)
        self._n_upper = len(model.description.upper_body_joints)
        self._known_feet = set(model.description.foot_names)
        # Stage 1 warm starts (the previous tick's free set): the main solve and the refit.
        self._warm_start = ContactWrenchWarmStart()
        self._refit_warm_start = ContactWrenchWarmStart()
        #: (config, per respected momentum: has soft rows), for the configuration in use.
        self._soft_rows: tuple[MomentumControllerConfig, dict[RespectedMomentum, bool]] | None
        self._soft_rows = None

    def _check_inputs(self, inputs: MomentumInputs, finite: bool = True) -> None:
        """Raise ControllerError for unknown feet, a swing foot that supports, a θ̈_d^u of the
        wrong size, and (if ``finite``) NaN or infinite values."""
        known = self._known_feet
        swing = inputs.swing
        support = inputs.support_feet
        if not (
            known.issuperset(support)
            and (swing is None or (swing.foot in known and swing.foot not in support))
        ):
            unknown = [f for f in support if f not in known]
            if swing is not None and swing.foot not in known:
                unknown.append(swing.foot)
            if unknown:
                raise ControllerError(f"unknown feet {unknown}; this robot has {sorted(known)}")
            assert swing is not None
            raise ControllerError(f"foot {swing.foot!r} cannot both swing and support")
        upper = inputs.upper_body_accelerations_radps2
        shape = upper.shape if type(upper) is np.ndarray else np.shape(upper)
        if shape != (self._n_upper,):
            raise ControllerError(
                f"upper_body_accelerations_radps2 must have {self._n_upper} values, "
                f"got shape {shape}"
            )
        if not finite:
            return
        values = [
            inputs.linear_momentum_rate_n,
            inputs.angular_momentum_rate_nm,
            np.asarray(upper, dtype=float),
        ]
        if swing is not None:
            values += [swing.position_in_world_m, swing.velocity_in_world]
        if not _all_finite(values):
            raise ControllerError(_NOT_FINITE_INPUTS)

    def _has_soft_rows(self, inputs: MomentumInputs) -> bool:
        """Whether stage 2 trades some momentum rows for its tasks (then stage 3 refits)."""
        config = self.config
        cached = self._soft_rows
        if cached is None or cached[0] is not config:
            soft = {
                respected: any(w > 0.0 for w in weights)
                for respected, weights in (
                    (RespectedMomentum.LINEAR, config.momentum_weights_linear_respected),
                    (RespectedMomentum.ANGULAR, config.momentum_weights_angular_respected),
                )
            }
            cached = self._soft_rows = (config, soft)
        return cached[1][inputs.respected]

    def _contact_generalized_force(
        self,
        dynamics: DynamicsSnapshot,
        reactions: dict[str, FootReaction],
        support_jacobian: np.ndarray | None = None,
        foot_wrenches: np.ndarray | None = None,
    ) -> np.ndarray:
        """Σ_i J_iᵀ w_i (nv,) of the given foot reactions.

        With ``support_jacobian`` (the feet's Jacobians stacked in ``reactions``' order) and
        ``foot_wrenches`` (their wrenches as rows) it is the one product ``J_sᵀ vec(w)``.
        """
        if support_jacobian is not None and foot_wrenches is not None:
            return support_jacobian.T @ foot_wrenches.reshape(-1)
        names = list(reactions)
        if not names:
            return np.zeros(self.model.nv)
        if len(names) == 1:
            reaction = reactions[names[0]]
            return dynamics.feet[names[0]].jacobian.T @ reaction.wrench
        jacobians = np.concatenate([dynamics.feet[n].jacobian for n in names])
        wrenches = np.concatenate([reactions[n].wrench for n in names])
        return jacobians.T @ wrenches

    def compute(self, dynamics: DynamicsSnapshot, inputs: MomentumInputs) -> MomentumControlResult:
        """Torques realising ``inputs`` as closely as the contacts allow."""
        if _USE_KERNELS and inputs.support_feet:
            self._check_inputs(inputs, finite=False)  # the kernel checks the values first
            result = self._compute_in_one_call(dynamics, inputs)
            if result is not None:
                return result
        else:
            self._check_inputs(inputs)
        return self._compute_stage_by_stage(dynamics, inputs)

    def _compute_in_one_call(
        self, dynamics: DynamicsSnapshot, inputs: MomentumInputs
    ) -> MomentumControlResult | None:
        """:meth:`_compute_stage_by_stage` as one compiled call (:func:`.kernels.k_momentum_tick`:
        the same arithmetic, bit for bit, and the same warm starts), or None when a solver of
        the kernel gave way (the caller then goes stage by stage, which falls back to SciPy)."""
        start = kernels.monotonic_ns()
        cfg = self.config
        feet = inputs.support_feet
        stage1 = stage1_kernel_arguments(
            self.model.description, dynamics, inputs, cfg, self._warm_start
        )
        refit = self._has_soft_rows(inputs)
        refit_start = self._refit_warm_start
        if refit:
            refit_start.match(feet, stage1[9].shape[0])
        refit_free = refit_start.free if refit and refit_start.free is not None else stage1[9]
        refit_first_free = refit_start.first_free_mask(refit_free.shape[0])
        (
            status,
            solved,
            vdot,
            not_finite,
            refit_status,
            new_refit_free,
            refit_all_free,
            refit_admissible,
            new_refit_first_free,
            torques,
            unclipped,
            base_residual,
            saturated,
            after_stage1,
            after_stage2,
        ) = kernels.k_momentum_tick(
            stage1,
            STAGE1_KERNEL_CONSTANTS,
            self._tasks.tick_ingredients(dynamics, inputs, cfg),
            KKT_DUAL_REGULARIZATION,
            cfg.torque_weight > 0.0,
            refit,
            refit_free,
            refit_start.admissible,
            refit_first_free,
            self.model.torque_limits_nm,
        )
        if status != kernels.TICK_DONE:
            if status == kernels.TICK_INPUT_NOT_FINITE:
                raise ControllerError(_NOT_FINITE_INPUTS)
            return None
        contact = accept_kernel_solution(self._warm_start, feet, solved)
        if refit:
            refit_start.free = new_refit_free
            refit_start.all_free = refit_all_free
            refit_start.admissible = refit_admissible
            if refit_status == kernels.FIRST_STEP_SOLVED:
                refit_start.first_free = new_refit_first_free
        fallback = bool(not_finite)
        if k_all_finite((torques,)):
            id_result = frozen_from_fields(
                InverseDynamicsResult,
                {
                    "torques_nm": torques,
                    "unclipped_torques_nm": unclipped,
                    "base_residual": base_residual,
                    "saturated": saturated,
                },
            )
        else:
            fallback = True
            zero = np.zeros(torques.shape)
            id_result = InverseDynamicsResult(zero, zero, float("nan"), False)
        end = kernels.monotonic_ns()
        return frozen_from_fields(
            MomentumControlResult,
            {
                "torques_nm": id_result.torques_nm,
                "joint_accelerations": vdot,
                "contact": contact,
                "inverse_dynamics": id_result,
                "stage_times_us": {
                    "stage1": (after_stage1 - start) * 1e-3,
                    "stage2": (after_stage2 - after_stage1) * 1e-3,
                    "stage3": (end - after_stage2) * 1e-3,
                },
                "fallback": fallback,
            },
        )

    def _compute_stage_by_stage(
        self, dynamics: DynamicsSnapshot, inputs: MomentumInputs
    ) -> MomentumControlResult:
        """Stages 1-3 one after the other (the NumPy path, and the compiled stages one by one)."""
        cfg = self.config
        limits = self.model.torque_limits_nm
        t0 = time.perf_counter()
        problem, contact = build_and_solve_contact_wrench(
            self.model.description, dynamics, inputs, cfg, self._warm_start
        )
        t1 = time.perf_counter()
        # The supporting feet's stacked Jacobian J_s: Σ J_iᵀ w_i here and stage 2's constraints.
        support = inputs.support_feet
        support_jacobian = (
            np.concatenate([dynamics.feet[f].jacobian for f in support])
            if len(support) > 1
            else dynamics.feet[support[0]].jacobian
            if support
            else None
        )
        contact_force = self._contact_generalized_force(
            dynamics, contact.reactions, support_jacobian, contact.foot_wrenches
        )
        vdot = self._tasks.solve(
            dynamics,
            inputs,
            contact.admissible_momentum_rate,
            cfg,
            contact_force,
            support_jacobian=support_jacobian,
        )
        t2 = time.perf_counter()
        fallback = False
        if not np.isfinite(vdot).all():
            vdot = np.zeros(self.model.nv)
            fallback = True
        if self._has_soft_rows(inputs) and inputs.support_feet:
            # Stage 2 traded part of ḣ_a for its tasks: give stage 3 the admissible wrenches
            # closest to the momentum rate v̇ actually produces, so that the torques and the
            # contact forces stay consistent.
            # Same feet, weights and dynamics: the stage-1 problem with only ξ_d replaced
            # (what build_contact_wrench_problem would build for inputs asking ḣ_d = produced).
            produced = dynamics.centroidal_matrix @ vdot
            produced += dynamics.centroidal_bias
            produced -= problem.gravity_wrench
            refit = solve_contact_wrench(problem, self._refit_warm_start, target=produced)
            contact_force = self._contact_generalized_force(
                dynamics, refit.reactions, support_jacobian, refit.foot_wrenches
            )
        id_result = inverse_dynamics_from_contact_force(dynamics, vdot, contact_force, limits)
        if not np.isfinite(id_result.torques_nm).all():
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


#: Whether :meth:`MomentumController.compute` runs stages 1-3 as one compiled call
#: (``REACTIVE_STEPPING_JIT=0``: stage by stage on the NumPy code).
_USE_KERNELS = jit.ENABLED


_FLOAT = np.dtype(float)
_NOT_FINITE_INPUTS = "momentum-controller inputs contain NaN or infinite values"


def _all_finite(values: list[Any]) -> bool:
    """Whether every value of the arrays is finite (one compiled pass for 1-D float64 arrays,
    what the input generators build; NumPy otherwise)."""
    if _USE_KERNELS:
        for x in values:  # a plain loop: a generator in all() costs more than the kernel
            # dtype by !=: arrays made by numba kernels carry an equal but distinct dtype
            if type(x) is not np.ndarray or x.dtype != _FLOAT or x.ndim != 1:
                break
        else:
            return bool(k_all_finite(tuple(values)))
    try:
        return bool(np.isfinite(np.concatenate(values)).all())
    except ValueError:  # shapes that do not concatenate: check them one by one
        return all(bool(np.all(np.isfinite(x))) for x in values)
