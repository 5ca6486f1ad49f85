"""A trajectory-based capture-point stepping baseline on the same momentum controller.

The kind of controller the paper argues against (its Sec. I: planned CoM and swing-foot curves
tracked by PD), built from the same parts as :class:`~.controller.BalanceController` so that the
comparison is on equal terms: the same momentum controller (stages 1-3), contact estimation,
upper-body pose and postural balance between steps. Only the stepping differs: everything is
planned, then tracked.

Linear inverted pendulum (LIP), horizontal plane, world frame: CoM height z₀ (the standing CoM
height), ω = √(g/z₀), instantaneous capture point (ICP) ξ = r_xy + ṙ_xy/ω. With the CoP held at
p, r̈ = ω² (r − p) and

    r(t) = p + (r₀ − p) cosh ωt + (ṙ₀/ω) sinh ωt,     ξ(t) = p + (ξ₀ − p) e^{ωt}.

Trigger: the ICP leaves the support polygon of both (grounded) feet, scaled by
``trigger_polygon_scale``; postural balance cannot bring it back with the CoP in the polygon.

Plan (at the trigger, and once more at lift-off with ``replan_at_liftoff``):

- swing foot: the foot on the ICP's side of the feet midpoint (along the pelvis's lateral
  axis), the other one supports, so that a side push gives a side step, never a cross-over;
- landing point s: the ICP predicted at touchdown with the CoP at the support sole's centre,
  s = p + (ξ − p) e^{ω T} (T the time left to touchdown), plus the step offset along the
  ICP's direction of travel, then kept at least the minimum step width to the swing side of
  the support foot (support-heading frame) and within the maximum step length of it;
- CoM: the LIP trajectory above about p from the measured r₀, ṙ₀, tracked by PD,
  l̇_d = m (r̈_ref + K_p (r_ref − r) + K_d (ṙ_ref − ṙ)), height held at z₀;
- swing foot: from its lift-off point to s in the swing duration along a minimum-jerk
  profile horizontally, m(τ) = 10τ³ − 15τ⁴ + 6τ⁵, and vertically a bump of apex h,
  z(τ) = z_lo (1 − m) + z_end m + 16 h τ² (1 − τ)², with z_end = −(touchdown depth) so
  that it presses onto the ground; T_d = (spline point, support heading), v_d = its derivative.

Phases, as recorded: PREPARATORY (both feet support, the CoM reference already the LIP about the
support foot: the weight moves onto it), LIFTING (τ < ½), LANDING (τ ≥ ½ and after the planned
touchdown time until contact). The step ends at touchdown (swing foot loaded, low and nearly
level, after ``touchdown_min_phase`` of the swing), or the maximum overrun after the planned
touchdown time; postural balance (or another planned step, if the ICP is still outside the
support polygon) follows.

The push is not known to the plan: it keeps acting on the body while the plan, computed from
the state at trigger or lift-off, is followed. That is the point of the comparison.

Control layer: imports ``model`` and ``control`` only, no simulator.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...config import apply_overrides
from ...errors import InvalidInputError
from ...model.dynamics import DynamicsSnapshot, RobotModel
from ...model.sizes import RobotSizes
from ..config import ControllerConfig
from ..controller import BalanceController
from ..geometry.support_polygon import SupportPolygon
from ..inputs import MomentumInputs, RespectedMomentum, SwingFootTarget
from ..momentum.tasks.pelvis_orientation import level_heading_rotation
from .postural import feet_midpoint
from .stepping import Phase, ReactiveStep, StepTick, sole_corners_xy, sole_corners_xyz

Vec3 = tuple[float, float, float]

#: Prefix of scenario config overrides that set :class:`CapturePointConfig` fields.
OVERRIDE_PREFIX = "capture_point."


@dataclass(frozen=True)
class CapturePointConfig:
    """Parameters of the capture-point stepping baseline, relative to the robot as the
    controller's (control/config.py: ``_leg_lengths``, ``_stance_widths``, ``_omega2``,
    ``_omega``, ``_time_constants`` = 1/ω; each default is the paper robot's former SI value
    over its unit, given in brackets).

    Attributes:
        trigger_polygon_scale: the ICP is tested against the support polygon scaled by this
            about its centroid. 1.0: step as soon as postural balance (CoP in the polygon) can no
            longer capture the ICP in the LIP sense; smaller steps earlier (0.8 was tried: no
            better on 100 N sideways or 120 N forward, × 0.5 s).
        preparatory_duration_time_constants: double-support weight shift before lift-off (the CoP
            moves onto the support foot while both feet still carry load). Tuned on a 100 N × 0.5 s
            backward push: 0.1 s lets the ICP run too far before the swing starts (the robot falls
            after two steps), 0.05 s recovers it; 0 lifts a loaded foot.
        swing_duration_time_constants: planned swing time, lift-off to touchdown: 1.05
            (0.3 s). Tuned: 0.4 s (DESIGN §5's
            Δt_s) lets the ICP diverge by e^{ωT} ≈ 4 before touchdown, so the planned step hits
            the 0.6 m length limit and the robot falls on the same backward push; 0.3 s
            (e^{ωT} ≈ 2.9) recovers it with two steps, 0.25 s no better.
        apex_height_leg_lengths: swing apex above the lift-off height; 0.111 (0.08 m) clears the
            ground with a human-like margin (the stepping controller keeps its swing target below
            0.10 m).
        touchdown_depth_leg_lengths: the spline ends this far below the ground (0.0138, 1 cm), so
            that the foot is pressed onto it rather than hovering at z = 0 under PD error.
        max_step_length_leg_lengths: landing within this distance of the support sole centre.
            0.829 (0.6 m), the same leg reach as the stepping controller's (DESIGN §5 l_max).
        min_step_width_stance_widths: (0.833, 0.15 m) the landing point is kept at least this far to
            the swing side of the support sole centre (support-heading frame): the 0.11 m wide soles
            then keep 4 cm between their edges, and the swing foot never crosses over (0.18 m, the
            standing stance width, was tried: no better on 120 N forward or 140 N backward × 0.5 s).
        step_offset_leg_lengths: land this far beyond the predicted ICP, along its direction of
            travel (0: step onto the ICP itself, the classical capture-point rule).
        replan_at_liftoff: plan again (landing point and CoM reference) from the state measured
            at lift-off; the push may have gone on during the weight shift. Nothing is re-planned
            during the swing.
        com_stiffness_omega2 / com_damping_omega: PD gains (in ω², ω) tracking the CoM reference.
            2.44 ω² and 3.14 ω (30 s⁻² and 11 s⁻¹) horizontally (critically damped, ω_n ≈ 5.5 rad/s,
            near the LIP's ω ≈ 3.6 so that tracking does not fight the pendulum's own motion), the
            postural 3.26 ω² / 3.59 ω vertically.
        angular_damping_omega: Γ_kd (in ω) with k_d = 0, as postural balance and stepping.
        respected: "angular" (the trunk kept upright, the CoM tracking given up first when not
            admissible; the stepping controller's choice) or "linear" (the CoM reference kept,
            the body leans). "angular" is the better baseline: with "linear" the 100 N × 0.5 s
            backward push, which "angular" recovers, ends in a fall after one step.
        touchdown_min_phase: a load on the swing foot counts as touchdown only after this
            fraction of the swing (the foot is still loaded right after lift-off).
        touchdown_height_leg_lengths / touchdown_max_tilt_deg: touchdown also needs the swing sole's
            lowest corner this close to the ground and its tilt below this.
        max_overrun_time_constants: (1.05, 0.3 s) the step ends this long after the planned
            touchdown time even without a detected touchdown (postural balance then puts the foot
            down).
    """

    trigger_polygon_scale: float = 1.0
    preparatory_duration_time_constants: float = 0.175
    swing_duration_time_constants: float = 1.05
    apex_height_leg_lengths: float = 0.111
    touchdown_depth_leg_lengths: float = 0.0138
    max_step_length_leg_lengths: float = 0.829
    min_step_width_stance_widths: float = 0.833
    step_offset_leg_lengths: float = 0.0
    replan_at_liftoff: bool = True
    com_stiffness_omega2: Vec3 = (2.44, 2.44, 3.26)
    com_damping_omega: Vec3 = (3.14, 3.14, 3.59)
    angular_damping_omega: Vec3 = (2.85, 2.85, 2.85)
    respected: str = "angular"
    touchdown_min_phase: float = 0.5
    touchdown_height_leg_lengths: float = 0.0138
    touchdown_max_tilt_deg: float = 10.0
    max_overrun_time_constants: float = 1.05


def split_overrides(overrides: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """(ControllerConfig overrides, CapturePointConfig overrides without the prefix)."""
    base = {k: v for k, v in overrides.items() if not k.startswith(OVERRIDE_PREFIX)}
    cp = {
        k[len(OVERRIDE_PREFIX) :]: v for k, v in overrides.items() if k.startswith(OVERRIDE_PREFIX)
    }
    return base, cp


def capture_point_config(overrides: Mapping[str, Any] | None = None) -> CapturePointConfig:
    """The defaults with (un-prefixed) overrides applied and validated."""
    cfg = apply_overrides(CapturePointConfig(), dict(overrides or {}), key_prefix=OVERRIDE_PREFIX)
    if cfg.respected not in ("angular", "linear"):
        raise InvalidInputError(
            f"capture_point.respected must be 'angular' or 'linear', got {cfg.respected!r}"
        )
    for name in (
        "swing_duration_time_constants",
        "max_step_length_leg_lengths",
        "trigger_polygon_scale",
    ):
        if getattr(cfg, name) <= 0.0:
            raise InvalidInputError(f"capture_point.{name} must be > 0, got {getattr(cfg, name)!r}")
    return cfg


# ----------------------------------------------------------------------------- the plan
@dataclass(frozen=True)
class LipReference:
    """CoM reference of a LIP with its CoP held at ``pivot_xy`` from ``(r₀, ṙ₀)`` at ``t0_s``."""

    t0_s: float
    com_xy_m: np.ndarray
    com_velocity_xy_mps: np.ndarray
    pivot_xy_m: np.ndarray
    omega_radps: float

    def at(self, time_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(r_ref, ṙ_ref, r̈_ref) in the ground plane (2,) each at ``time_s``.

        r = p + (r₀ − p) cosh ωt + (ṙ₀/ω) sinh ωt;  ṙ = ω (r₀ − p) sinh ωt + ṙ₀ cosh ωt;
        r̈ = ω² (r − p).
        """
        w = self.omega_radps
        t = max(time_s - self.t0_s, 0.0)
        c, s = math.cosh(w * t), math.sinh(w * t)
        offset = self.com_xy_m - self.pivot_xy_m
        position = self.pivot_xy_m + offset * c + self.com_velocity_xy_mps * (s / w)
        velocity = offset * (w * s) + self.com_velocity_xy_mps * c
        return position, velocity, w * w * (position - self.pivot_xy_m)


