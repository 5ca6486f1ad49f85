"""The momentum controller (paper Sec. II, after Lee & Goswami 2012): inputs -> torques.

    ḣ_d, θ̈_d^u, T_d, v_d, respected
      -> one QP over x = [v̇; ρ]: the tasks of :mod:`.tasks` under the limits of :mod:`.limits`
      -> τ = S (M v̇ + b − J_sᵀ B ρ)                     (:mod:`.inverse_dynamics`)

The paper's stages 1 (admissible contact wrenches: the momentum task with ρ ≥ 0) and 2 (joint
accelerations: the motion tasks with the support feet held) are solved as one QP, coupled by the
floating base's equation of motion, instead of one after the other (DESIGN §3 allows it; why:
docs/momentum-controller.md): the torque limits are then constraints the contact forces can
help meet, and the torques of stage 3 are exactly consistent with the planned forces and motion.
The inputs are exactly the paper's.

The controller never returns a non-finite torque: if the QP cannot be solved even with every
relaxable limit dropped, the torques fall back to gravity-and-bias compensation with zero
acceleration and the result says so.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from ...errors import ControllerError
from ...model.dynamics import STANDARD_GRAVITY, DynamicsSnapshot, RobotModel
from ..config import MomentumControllerConfig
from ..inputs import MomentumInputs
from .admissible import admissible_momentum_rate
from .contact import (
    ContactBasis,
    FootReaction,
    SoleBasis,
    contact_basis,
    friction_pyramid_edges,
    inset_sole_corners,
)
from .context import RobotConstants, TickContext
from .inverse_dynamics import InverseDynamicsResult, inverse_dynamics
from .limits import HARD, RELAXABLE
from .limits.joint_position import joint_margins_rad
from .problem import Bounds, Constraint, Objective, Variables, assemble, soften
from .solver import QPSolver
from .tasks import TASKS

#: An inequality row left out of a solve counts as met when violated by at most this (in the
#: row's units; the torque rows are τ / τ_max): DAQP's own primal tolerance.
ROW_TOLERANCE = 1e-6


@dataclass(frozen=True)
class ContactSolution:
    """The contact part of the solution (paper stage 1's outputs).

    Attributes:
        weights: ρ (n_ρ,) ≥ ρ₀.
        admissible_momentum_rate: ḣ_a = Φ ρ + [m g; 0] (6,), the momentum rate realised.
        reactions: per supporting foot.
        cop_in_world_m: the net CoP of all supporting feet (3,), or None without support.
    """

    weights: np.ndarray
    admissible_momentum_rate: np.ndarray
    reactions: dict[str, FootReaction]
    cop_in_world_m: np.ndarray | None


@dataclass(frozen=True)
class MomentumControlResult:
    """Everything one tick of the momentum controller decided.

    Attributes:
        torques_nm: actuated joint torques (nv − 6,), finite, within limits.
        joint_accelerations: v̇ (nv,).
        contact: the contact wrenches and the momentum rate they realise.
        inverse_dynamics: stage-3 details.
        stage_times_us: wall time (µs) of "build" (tasks and limits), "solve" (the QP solver)
            and "torques" (stage 3).
        relaxed: the limits dropped this tick to make the QP solvable (usually none).
        fallback: True if the QP could not be solved at all (gravity compensation used).
    """

    torques_nm: np.ndarray
    joint_accelerations: np.ndarray
    contact: ContactSolution
    inverse_dynamics: InverseDynamicsResult
    stage_times_us: dict[str, float] = field(default_factory=dict)
    relaxed: tuple[str, ...] = ()
    fallback: bool = False


def net_cop(reactions: dict[str, FootReaction]) -> np.ndarray | None:
    """The CoP of the summed reactions: force-weighted mean of the feet's CoPs."""
    if not reactions:
        return None
    forces = np.array([max(float(r.force_in_world_n[2]), 0.0) for r in reactions.values()])
    cops = np.array([r.cop_in_world_m for r in reactions.values()])
    total = forces.sum()
    return cops.mean(axis=0) if total <= 1e-9 else (forces @ cops) / total


class MomentumController:
    """The whole-body QP for one robot model.

    Between ticks it keeps only its solvers' warm starts (:class:`~.solver.QPSolver`): a
    controller from :meth:`reset` gives the same torques bit for bit for the same sequence of
    ticks."""

    def __init__(self, model: RobotModel, config: MomentumControllerConfig | None = None) -> None:
        self.model = model
        self.config = config or MomentumControllerConfig()
        self.robot = RobotConstants.of(model)
        self._known_feet = set(model.description.foot_names)
        mu = model.description.friction_coefficient * self.config.friction_margin
        edges = friction_pyramid_edges(mu, self.config.friction_basis_per_corner)
        sizes = model.sizes
        margin_m = self.config.cop_margin_sole_widths * sizes.sole_width_m
        #: each supporting foot's least normal force, N.
        self.min_normal_force_n = self.config.min_normal_force_weights * sizes.weight_n
        self._soles = {
            f.name: SoleBasis.of(inset_sole_corners(f, margin_m), edges)
            for f in model.description.feet
        }
        self._joint_margins_rad = joint_margins_rad(self.config, self.robot)
        self._stage1_solver = QPSolver(self.config.solver)
        self._stage2_solver = QPSolver(self.config.solver)
        #: the last stage-2 solution kept clear of its inequality rows (see :meth:`_solve`)
        self._rows_clear = True

    def reset(self) -> None:
        """Forget the solvers' warm starts and the rows last active (the start of a run)."""
        self._stage1_solver.reset()
        self._stage2_solver.reset()
        self._rows_clear = True

    def check_inputs(self, inputs: MomentumInputs) -> None:
        """Raise ControllerError for unknown feet, a swing foot that supports, a θ̈_d^u of the
        wrong size, or NaN / infinite values."""
        known = self._known_feet
        swing = inputs.swing
        named = list(inputs.support_feet) + ([swing.foot] if swing is not None else [])
        unknown = [f for f in named if f not in known]
        if unknown:
            raise ControllerError(f"unknown feet {unknown}; this robot has {sorted(known)}")
        if swing is not None and swing.foot in inputs.support_feet:
            raise ControllerError(f"foot {swing.foot!r} cannot both swing and support")
        n_upper = self.robot.upper_body_indices.size
        shape = np.shape(inputs.upper_body_accelerations_radps2)
        if shape != (n_upper,):
            raise ControllerError(
                f"upper_body_accelerations_radps2 must have {n_upper} values, got shape {shape}"
            )
        values = [inputs.momentum_rate, inputs.upper_body_accelerations_radps2]
        if swing is not None:
            values += [swing.position_in_world_m, swing.velocity_in_world]
        if not np.isfinite(np.concatenate(values, axis=None)).all():
            raise ControllerError("momentum-controller inputs contain NaN or infinite values")

    def context(
        self,
        dynamics: DynamicsSnapshot,
        inputs: MomentumInputs,
        joint_acceleration_bias: np.ndarray | None = None,
    ) -> TickContext:
        """The tick's :class:`TickContext` (tasks and limits read it), stage 1 solved."""
        return self._context(dynamics, inputs, joint_acceleration_bias)[0]

    def _context(
        self,
        dynamics: DynamicsSnapshot,
        inputs: MomentumInputs,
        joint_acceleration_bias: np.ndarray | None = None,
    ) -> tuple[TickContext, float]:
        """(the tick's context, stage 1's solver time in s)."""
        basis: ContactBasis = contact_basis(
            dynamics, inputs.support_feet, self._soles, self.min_normal_force_n
        )
        start = time.perf_counter()
        admissible = admissible_momentum_rate(
            basis,
            inputs,
            self.config,
            dynamics.mass_kg,
            self._stage1_solver,
            self._ankle_torques(dynamics, inputs.support_feet),
        )
        stage1_s = time.perf_counter() - start
        context = TickContext(
            dynamics=dynamics,
            inputs=inputs,
            config=self.config,
            robot=self.robot,
            variables=Variables(self.model.nv, basis.size),
            basis=basis,
            joint_margins_rad=self._joint_margins_rad,
            admissible=admissible,
            joint_acceleration_bias=joint_acceleration_bias,
        )
        return context, stage1_s

    def _ankle_torques(
        self, dynamics: DynamicsSnapshot, support: tuple[str, ...]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """(J_a, b_a, τ_max) of the supporting feet's ankle joints for stage 1: J_a the ankle
        columns of the stacked support Jacobians, τ_a = b_a − J_aᵀ B ρ (:mod:`.admissible`);
        None without support or ankles."""
        if not support:
            return None
        index = np.concatenate([self.robot.ankle_indices[f] for f in support])
        if not index.size:
            return None
        return (
            np.concatenate([dynamics.feet[f].jacobian[:, index] for f in support]),
            dynamics.nonlinear_effects[index],
            self.robot.torque_limits_nm[index - 6],
        )

    def objectives(self, context: TickContext) -> list[Objective]:
        """Every task's objective this tick."""
        return [o for o in (task(context) for task in TASKS) if o is not None]

    def compute(
        self,
        dynamics: DynamicsSnapshot,
        inputs: MomentumInputs,
        joint_acceleration_bias: np.ndarray | None = None,
    ) -> MomentumControlResult:
        """Torques realising ``inputs`` as closely as the contacts and limits allow; with
        ``joint_acceleration_bias`` (nv − 6,) the joint-position limit keeps θ̈ + b, the
        accelerations expected to be realised, within its bounds."""
        self.check_inputs(inputs)
        t0 = time.perf_counter()
        context, stage1_s = self._context(dynamics, inputs, joint_acceleration_bias)
        objectives = self.objectives(context)
        hard = [c for c in (limit(context) for limit in HARD) if c is not None]
        relaxable = [c for c in (limit(context) for limit in RELAXABLE) if c is not None]
        t1 = time.perf_counter()
        x, relaxed, stage2_s = self._solve(context, objectives, hard, relaxable)
        solve_time = stage1_s + stage2_s
        t2 = time.perf_counter()
        limits_nm = self.robot.torque_limits_nm
        if x is None:
            vdot = np.zeros(self.model.nv)
            rho = np.zeros(context.variables.n_rho)
            contact_force = np.zeros(self.model.nv)
        else:
            vdot = x[context.variables.acceleration]
            rho = x[context.variables.forces]
            contact_force = context.generalized_contact_force @ rho
        torques = inverse_dynamics(dynamics, vdot, contact_force, limits_nm)
        fallback = x is None
        if not np.isfinite(torques.torques_nm).all():
            fallback = True
            zero = np.zeros(limits_nm.shape)
            torques = InverseDynamicsResult(zero, zero, float("nan"), False, 0.0)
        reactions = context.basis.reactions(rho) if inputs.support_feet else {}
        admissible = context.basis.about_com @ rho if rho.size else np.zeros(6)
        admissible[2] -= dynamics.mass_kg * STANDARD_GRAVITY
        t3 = time.perf_counter()
        return MomentumControlResult(
            torques_nm=torques.torques_nm,
            joint_accelerations=vdot,
            contact=ContactSolution(rho, admissible, reactions, net_cop(reactions)),
            inverse_dynamics=torques,
            stage_times_us={
                "build": (t1 - t0 + t2 - t1 - solve_time) * 1e6,
                "solve": solve_time * 1e6,
                "torques": (t3 - t2) * 1e6,
            },
            relaxed=relaxed,
            fallback=fallback,
        )

    def _solve(
        self,
        context: TickContext,
        objectives: list[Objective],
        hard: list[Constraint | Bounds],
        relaxable: list[Constraint | Bounds],
    ) -> tuple[np.ndarray | None, tuple[str, ...], float]:
        """(x or None, the limits relaxed, solver time in s).

        First with every limit hard. If that has no solution (a joint moving fast toward its
        stop that the contact forces cannot brake in time, a fall beyond the motors' strength),
        the relaxable limits become soft one after the other, from the last (slack variables,
        weight ``soft_limit_weight``): the joint limits first, then the torque limits.

        While the last tick's solution kept clear of its inequality rows (the torque limits:
        inactive on most ticks, and a third of the solver's work), each attempt is first solved
        without them: if that solution meets them (to :data:`ROW_TOLERANCE`), it is the solution
        with them; otherwise the attempt is solved again with them, and so are the next ticks'
        until a solution keeps clear of them again. Without a solution when they are left out,
        there is none with them."""
        n = context.variables.size
        solve_time = 0.0
        relaxed: tuple[str, ...] = ()
        for relaxed, objs, limits, size in self._attempts(objectives, hard, relaxable, n):
            bounds = [b for b in limits if isinstance(b, Bounds)]
            constraints = [c for c in limits if isinstance(c, Constraint)]
            equalities = [c for c in constraints if c.is_equality]
            left_out = [c for c in constraints if not c.is_equality]
            screen = bool(left_out) and self._rows_clear
            for rows in (equalities, constraints) if screen else (constraints,):
                problem = assemble(
                    size, objs, rows, bounds, self.config.acceleration_regularization
                )
                start = time.perf_counter()
                solution = self._stage2_solver.solve(problem)
                solve_time += time.perf_counter() - start
                x = solution.x
                if not solution.solved or x is None or not np.isfinite(x).all():
                    break  # no solution without the rows: none with them
                if rows is constraints:
                    self._rows_clear = all(c.margin(x) > ROW_TOLERANCE for c in left_out)
                    return x[:n], relaxed, solve_time
                if all(c.margin(x) >= -ROW_TOLERANCE for c in left_out):
                    return x[:n], relaxed, solve_time
                self._rows_clear = False
        return None, relaxed, solve_time

    def _attempts(
        self,
        objectives: list[Objective],
        hard: list[Constraint | Bounds],
        relaxable: list[Constraint | Bounds],
        n: int,
    ) -> Iterator[tuple[tuple[str, ...], list[Objective], list[Constraint | Bounds], int]]:
        """(relaxed names, objectives, limits, number of variables) of each attempt, built only
        when the one before has failed."""
        yield (), objectives, hard + relaxable, n
        weight = self.config.soft_limit_weight
        soft_objectives = list(objectives)
        soft_limits: list[Constraint | Bounds] = []
        still_hard = list(relaxable)
        width = n
        while still_hard:
            limit = still_hard.pop()
            constraint, slack_bounds, cost = soften(limit, width, weight)
            soft_limits += [constraint, slack_bounds]
            soft_objectives = [*soft_objectives, cost]
            width += slack_bounds.indices.size
            names = tuple(c.name for c in soft_limits if isinstance(c, Constraint))
            yield names, soft_objectives, hard + still_hard + soft_limits, width
