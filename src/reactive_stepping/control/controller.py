"""The balance controller: plain state in, torques and a record of its decisions out.

Each tick: dynamics quantities (model layer) -> contact flags from force sensing -> supervisor
(postural balance or a reactive step) -> momentum-controller inputs -> stages 1-3 -> torques.
Imports no simulator; hand it a :class:`RobotState` and it answers.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ControllerError, InvalidInputError
from ..frozen import LazyFields, frozen_from_fields, frozen_with_lazy_fields
from ..model.dynamics import DynamicsSnapshot, RobotModel
from ..model.state import RobotState, checked_to_pinocchio
from .acceleration_bias import AccelerationBias
from .behaviors.postural import postural_inputs, reachable_com_height_m
from .behaviors.stepping import Phase, ReactiveStep, StepTick, sole_corners_xyz
from .behaviors.supervisor import needs_step
from .behaviors.upper_body import UpperBodyPose
from .config import ControllerConfig, IndicatorsConfig
from .contact_estimation import ContactEstimator
from .external_wrench import ExternalWrenchObserver
from .geometry.desired_cop import desired_cops
from .geometry.support_polygon import SupportPolygon, soles_polygon
from .inputs import MomentumInputs
from .momentum import ContactSolution, MomentumController, MomentumControlResult
from .momentum.contact import inset_sole_corners

CONTROLLER_KINDS = ("postural", "stepping", "capture-point")


@dataclass(frozen=True)
class ControlRecord(LazyFields):
    """What the controller decided in one tick (all world frame, SI units).

    Attributes:
        time_s: state time.
        phase: postural / preparatory / lifting / landing.
        support_feet: feet the momentum controller supported on.
        swing_foot: the swing foot, or None.
        contacts: contact flags from force sensing.
        com_position_m, com_velocity_mps: CoM state.
        foot_positions_m: sole-centre position of every foot (3,).
        foot_rotations: sole orientation of every foot (3, 3), sole -> world.
        trigger_cop_m, lift_cop_m, target_cop_m: the three desired-CoP indicators (3,).
        external_wrench: the estimated disturbance [f; τ about the CoM] (6,) (the indicators
            hold its expected part, ``ExternalWrenchObserver.expected``), or None when
            ``indicators.external_wrench`` is off.
        cop_m: the admissible net CoP of stage 1 (3,), or None without support.
        foot_cops_m: per supporting foot, the stage-1 CoP.
        target_step_m: s_des (after collision avoidance), or None.
        swing_target_m: s_proj, or None.
        avoided: collision avoidance moved s_des.
        touchdown: a step ended this tick.
        desired_momentum_rate, admissible_momentum_rate: ḣ_d and ḣ_a (6,).
        stage_times_us: per stage, plus "dynamics" and "total".
        saturated: a torque exceeded its limit (the QP's torque limit was relaxed or missed).
        torque_ratio: max_j |τ_j| / τ_max,j of stage 3's torques before the guard clip (≤ 1
            within the limits; the part above 1 is what the clip took off, in τ_max).
        relaxed: the QP limits dropped this tick to make it solvable (usually none).
        fallback: the momentum controller used its numerical fallback.
    """

    time_s: float
    phase: Phase
    support_feet: tuple[str, ...]
    swing_foot: str | None
    contacts: dict[str, bool]
    com_position_m: np.ndarray
    com_velocity_mps: np.ndarray
    foot_positions_m: dict[str, np.ndarray]
    foot_rotations: dict[str, np.ndarray]
    trigger_cop_m: np.ndarray
    lift_cop_m: np.ndarray
    target_cop_m: np.ndarray
    external_wrench: np.ndarray | None
    cop_m: np.ndarray | None
    foot_cops_m: dict[str, np.ndarray]
    target_step_m: np.ndarray | None
    swing_target_m: np.ndarray | None
    avoided: bool
    touchdown: bool
    desired_momentum_rate: np.ndarray
    admissible_momentum_rate: np.ndarray
    stage_times_us: dict[str, float]
    saturated: bool
    torque_ratio: float
    relaxed: tuple[str, ...]
    fallback: bool


#: The fields of a record the controller leaves to :func:`_lazy_fields`.
_LAZY_FIELDS = frozenset(
    (
        "trigger_cop_m",
        "lift_cop_m",
        "target_cop_m",
        "foot_cops_m",
        "desired_momentum_rate",
    )
)


def _lazy_fields(
    com: np.ndarray,
    momentum: np.ndarray,
    mass_kg: float,
    indicators: IndicatorsConfig,
    omega_radps: float,
    contact: ContactSolution,
    inputs: MomentumInputs,
    external_wrench: np.ndarray | None,
) -> dict[str, Any]:
    """The record fields of :data:`_LAZY_FIELDS` from the tick's values."""
    trigger_cop, lift_cop, target_cop = desired_cops(
        com,
        momentum,
        mass_kg,
        (indicators.trigger, indicators.lift, indicators.target),
        omega_radps,
        external_wrench,
    )
    return {
        "trigger_cop_m": trigger_cop,
        "lift_cop_m": lift_cop,
        "target_cop_m": target_cop,
        "foot_cops_m": {f: r.cop_in_world_m for f, r in contact.reactions.items()},
        "desired_momentum_rate": inputs.momentum_rate,
    }