def capture_point_xy(dynamics: DynamicsSnapshot, omega_radps: float) -> np.ndarray:
    """Instantaneous capture point ξ = r_xy + ṙ_xy / ω (2,), world frame."""
    return (
        dynamics.com_position_in_world_m[:2] + dynamics.com_velocity_in_world_mps[:2] / omega_radps
    )


def predicted_capture_point(
    capture_xy: np.ndarray, pivot_xy: np.ndarray, omega_radps: float, horizon_s: float
) -> np.ndarray:
    """ξ(T) = p + (ξ₀ − p) e^{ωT}: the ICP after ``horizon_s`` with the CoP held at p."""
    return pivot_xy + (capture_xy - pivot_xy) * math.exp(omega_radps * horizon_s)


def constrain_landing(
    target_xy: np.ndarray,
    support_xy: np.ndarray,
    support_rotation: np.ndarray,
    side: float,
    min_width_m: float,
    max_length_m: float,
) -> np.ndarray:
    """The landing point kept reachable and beside the support foot (2,), world frame.

    In the support heading frame (x along the support sole, y to its left), with ``side`` = +1
    for a swing foot on the left of the support foot and −1 on the right: y ← side·max(side·y,
    w_min) (never across, at least w_min aside), then |(x, y)| ≤ l_max by shortening x first
    (the width is what keeps the feet apart), then y if w_min > l_max.
    """
    heading = level_heading_rotation([support_rotation])[:2, :2]
    rel = heading.T @ (np.asarray(target_xy, dtype=float) - support_xy)
    y = side * max(side * float(rel[1]), min_width_m)
    y = math.copysign(min(abs(y), max_length_m), y)
    x_reach = math.sqrt(max(max_length_m**2 - y * y, 0.0))
    x = min(max(float(rel[0]), -x_reach), x_reach)
    return support_xy + heading @ np.array([x, y])


@dataclass(frozen=True)
class SwingSpline:
    """Planned swing-foot path from ``start_m`` to ``end_m`` in ``duration_s`` from ``t0_s``."""

    t0_s: float
    duration_s: float
    start_m: np.ndarray
    end_m: np.ndarray
    apex_height_m: float

    def at(self, time_s: float) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,), velocity (3,)) at ``time_s``; held at the end after ``duration_s``.

        τ = (t − t0)/T clipped to [0, 1]; m(τ) = 10τ³ − 15τ⁴ + 6τ⁵ (zero velocity and
        acceleration at both ends); horizontal p = a + (b − a) m; vertical
        z = a_z + (b_z − a_z) m + 16 h τ²(1 − τ)², whose bump peaks at h for τ = ½.
        """
        tau = min(max((time_s - self.t0_s) / self.duration_s, 0.0), 1.0)
        m = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)
        dm = 30.0 * tau * tau * (1.0 - tau) ** 2 / self.duration_s
        delta = self.end_m - self.start_m
        position = self.start_m + delta * m
        velocity = delta * dm
        h = self.apex_height_m
        position[2] += 16.0 * h * tau * tau * (1.0 - tau) ** 2
        velocity[2] += 32.0 * h * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / self.duration_s
        if tau >= 1.0:
            velocity = np.zeros(3)
        return position, velocity

    def phase(self, time_s: float) -> float:
        """τ, unclipped above (> 1 after the planned touchdown time)."""
        return max((time_s - self.t0_s) / self.duration_s, 0.0)


def plan_landing(
    dynamics: DynamicsSnapshot,
    swing_foot: str,
    support_foot: str,
    config: CapturePointConfig,
    sizes: RobotSizes,
    horizon_s: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(predicted ICP ξ(T) + offset, constrained landing point), both (2,), world frame.

    ξ(T) = p + (ξ₀ − p) e^{ωT} about the support sole centre p (ω the robot's, ``sizes``),
    moved the step offset further
    along ξ(T) − p, then :func:`constrain_landing` on the swing foot's side of the support foot.
    """
    omega_radps = sizes.natural_frequency_radps
    support = dynamics.feet[support_foot]
    pivot = support.position_in_world_m[:2]
    capture = capture_point_xy(dynamics, omega_radps)
    predicted = predicted_capture_point(capture, pivot, omega_radps, horizon_s)
    travel = predicted - pivot
    norm = float(np.linalg.norm(travel))
    if norm > 1e-9:
        predicted = predicted + config.step_offset_leg_lengths * sizes.leg_length_m * travel / norm
    heading = level_heading_rotation([support.rotation_in_world])
    swing_xy = dynamics.feet[swing_foot].position_in_world_m[:2]
    side = 1.0 if float(heading[:2, 1] @ (swing_xy - pivot)) >= 0.0 else -1.0
    landing = constrain_landing(
        predicted,
        pivot,
        support.rotation_in_world,
        side,
        config.min_step_width_stance_widths * sizes.stance_width_m,
        config.max_step_length_leg_lengths * sizes.leg_length_m,
    )
    return predicted, landing