@dataclass(frozen=True)
class ControlOutput:
    """Torques (in ``RobotDescription.joint_names`` order) and the tick's record."""

    torques_nm: np.ndarray
    record: ControlRecord
    momentum: MomentumControlResult


class BalanceController:
    """Postural balance, optionally with trajectory-free reactive stepping."""

    def __init__(
        self,
        model: RobotModel,
        config: ControllerConfig | None = None,
        kind: str = "stepping",
    ) -> None:
        if kind not in CONTROLLER_KINDS:
            raise InvalidInputError(
                f"controller must be one of {', '.join(CONTROLLER_KINDS)}, got {kind!r}"
            )
        self.model = model
        self.config = config or ControllerConfig()
        self.kind = kind
        description = model.description
        self._foot_names = description.foot_names  # a property that builds a tuple: once
        self.corners_in_sole = {f.name: f.sole_corners_in_sole for f in description.feet}
        sizes = model.sizes
        margin = self.config.momentum.cop_margin_sole_widths * sizes.sole_width_m
        self._inset_corners = {f.name: inset_sole_corners(f, margin) for f in description.feet}
        self.momentum = MomentumController(model, self.config.momentum)
        self.upper_body = UpperBodyPose(model, self.config.momentum)
        self.contacts = ContactEstimator(
            description.foot_names, self.config.contact, sizes.weight_n, sizes.leg_length_m
        )
        standing = model.compute(model.standing_configuration(), np.zeros(model.nv))
        self.standing_com_height_m = float(standing.com_position_in_world_m[2])
        #: (foot, support) -> foot's sole centre relative to the support sole, support frame.
        self.stance_offsets = {
            (a, b): standing.feet[b].rotation_in_world.T
            @ (standing.feet[a].position_in_world_m - standing.feet[b].position_in_world_m)
            for a in standing.feet
            for b in standing.feet
            if a != b
        }
        #: the distance between the sole centres, standing (a closing step's width).
        self.stance_width_m = model.sizes.stance_width_m
        #: per foot, the usable length of the straight leg, hip to sole.
        self.leg_reach_m = {
            f: self.config.stepping.leg_reach_fraction * length
            for f, length in model.straight_leg_lengths_m().items()
        }
        #: per foot, the leg's reach that postural balance lowers the CoM to (hip to sole).
        self.postural_reach_m = {
            f: self.config.postural.leg_reach_fraction * length
            for f, length in model.straight_leg_lengths_m().items()
        }
        self.step_in_progress: ReactiveStep | None = None
        bias_s = self.config.momentum.joint_limit_bias_time_constant_s
        self.acceleration_bias = (
            AccelerationBias(
                bias_s,
                model.velocity_indices(model.description.upper_body_joints) - 6
                if self.config.momentum.joint_limit_bias_upper_body_only
                else None,
            )
            if bias_s > 0.0
            else None
        )
        indicators = self.config.indicators
        self.disturbance = (
            ExternalWrenchObserver(
                indicators.external_wrench_time_constant_s,
                indicators.external_wrench_onset_fraction,
            )
            if indicators.external_wrench
            else None
        )

    def reset(self) -> None:
        """Back to postural balance with both feet assumed in contact (and the momentum
        controller's solvers without warm starts: a run from here is the same every time)."""
        self.contacts.reset(True)
        self.step_in_progress = None
        self.momentum.reset()
        if self.acceleration_bias is not None:
            self.acceleration_bias.reset()
        if self.disturbance is not None:
            self.disturbance.reset()

    def step(self, state: RobotState) -> ControlOutput:
        """One control tick."""
        t0 = time.perf_counter()
        converted = checked_to_pinocchio(state)  # to_pinocchio if state.is_finite(), else None
        if converted is None:
            raise ControllerError(f"state at t={state.time_s} contains NaN or infinite values")
        dynamics = self.model.compute(*converted, hand_over=True)  # fresh arrays: no copy
        t1 = time.perf_counter()
        external = estimate = None
        if self.disturbance is not None:
            estimate = self.disturbance.update(state.time_s, dynamics, state.feet).copy()
            external = self.disturbance.expected(
                state.time_s, float(dynamics.com_position_in_world_m[2])
            )
        contacts = self.contacts.update(state)
        in_contact = self.contacts.feet_on_ground(
            contacts, lambda name: self._lowest_corner_z(dynamics, name)
        )
        upper = self.upper_body.accelerations(dynamics)

        tick: StepTick | None = None
        touched_down = False
        if self.step_in_progress is not None:
            tick = self.step_in_progress.tick(dynamics, contacts, upper, state.time_s, external)
            touched_down = tick.touchdown
            if touched_down:
                self.step_in_progress = None
                tick = (
                    self._maybe_start_step(
                        dynamics, in_contact, contacts, upper, state.time_s, external
                    )
                    or tick
                )
        else:
            tick = self._maybe_start_step(
                dynamics, in_contact, contacts, upper, state.time_s, external
            )

        if tick is None:
            postural = self.config.postural
            height_m = self.standing_com_height_m
            if postural.lower_to_reach:
                height_m = reachable_com_height_m(
                    dynamics,
                    in_contact,
                    self.postural_reach_m,
                    height_m,
                    postural.max_lowering_leg_lengths * self.model.sizes.leg_length_m,
                )
            inputs = postural_inputs(
                dynamics,
                in_contact,
                height_m,
                upper,
                self.config.postural,
                self.model.sizes,
                self.stance_offsets,
                self._inset_support_polygon(dynamics, in_contact)
                if self.config.postural.clamp_to_support_polygon
                else None,
            )
            phase = Phase.POSTURAL
        else:
            inputs = tick.inputs
            phase = tick.phase
        bias = None
        if self.acceleration_bias is not None:
            bias = self.acceleration_bias.update(state.time_s, dynamics.v[6:])
        result = self.momentum.compute(dynamics, inputs, bias)
        if self.acceleration_bias is not None:
            self.acceleration_bias.planned(
                state.time_s,
                dynamics.v[6:],
                None if result.fallback else result.joint_accelerations[6:],
            )
        t2 = time.perf_counter()
        times = {**result.stage_times_us, "dynamics": (t1 - t0) * 1e6, "total": (t2 - t0) * 1e6}
        contact = result.contact
        swing = inputs.swing
        record = frozen_with_lazy_fields(  # the logged-only fields computed when first read
            ControlRecord,
            {
                "time_s": state.time_s,
                "phase": phase,
                "support_feet": inputs.support_feet,
                "swing_foot": swing.foot if swing is not None else None,
                "contacts": contacts,
                "com_position_m": dynamics.com_position_in_world_m,
                "com_velocity_mps": dynamics.com_velocity_in_world_mps,
                # eager: lazily they would keep the whole snapshot of the feet (Jacobians)
                "foot_positions_m": {f: k.position_in_world_m for f, k in dynamics.feet.items()},
                "foot_rotations": {f: k.rotation_in_world for f, k in dynamics.feet.items()},
                "cop_m": contact.cop_in_world_m,
                "external_wrench": estimate,
                "target_step_m": None if tick is None else tick.target_step_in_world_m,
                "swing_target_m": None if tick is None else tick.swing_target_in_world_m,
                "avoided": False if tick is None else tick.avoided,
                "touchdown": touched_down,
                "admissible_momentum_rate": contact.admissible_momentum_rate,
                "stage_times_us": times,
                "saturated": result.inverse_dynamics.saturated,
                "torque_ratio": result.inverse_dynamics.torque_ratio,
                "relaxed": result.relaxed,
                "fallback": result.fallback,
            },
            _LAZY_FIELDS,
            _lazy_fields,
            dynamics.com_position_in_world_m,
            dynamics.centroidal_momentum,
            dynamics.mass_kg,
            self.config.indicators,
            self.model.sizes.natural_frequency_radps,
            contact,
            inputs,
            external,
        )
        return frozen_from_fields(
            ControlOutput, {"torques_nm": result.torques_nm, "record": record, "momentum": result}
        )

    def _inset_support_polygon(
        self, dynamics: DynamicsSnapshot, feet: tuple[str, ...]
    ) -> SupportPolygon | None:
        """Support polygon of ``feet`` with the sole corners inset by the CoP margin."""
        if not feet:
            return None
        kin = dynamics.feet
        return soles_polygon(
            [kin[f].position_in_world_m for f in feet],
            [kin[f].rotation_in_world for f in feet],
            [self._inset_corners[f] for f in feet],
        )

    def _lowest_corner_z(self, dynamics: DynamicsSnapshot, name: str) -> float:
        """Height of the foot's lowest sole corner."""
        return float(np.min(sole_corners_xyz(dynamics, self.corners_in_sole, name)[:, 2]))

    def _maybe_start_step(
        self,
        dynamics: DynamicsSnapshot,
        in_contact: tuple[str, ...],
        contacts: dict[str, bool],
        upper: np.ndarray,
        time_s: float,
        external: np.ndarray | None = None,
    ) -> StepTick | None:
        """Start a reactive step if stepping is enabled and the trigger indicator says so
        (with ``stepping.step_from_single_support``, also with one of two feet in the air: that
        foot steps, from its lifting phase)."""
        if self.kind != "stepping":
            return None
        airborne = len(in_contact) < len(self._foot_names)
        if airborne and not (
            self.config.stepping.step_from_single_support
            and len(self._foot_names) == 2
            and len(in_contact) == 1
        ):
            return None
        sizes = self.model.sizes
        if not needs_step(
            dynamics,
            in_contact,
            self.corners_in_sole,
            self.config,
            sizes.natural_frequency_radps,
            external,
        ):
            return None
        if airborne:  # the airborne foot steps, from its lifting phase
            support = in_contact[0]
            swing = next(f for f in self._foot_names if f != support)
            return self._start_step(
                dynamics, contacts, upper, time_s, swing, support, external, airborne=True
            )
        choice = ReactiveStep.swing_choice(
            dynamics, self.config, sizes, self.corners_in_sole, external, self.stance_width_m
        )
        if not choice.useful:  # no step can help now: brake on the feet (postural), test again
            return None
        return self._start_step(
            dynamics,
            contacts,
            upper,
            time_s,
            choice.swing,
            choice.support,
            external,
            self.stance_width_m if choice.closing else 0.0,
        )

    def _start_step(
        self,
        dynamics: DynamicsSnapshot,
        contacts: dict[str, bool],
        upper: np.ndarray,
        time_s: float,
        swing: str,
        support: str,
        external: np.ndarray | None = None,
        min_width_m: float = 0.0,
        airborne: bool = False,
    ) -> StepTick:
        """Start a reactive step of ``swing`` on ``support`` (the supervisor has decided) and run
        its first tick (``min_width_m``: a closing step's width; ``airborne``: the swing foot is
        already off the ground; ReactiveStep)."""
        self.step_in_progress = ReactiveStep(
            self.config,
            self.model.sizes,
            self.corners_in_sole,
            swing,
            support,
            self.standing_com_height_m,
            self.leg_reach_m,
            min_width_m,
            airborne,
        )
        return self.step_in_progress.tick(dynamics, contacts, upper, time_s, external)