def choose_swing_foot(
    dynamics: DynamicsSnapshot,
    feet: tuple[str, str],
    config: CapturePointConfig,
    sizes: RobotSizes,
    horizon_s: float,
) -> tuple[str, str]:
    """(swing, support): the choice whose reachable landing point comes nearest the ICP
    predicted at touchdown about the support foot (:func:`plan_landing`), i.e. the step that
    best captures. A side push thus steps with the foot on the push side (the other choice
    could only cross over, which the landing constraint forbids); ties go to ``feet[0]``."""
    best: tuple[float, str, str] | None = None
    for swing, support in ((feet[0], feet[1]), (feet[1], feet[0])):
        predicted, landing = plan_landing(dynamics, swing, support, config, sizes, horizon_s)
        miss = float(np.linalg.norm(predicted - landing))
        if best is None or miss < best[0] - 1e-9:
            best = (miss, swing, support)
    assert best is not None
    return best[1], best[2]


class CapturePointStep(ReactiveStep):
    """One planned capture-point step, from trigger to touchdown.

    It takes a :class:`~.stepping.ReactiveStep`'s place in :class:`~.controller.BalanceController`
    (same ``tick`` interface and :class:`~.stepping.StepTick` result); none of the trajectory-free
    rules of its parent are used.
    """

    def __init__(
        self,
        config: ControllerConfig,
        cp_config: CapturePointConfig,
        sizes: RobotSizes,
        corners_in_sole: dict[str, np.ndarray],
        swing_foot: str,
        support_foot: str,
        standing_com_height_m: float,
    ) -> None:
        super().__init__(
            config, sizes, corners_in_sole, swing_foot, support_foot, standing_com_height_m
        )
        self.cp = cp_config
        self.omega_radps = sizes.natural_frequency_radps
        tau = 1.0 / self.omega_radps
        #: the planned durations, s: weight shift, swing, and the overrun allowed after it.
        self.preparatory_s = cp_config.preparatory_duration_time_constants * tau
        self.swing_s = cp_config.swing_duration_time_constants * tau
        self.overrun_s = cp_config.max_overrun_time_constants * tau
        self.respected = (
            RespectedMomentum.ANGULAR
            if cp_config.respected == "angular"
            else RespectedMomentum.LINEAR
        )
        self.reference: LipReference | None = None
        self.spline: SwingSpline | None = None
        self.landing_m: np.ndarray | None = None
        self.raw_landing_m: np.ndarray | None = None
        self.liftoff_time_s: float | None = None
        self.touchdown_time_s: float | None = None  # planned

    def plan(self, dynamics: DynamicsSnapshot, time_s: float, horizon_s: float) -> None:
        """CoM reference from the measured state and the landing point ``horizon_s`` ahead."""
        pivot = dynamics.feet[self.support_foot].position_in_world_m[:2].copy()
        self.reference = LipReference(
            time_s,
            dynamics.com_position_in_world_m[:2].copy(),
            dynamics.com_velocity_in_world_mps[:2].copy(),
            pivot,
            self.omega_radps,
        )
        predicted, landing = plan_landing(
            dynamics, self.swing_foot, self.support_foot, self.cp, self.sizes, horizon_s
        )
        self.raw_landing_m = np.array([predicted[0], predicted[1], 0.0])
        depth_m = self.cp.touchdown_depth_leg_lengths * self.sizes.leg_length_m
        self.landing_m = np.array([landing[0], landing[1], -depth_m])
        self.touchdown_time_s = time_s + horizon_s

    def _momentum_inputs(
        self,
        dynamics: DynamicsSnapshot,
        time_s: float,
        upper_body_accelerations: np.ndarray,
        support_feet: tuple[str, ...],
        swing: SwingFootTarget | None,
        com_target_xy: np.ndarray | None = None,
    ) -> MomentumInputs:
        """l̇_d = m (r̈_ref + K_p (r_ref − r) + K_d (ṙ_ref − ṙ)), z held at z₀; k̇_d = −Γ_kd k."""
        cp = self.cp
        mass = dynamics.mass_kg
        com = dynamics.com_position_in_world_m
        velocity = dynamics.com_velocity_in_world_mps
        if com_target_xy is None:
            assert self.reference is not None
            r_xy, v_xy, a_xy = self.reference.at(time_s)
        else:
            r_xy, v_xy, a_xy = com_target_xy, np.zeros(2), np.zeros(2)
        r_ref = np.array([r_xy[0], r_xy[1], self.standing_com_height_m])
        v_ref = np.array([v_xy[0], v_xy[1], 0.0])
        a_ref = np.array([a_xy[0], a_xy[1], 0.0])
        omega = self.omega_radps
        l_rate = mass * (
            a_ref
            + omega * omega * np.asarray(cp.com_stiffness_omega2) * (r_ref - com)
            + omega * np.asarray(cp.com_damping_omega) * (v_ref - velocity)
        )
        k_rate = -omega * np.asarray(cp.angular_damping_omega) * dynamics.centroidal_momentum[3:]
        return MomentumInputs(
            l_rate, k_rate, upper_body_accelerations, support_feet, swing, self.respected
        )

    def _touched_down(self, dynamics: DynamicsSnapshot, contacts: dict[str, bool]) -> bool:
        """Swing foot loaded, its lowest sole corner near the ground and its sole nearly level."""
        lowest = float(
            np.min(sole_corners_xyz(dynamics, self.corners_in_sole, self.swing_foot)[:, 2])
        )
        level = float(dynamics.feet[self.swing_foot].rotation_in_world[2, 2]) >= math.cos(
            math.radians(self.cp.touchdown_max_tilt_deg)
        )
        height_m = self.cp.touchdown_height_leg_lengths * self.sizes.leg_length_m
        return contacts.get(self.swing_foot, False) and lowest <= height_m and level

    def tick(
        self,
        dynamics: DynamicsSnapshot,
        contacts: dict[str, bool],
        upper_body_accelerations: np.ndarray,
        time_s: float = 0.0,
        external_wrench: np.ndarray | None = None,
    ) -> StepTick:
        """Inputs for this tick; advances the phase when its planned time has come (the
        baseline plans on the ICP alone: ``external_wrench`` is not used)."""
        cp = self.cp
        both = (self.swing_foot, self.support_foot)
        if self.reference is None:  # the trigger tick
            self.plan(dynamics, time_s, self.preparatory_s + self.swing_s)
            self.liftoff_time_s = time_s + self.preparatory_s
        assert self.liftoff_time_s is not None and self.landing_m is not None
        if self.phase is Phase.PREPARATORY:
            if time_s < self.liftoff_time_s - 1e-9:
                inputs = self._momentum_inputs(
                    dynamics, time_s, upper_body_accelerations, both, None
                )
                return StepTick(inputs, Phase.PREPARATORY, None, None, None, False, False)
            if cp.replan_at_liftoff:
                self.plan(dynamics, time_s, self.swing_s)
            start = dynamics.feet[self.swing_foot].position_in_world_m.copy()
            apex_m = cp.apex_height_leg_lengths * self.sizes.leg_length_m
            self.spline = SwingSpline(time_s, self.swing_s, start, self.landing_m.copy(), apex_m)
            self.phase = Phase.LIFTING
        assert self.spline is not None and self.landing_m is not None
        tau = self.spline.phase(time_s)
        if tau >= 0.5:
            self.phase = Phase.LANDING
        landed = tau >= cp.touchdown_min_phase and self._touched_down(dynamics, contacts)
        overrun = time_s >= self.spline.t0_s + self.spline.duration_s + self.overrun_s
        if landed or overrun:
            mid = feet_midpoint(dynamics, both)[:2]
            inputs = self._momentum_inputs(
                dynamics, time_s, upper_body_accelerations, both, None, com_target_xy=mid
            )
            return StepTick(inputs, Phase.LANDING, None, None, None, False, True)
        position, velocity = self.spline.at(time_s)
        swing = SwingFootTarget(
            foot=self.swing_foot,
            position_in_world_m=position,
            rotation_in_world=level_heading_rotation(
                [dynamics.feet[self.support_foot].rotation_in_world]
            ),
            velocity_in_world=np.concatenate([velocity, np.zeros(3)]),
        )
        inputs = self._momentum_inputs(
            dynamics, time_s, upper_body_accelerations, (self.support_foot,), swing
        )
        raw = self.raw_landing_m
        return StepTick(
            inputs,
            self.phase,
            self.landing_m.copy(),
            None if raw is None else raw.copy(),
            position,
            False,
            False,
        )


class CapturePointController(BalanceController):
    """Postural balance plus planned capture-point steps (kind "capture-point").

    Everything but the step is :class:`~.controller.BalanceController`'s: the same
    ``step(state)`` / ``reset()``, the same :class:`~.controller.ControlOutput` and
    :class:`~.controller.ControlRecord`, the same momentum controllers (the stepping one, with
    its stage-2 weights, while a step is in progress), contact estimation and postural balance.
    """

    def __init__(
        self,
        model: RobotModel,
        config: ControllerConfig | None = None,
        cp_config: CapturePointConfig | Mapping[str, Any] | None = None,
    ) -> None:
        super().__init__(model, config, kind="capture-point")
        self.cp_config = (
            cp_config
            if isinstance(cp_config, CapturePointConfig)
            else capture_point_config(cp_config)
        )
        self.omega_radps = model.sizes.natural_frequency_radps

    def capture_point_outside(
        self, dynamics: DynamicsSnapshot, in_contact: tuple[str, ...]
    ) -> bool:
        """Whether the ICP lies outside the (scaled) support polygon of ``in_contact``."""
        polygon = SupportPolygon.from_points(
            sole_corners_xy(dynamics, self.corners_in_sole, in_contact)
        )
        scale = self.cp_config.trigger_polygon_scale
        if scale != 1.0:
            polygon = polygon.scaled(scale)
        return not polygon.contains(capture_point_xy(dynamics, self.omega_radps))

    def _maybe_start_step(
        self,
        dynamics: DynamicsSnapshot,
        in_contact: tuple[str, ...],
        contacts: dict[str, bool],
        upper: np.ndarray,
        time_s: float,
        external: np.ndarray | None = None,
    ) -> StepTick | None:
        """Plan a step when both feet are down and the ICP has left their support polygon
        (on the ICP alone: ``external`` is not used)."""
        feet = self.model.description.foot_names
        if len(feet) != 2 or len(in_contact) < len(feet):
            return None
        if not self.capture_point_outside(dynamics, in_contact):
            return None
        cp = self.cp_config
        sizes = self.model.sizes
        swing, support = choose_swing_foot(
            dynamics,
            (feet[0], feet[1]),
            cp,
            sizes,
            (cp.preparatory_duration_time_constants + cp.swing_duration_time_constants)
            * sizes.time_constant_s,
        )
        self.step_in_progress = CapturePointStep(
            self.config,
            self.cp_config,
            sizes,
            self.corners_in_sole,
            swing,
            support,
            self.standing_com_height_m,
        )
        return self.step_in_progress.tick(dynamics, contacts, upper, time_s)


def config_dict(config: CapturePointConfig) -> dict[str, Any]:
    """JSON-ready dict of the baseline's parameters."""
    return dataclasses.asdict(config)
