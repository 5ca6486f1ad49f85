"""Trajectory-free reactive stepping (paper Sec. III): one step as three phases.

Only the momentum controller's inputs are set; no CoM or swing-foot trajectory exists anywhere.
Throughout: k_d = 0, the upper body holds its default pose, l_d = l (the linear momentum the push
created is accepted, Γ_ld (l_d − l) = 0) and the angular momentum is the respected one.

Preparatory (eq. 3-4): both feet support; r_Gd = r*_Gd + α s_lat with r*_Gd the midpoint of the
feet at the current CoM height and s_lat the pelvis's lateral unit vector toward the support
foot. The swing foot is the foot farther from the target stepping point. Lift when the lift
indicator p_l (d_l = d_k = 2) leaves the support polygon scaled to 70 %.

Lifting (eq. 5-6): the support foot alone supports; r_Gd = r*_Gd, recomputed every tick.
s_des = target indicator (d_l = 4, d_k = 25), recomputed every tick and moved out of the
collision triangle (:mod:`.collision_avoidance`). The swing target lies on the ray from the CoM
r_G toward s_des at the distance L = 0.8 |r_G − p_support|:

    s_proj = r_G + L (s_des − r_G) / |s_des − r_G|,        T_d = (s_proj, level), v_d = 0.

Go to landing once the swing foot is within 2 cm of s_proj (and has left the ground: unloaded,
and its lowest sole corner higher than a small clearance).

Landing: as lifting with L = 1.0 |r_G − p_support|; the step ends at touchdown, detected from the
swing foot's force sensing (loaded again after having been unloaded, and nearly level).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum
from typing import NamedTuple

import numpy as np

from ...frozen import frozen_from_fields
from ...model.dynamics import STANDARD_GRAVITY, DynamicsSnapshot
from ...model.sizes import RobotSizes
from ..config import ControllerConfig
from ..geometry.desired_cop import desired_cop
from ..geometry.support_polygon import soles_polygon
from ..inputs import MomentumInputs, RespectedMomentum, SwingFootTarget
from ..momentum.tasks.pelvis_orientation import level_heading_rotation
from .collision_avoidance import avoid_support_foot, keep_clear_of_support
from .postural import feet_midpoint_xy

#: Feet whose distances to the target stepping point differ by less than this are a tie, broken
#: by name (the last in alphabetical order swings: "right" for the shipped robots).
SWING_TIE_TOLERANCE_M = 1e-6


class Phase(str, Enum):
    """Controller phase, as recorded in every tick's record."""

    POSTURAL = "postural"
    PREPARATORY = "preparatory"
    LIFTING = "lifting"
    LANDING = "landing"


@dataclass(frozen=True)
class StepTick:
    """What one stepping tick decided (for the record).

    Attributes:
        inputs: the momentum-controller inputs.
        phase: the phase that produced them.
        target_step_in_world_m: s_des after collision avoidance (None in preparatory).
        raw_target_step_in_world_m: s_des before collision avoidance.
        swing_target_in_world_m: s_proj (None in preparatory).
        avoided: whether collision avoidance moved s_des.
        touchdown: whether the swing foot touched down this tick (the step is over).
    """

    inputs: MomentumInputs
    phase: Phase
    target_step_in_world_m: np.ndarray | None
    raw_target_step_in_world_m: np.ndarray | None
    swing_target_in_world_m: np.ndarray | None
    avoided: bool
    touchdown: bool


def sole_corners_in_world(
    dynamics: DynamicsSnapshot, corners_in_sole: dict[str, np.ndarray], feet: tuple[str, ...]
) -> np.ndarray:
    """World positions of the sole corners of ``feet`` (4 × len(feet), 3), C-contiguous: what
    :meth:`SupportPolygon.from_points` takes without a copy."""
    return np.concatenate(
        [
            dynamics.feet[f].position_in_world_m
            + corners_in_sole[f] @ dynamics.feet[f].rotation_in_world.T
            for f in feet
        ]
    )


def sole_corners_xy(
    dynamics: DynamicsSnapshot, corners_in_sole: dict[str, np.ndarray], feet: tuple[str, ...]
) -> np.ndarray:
    """Ground-plane corners of the soles of ``feet`` (4 × len(feet), 2)."""
    return sole_corners_in_world(dynamics, corners_in_sole, feet)[:, :2]


def sole_corners_xyz(
    dynamics: DynamicsSnapshot, corners_in_sole: dict[str, np.ndarray], foot: str
) -> np.ndarray:
    """World positions (4, 3) of one foot's sole corners."""
    kin = dynamics.feet[foot]
    return kin.position_in_world_m + corners_in_sole[foot] @ kin.rotation_in_world.T


def within_step_length(target_xy: np.ndarray, support_xy: np.ndarray, limit_m: float) -> np.ndarray:
    """``target_xy`` moved toward ``support_xy`` until at most ``limit_m`` from it (the legs'
    reach, SteppingConfig.max_step_length_leg_lengths)."""
    reach = target_xy - support_xy
    distance = math.sqrt(float(reach @ reach))
    return support_xy + reach * (limit_m / distance) if distance > limit_m else target_xy.copy()


def _lateral_axis(rotation_in_world: np.ndarray) -> np.ndarray:
    """The ground-plane unit vector 90° left of a frame's heading (its x axis projected)."""
    heading = rotation_in_world[:2, 0]
    heading = heading / max(float(np.linalg.norm(heading)), 1e-9)
    return np.array([-heading[1], heading[0]])


def _crosses_over(
    dynamics: DynamicsSnapshot,
    swing: str,
    support: str,
    target: np.ndarray,
    margin_m: float,
    min_angle_deg: float,
) -> bool:
    """Whether stepping ``swing`` to ``target`` crosses over ``support``: the target lies across
    the line through the support foot along the pelvis's heading from the swing foot, by more
    than ``margin_m`` (a forward step that drifts a little inward is not a cross-over), in a
    direction at least ``min_angle_deg`` off that heading (a target well ahead is reached by
    passing beside the support foot)."""
    support_kin = dynamics.feet[support]
    lateral = _lateral_axis(dynamics.base_rotation_in_world)  # pelvis: steadier than a sole
    heading = np.array([lateral[1], -lateral[0]])
    origin = support_kin.position_in_world_m[:2]
    swing_side = float(lateral @ (dynamics.feet[swing].position_in_world_m[:2] - origin))
    target_side = float(lateral @ (target[:2] - origin))
    along = float(heading @ (target[:2] - origin))
    across = swing_side * target_side < 0.0 and abs(target_side) > margin_m
    return across and np.degrees(np.arctan2(abs(target_side), abs(along))) >= min_angle_deg


def reach_miss_m(
    dynamics: DynamicsSnapshot,
    support: str,
    corners_in_sole: dict[str, np.ndarray],
    config: ControllerConfig,
    sizes: RobotSizes,
) -> float:
    """How far the capture point will lie beyond the step reach of ``support`` once a step on
    that foot alone is over (negative: within reach), by the linear inverted pendulum.

    With ξ = r + ṙ/ω the capture point (ground plane, ω = √(g / r_z)) and c the point of the support
    sole nearest it (the CoP can go no farther), ξ moves away from c as ξ(T) = c + (ξ − c) e^{ωT}
    while the foot swings; T = κ/ω with κ = ``stepping.step_time_constants``. The swing foot lands
    at most l_max (``stepping.max_step_length_leg_lengths`` × the leg length) from the support
    sole's centre p, so the step captures the body if |ξ(T) − p| ≤ l_max:

        miss = |c + (ξ − c) e^κ − p| − l_max.
    """
    com = dynamics.com_position_in_world_m
    omega = math.sqrt(STANDARD_GRAVITY / max(float(com[2]), 1e-3))
    velocity = dynamics.centroidal_momentum[:2] / dynamics.mass_kg
    capture = com[:2] + velocity / omega
    kin = dynamics.feet[support]
    sole = soles_polygon(
        [kin.position_in_world_m], [kin.rotation_in_world], [corners_in_sole[support]]
    )
    nearest = sole.clamp(capture)
    growth = math.exp(config.stepping.step_time_constants)
    later = nearest + (capture - nearest) * growth
    offset = later - kin.position_in_world_m[:2]
    l_max = config.stepping.max_step_length_leg_lengths * sizes.leg_length_m
    return math.sqrt(float(offset @ offset)) - l_max


def _momentum_inputs(
    l_rate: np.ndarray,
    k_rate: np.ndarray,
    upper_body_accelerations: np.ndarray,
    support_feet: tuple[str, ...],
    swing: SwingFootTarget | None,
) -> MomentumInputs:
    """``MomentumInputs(..., RespectedMomentum.ANGULAR)`` without its __init__ (speed)."""
    return frozen_from_fields(
        MomentumInputs,
        {
            "linear_momentum_rate_n": l_rate,
            "angular_momentum_rate_nm": k_rate,
            "upper_body_accelerations_radps2": upper_body_accelerations,
            "support_feet": support_feet,
            "swing": swing,
            "respected": RespectedMomentum.ANGULAR,
        },
    )


def _step_tick(
    inputs: MomentumInputs,
    phase: Phase,
    target: np.ndarray | None,
    raw_target: np.ndarray | None,
    s_proj: np.ndarray | None,
    avoided: bool,
    touchdown: bool,
) -> StepTick:
    """``StepTick(...)`` without its __init__ (speed)."""
    return frozen_from_fields(
        StepTick,
        {
            "inputs": inputs,
            "phase": phase,
            "target_step_in_world_m": target,
            "raw_target_step_in_world_m": raw_target,
            "swing_target_in_world_m": s_proj,
            "avoided": avoided,
            "touchdown": touchdown,
        },
    )


class SwingChoice(NamedTuple):
    """The supervisor's choice of a step (:meth:`ReactiveStep.swing_choice`).

    Attributes:
        swing / support: the feet.
        useful: whether the step can help (otherwise the robot brakes on its feet).
        closing: a closing step: the swing foot lands on its own side of the support foot, at
            least the standing stance width from it (``stepping.closing_steps``).
    """

    swing: str
    support: str
    useful: bool
    closing: bool


class ReactiveStep:
    """State machine of one reactive step, from trigger to touchdown."""

    def __init__(
        self,
        config: ControllerConfig,
        sizes: RobotSizes,
        corners_in_sole: dict[str, np.ndarray],
        swing_foot: str,
        support_foot: str,
        standing_com_height_m: float,
        leg_reach_m: dict[str, float] | None = None,
        min_width_m: float = 0.0,
        airborne: bool = False,
    ) -> None:
        """``airborne``: the swing foot is already off the ground (a step from single
        support): the step starts in its lifting phase."""
        self.config = config
        #: s_des is kept at least this far to the swing foot's side of the support foot (a
        #: closing step: the standing stance width; see also
        #: ``stepping.min_step_width_stance_widths``).
        self.min_width_m = max(
            min_width_m, config.stepping.min_step_width_stance_widths * sizes.stance_width_m
        )
        #: the robot's sizes, the units of the relative settings (control/config.py).
        self.sizes = sizes
        #: per foot, the swing leg's usable length L, hip to sole (see :meth:`_com_star`).
        self.leg_reach_m = leg_reach_m or {}
        self.standing_com_height_m = standing_com_height_m
        self.corners_in_sole = corners_in_sole
        self.swing_foot = swing_foot
        self.support_foot = support_foot
        self.phase = Phase.LIFTING if airborne else Phase.PREPARATORY
        self._previous_target: tuple[float, list[float]] | None = None
        self._target_velocity = [0.0, 0.0, 0.0]
        self._left_ground = airborne  # the swing foot has been unloaded since the lift began
        self._liftoff_xy: np.ndarray | None = None  # swing sole's ground point at lift-off
        self._avoid_side = 0  # side of the collision triangle chosen for this step
        self._external_wrench: np.ndarray | None = None  # this tick's estimate (see tick)
        # Per-step constants, once instead of every tick (speed): the sole half sizes for
        # keep_clear_of_support and the touchdown tilt limit as cos θ.
        self._sole_half_sizes = {
            f: (float(np.max(c[:, 0])), float(np.max(c[:, 1]))) for f, c in corners_in_sole.items()
        }
        self._flat_min_normal_z = float(np.cos(np.radians(config.stepping.touchdown_max_tilt_deg)))
        self._corners = {
            f: np.ascontiguousarray(c, dtype=float) for f, c in corners_in_sole.items()
        }

    def _swing_target_velocity(self, time_s: float, s_proj: np.ndarray) -> np.ndarray:
        """v_d: zero in the paper; optionally the (low-passed) rate of change of s_proj."""
        cfg = self.config.stepping
        if not cfg.swing_velocity_feedforward:
            return np.zeros(6)
        s_now = s_proj.tolist()  # three numbers: plain floats (the same arithmetic, faster)
        if self._previous_target is not None:
            t_prev, s_prev = self._previous_target
            dt = time_s - t_prev
            if dt > 0.0:
                blend = min(1.0, dt / max(cfg.swing_velocity_filter_s, dt))
                vx, vy, vz = self._target_velocity
                self._target_velocity = [
                    vx + blend * ((s_now[0] - s_prev[0]) / dt - vx),
                    vy + blend * ((s_now[1] - s_prev[1]) / dt - vy),
                    vz + blend * ((s_now[2] - s_prev[2]) / dt - vz),
                ]
        self._previous_target = (time_s, s_now)
        return np.array([*self._target_velocity, 0.0, 0.0, 0.0])

    @staticmethod
    def choose_swing_foot(
        dynamics: DynamicsSnapshot,
        config: ControllerConfig,
        sizes: RobotSizes,
        corners_in_sole: dict[str, np.ndarray],
        external_wrench: np.ndarray | None = None,
    ) -> tuple[str, str]:
        """(swing, support) by ``stepping.swing_foot_rule``: "farther", the foot farther from the
        target stepping point (paper); "nearer"; or "no_crossover", the farther foot unless that
        step would cross over the other foot, then the nearer one (a side step)."""
        choice = ReactiveStep.swing_choice(
            dynamics, config, sizes, corners_in_sole, external_wrench
        )
        return choice.swing, choice.support

    @staticmethod
    def swing_choice(
        dynamics: DynamicsSnapshot,
        config: ControllerConfig,
        sizes: RobotSizes,
        corners_in_sole: dict[str, np.ndarray],
        external_wrench: np.ndarray | None = None,
        stance_width_m: float = 0.0,
    ) -> SwingChoice:
        """(swing, support, useful, closing): :meth:`choose_swing_foot`'s choice, whether that
        step can help, and whether it is a closing step (``stepping.closing_steps``; none
        without the standing ``stance_width_m``, which a closing step keeps).

        With "no_crossover" a step is of no use when the farther foot's step would cross over
        the nearer foot and the nearer foot already stands where it would step to (the target
        lies on its sole, where its CoP can already go): the farther foot can then only land
        inside of the nearer one, and, while it swings, the body falls on the nearer foot
        alone. (After a side step, with the body still moving sideways, the target stepping
        point lies at the leading foot: braking on it does more than swinging the trailing
        foot in, and once the target has moved on, the leading foot steps again.)"""
        target = desired_cop(
            dynamics.com_position_in_world_m,
            dynamics.centroidal_momentum,
            dynamics.mass_kg,
            config.indicators.target,
            sizes.natural_frequency_radps,
            external_wrench,
        )
        distance = {
            f: float(np.linalg.norm(dynamics.feet[f].position_in_world_m[:2] - target[:2]))
            for f in dynamics.feet
        }
        names = sorted(dynamics.feet, key=lambda f: distance[f])
        farther, nearer = names[-1], names[0]
        if distance[farther] - distance[nearer] < SWING_TIE_TOLERANCE_M:
            # A symmetric push (straight ahead or back): rounding must not decide.
            by_name = sorted(dynamics.feet)
            nearer, farther = by_name[0], by_name[-1]
        rule = config.stepping.swing_foot_rule
        if rule == "nearer":
            return SwingChoice(nearer, farther, True, False)
        margin = config.stepping.crossover_margin_sole_widths * sizes.sole_width_m
        angle = config.stepping.crossover_min_angle_deg
        if rule == "no_crossover" and _crosses_over(
            dynamics, farther, nearer, target, margin, angle
        ):
            # A side step with the nearer foot, unless the target already lies on its sole:
            # lifting it and putting it back changes nothing while the body keeps falling. Where
            # the nearer foot would step: the target kept within the step length of the other
            # (then supporting) foot, as in the swing.
            landing = within_step_length(
                target[:2],
                dynamics.feet[farther].position_in_world_m[:2],
                config.stepping.max_step_length_leg_lengths * sizes.leg_length_m,
            )
            kin = dynamics.feet[nearer]
            sole = soles_polygon(
                [kin.position_in_world_m], [kin.rotation_in_world], [corners_in_sole[nearer]]
            )
            # Useful: the foot lands nearer the target than its sole now reaches, so that the
            # CoP can get closer to the target after the step than it can now.
            miss = float(np.linalg.norm(landing - target[:2]))
            if miss < sole.signed_distance(target):
                if config.stepping.closing_steps and stance_width_m > 0.0:
                    # The side step leaves the farther foot alone to carry the body while the
                    # nearer one swings: if the pendulum runs out of that foot's reach meanwhile
                    # and would stay nearer in reach on the nearer foot, the farther foot closes
                    # in on its own side of the nearer one instead (a closing step), provided
                    # it stands more than half a sole width wider than the stance width.
                    lateral = _lateral_axis(kin.rotation_in_world)
                    apart = abs(
                        float(
                            lateral
                            @ (
                                dynamics.feet[farther].position_in_world_m[:2]
                                - kin.position_in_world_m[:2]
                            )
                        )
                    )
                    half_width = float(np.max(corners_in_sole[farther][:, 1]))
                    if apart > stance_width_m + half_width:
                        side = reach_miss_m(dynamics, farther, corners_in_sole, config, sizes)
                        if (
                            side > 0.0
                            and reach_miss_m(dynamics, nearer, corners_in_sole, config, sizes)
                            < side
                        ):
                            return SwingChoice(farther, nearer, True, True)
                        # A side step that would leave the feet wider apart than the legs
                        # stand in with the body over one foot (RobotSizes.widest_stance_m):
                        # from there the next step cannot lift either foot without a leg's
                        # roll joints on their stops; the farther foot closes in first.
                        wide = abs(
                            float(
                                lateral @ (landing - dynamics.feet[farther].position_in_world_m[:2])
                            )
                        )
                        if (
                            config.stepping.closing_before_widest_stance
                            and wide > sizes.widest_stance_m
                        ):
                            return SwingChoice(farther, nearer, True, True)
                return SwingChoice(nearer, farther, True, False)
            return SwingChoice(farther, nearer, not config.stepping.skip_useless_steps, False)
        return SwingChoice(farther, nearer, True, False)

    def swing_target(
        self,
        com: np.ndarray,
        target: np.ndarray,
        support_pos: np.ndarray,
        phase: Phase,
        swing_pos: np.ndarray | None = None,
    ) -> np.ndarray:
        """s_proj: on the ray from the CoM toward s_des, at L = factor × |r_G − p_support|.

        Two safeguards of this project (see SteppingConfig): the point is kept at most
        the maximum swing height above the ground, and in landing, if the point at distance L
        is still above the ground, the ray is followed down to the landing press below the
        ground, just past s_des.
        """
        cfg = self.config.stepping
        leg_m = self.sizes.leg_length_m
        press_m = cfg.landing_press_leg_lengths * leg_m
        max_height_m = cfg.max_swing_height_leg_lengths * leg_m
        factor = cfg.lift_length_factor if phase is Phase.LIFTING else cfg.land_length_factor
        # |x| as sqrt(x · x), what np.linalg.norm computes, without its overhead (speed).
        to_support = com - support_pos
        length = factor * math.sqrt(to_support.dot(to_support))
        ray = target - com
        distance = max(math.sqrt(ray.dot(ray)), 1e-9)
        if phase is Phase.LANDING and cfg.landing_reaches_ground:
            # At least to the ground, and on along the ray to press_m below it: a target
            # on the ground surface itself leaves the sole resting there unloaded, sliding after
            # a receding s_des, and never touching down.
            drop = float(com[2] - target[2])
            press = (drop + press_m) / drop if drop > 1e-6 else 1.0
            length = max(length, distance * press)
        s_proj = com + length * ray / distance
        # Not deep into the floor (the paper's L can reach past s_des, below the ground); in
        # landing a little below it, so that the sole presses on the ground and loads rather
        # than coming to rest on it unloaded (a touchdown is detected by force sensing).
        floor = -press_m if phase is Phase.LANDING else 0.0
        s_proj[2] = min(max(s_proj[2], floor), max_height_m)
        if phase is Phase.LANDING and swing_pos is not None and cfg.landing_descent_slope > 0.0:
            # Come down only near the target: height at most slope × horizontal distance to go.
            to_go = s_proj[:2] - swing_pos[:2]
            remaining = math.sqrt(to_go.dot(to_go))
            floor = min(cfg.landing_descent_slope * remaining, max_height_m)
            s_proj[2] = max(s_proj[2], floor)
        return s_proj

    def _flat(self, dynamics: DynamicsSnapshot) -> bool:
        """The swing sole is tilted less than ``touchdown_max_tilt_deg`` from level.

        A loaded but steeply tilted foot (a toe or heel catching the ground) is not yet a
        support: the landing PD, whose orientation target is level, keeps flattening it.
        """
        normal_z = float(dynamics.feet[self.swing_foot].rotation_in_world[2, 2])
        return normal_z >= self._flat_min_normal_z

    def _lifted(self, swing_pos: np.ndarray, s_proj: np.ndarray) -> bool:
        """Lifting is over: the swing foot is within the switch distance of s_proj (paper), or,
        with ``switch_on_height``, has risen to within that distance of s_proj's height."""
        cfg = self.config.stepping
        switch_m = cfg.landing_switch_distance_sole_lengths * self.sizes.sole_length_m
        offset = swing_pos - s_proj
        if math.sqrt(offset.dot(offset)) < switch_m:
            return True
        return cfg.switch_on_height and swing_pos[2] >= s_proj[2] - switch_m

    def _momentum_rates(
        self, dynamics: DynamicsSnapshot, com_target: Sequence[float], stiffness: Sequence[float]
    ) -> tuple[np.ndarray, np.ndarray]:
        """Eq. 1-2 with k_d = 0, l_d = l horizontally and l_d,z = 0 (vertical damping);
        ``stiffness`` Γ_lp in ω² (x, y, z)."""
        cfg = self.config.stepping
        omega = self.sizes.natural_frequency_radps
        omega2 = omega * omega
        mass = dynamics.mass_kg
        # Plain floats, element by element the arithmetic of the vector form (speed).
        rx, ry, rz = dynamics.com_position_in_world_m.tolist()
        _, _, lz, kx, ky, kz = dynamics.centroidal_momentum.tolist()
        tx, ty, tz = com_target
        sx, sy, sz = (omega2 * s for s in stiffness)
        dx, dy, dz = (omega * d for d in cfg.angular_damping_omega)
        l_rate = np.array(
            [
                sx * mass * (tx - rx),
                sy * mass * (ty - ry),
                sz * mass * (tz - rz) - cfg.vertical_damping_omega * omega * lz,
            ]
        )
        return l_rate, np.array([-dx * kx, -dy * ky, -dz * kz])

    def _com_star(
        self, dynamics: DynamicsSnapshot, step_target: np.ndarray | None = None
    ) -> list[float]:
        """r*_Gd: the midpoint of the feet, at the standing or the current CoM height, lowered
        while a swing foot's step target (``step_target``) lies beyond the straight swing leg's
        reach from its hip at the current hip height (``lower_to_reach``): by the drop that
        brings the hip to h = √(L² − d²), d the horizontal hip-to-target distance, at most
        ``max_lowering_leg_lengths`` × L. Recomputed every tick from the state, it is no
        planned trajectory; after the touchdown the standing height is asked for again."""
        cfg = self.config.stepping
        height = (
            self.standing_com_height_m
            if cfg.hold_standing_height
            else float(dynamics.com_position_in_world_m[2])
        )
        reach = self.leg_reach_m.get(self.swing_foot)
        if step_target is not None and cfg.lower_to_reach and reach:
            hip = dynamics.feet[self.swing_foot].hip_position_in_world_m
            d = float(np.linalg.norm(hip[:2] - step_target[:2]))
            reachable = math.sqrt(max(reach * reach - d * d, 0.0))
            drop = min(max(float(hip[2]) - reachable, 0.0), cfg.max_lowering_leg_lengths * reach)
            height -= drop
        return [*feet_midpoint_xy(dynamics), height]

    def tick(
        self,
        dynamics: DynamicsSnapshot,
        contacts: dict[str, bool],
        upper_body_accelerations: np.ndarray,
        time_s: float = 0.0,
        external_wrench: np.ndarray | None = None,
    ) -> StepTick:
        """Inputs for this tick; advances the phase when its exit condition holds
        (``external_wrench``: the estimated disturbance still acting, for the indicators)."""
        self._external_wrench = external_wrench
        cfg = self.config.stepping
        com = dynamics.com_position_in_world_m

        if self.phase is Phase.PREPARATORY:
            if cfg.rechoose_swing_in_preparatory:
                self.swing_foot, self.support_foot = self.choose_swing_foot(
                    dynamics, self.config, self.sizes, self.corners_in_sole, external_wrench
                )
            lift = desired_cop(
                com,
                dynamics.centroidal_momentum,
                dynamics.mass_kg,
                self.config.indicators.lift,
                self.sizes.natural_frequency_radps,
                external_wrench,
            )
            both = (dynamics.feet[self.swing_foot], dynamics.feet[self.support_foot])
            polygon = soles_polygon(
                [k.position_in_world_m for k in both],
                [k.rotation_in_world for k in both],
                [self._corners[self.swing_foot], self._corners[self.support_foot]],
            ).scaled(cfg.lift_polygon_scale)
            if polygon.contains(lift):
                lateral = dynamics.base_rotation_in_world[:, 1].copy()
                lateral[2] = 0.0
                lateral /= math.sqrt(lateral.dot(lateral))
                to_support = (
                    dynamics.feet[self.support_foot].position_in_world_m
                    - dynamics.feet[self.swing_foot].position_in_world_m
                )
                if np.dot(lateral, to_support) < 0.0:
                    lateral = -lateral
                alpha = cfg.alpha_stance_widths * self.sizes.stance_width_m
                return self._double_support(
                    dynamics,
                    [
                        c + alpha * s
                        for c, s in zip(self._com_star(dynamics), lateral.tolist(), strict=True)
                    ],
                    cfg.preparatory_com_stiffness_omega2,
                    upper_body_accelerations,
                    touchdown=False,
                )
            self.phase = Phase.LIFTING

        swing_loaded = contacts.get(self.swing_foot, False)
        lowest = float(
            np.min(sole_corners_xyz(dynamics, self.corners_in_sole, self.swing_foot)[:, 2])
        )
        leg_m = self.sizes.leg_length_m
        self._left_ground = self._left_ground or (
            not swing_loaded and lowest > cfg.liftoff_clearance_leg_lengths * leg_m
        )
        on_ground = lowest <= cfg.touchdown_height_leg_lengths * leg_m
        if (
            self.phase is Phase.LANDING
            and self._left_ground
            and swing_loaded
            and on_ground
            and self._flat(dynamics)
        ):
            return self._double_support(
                dynamics,
                self._com_star(dynamics),
                cfg.com_stiffness_omega2,
                upper_body_accelerations,
                touchdown=True,
            )

        raw_target, target, s_proj, avoided = self._swing_geometry(dynamics)
        heading = level_heading_rotation([dynamics.feet[self.support_foot].rotation_in_world])
        l_rate, k_rate = self._momentum_rates(
            dynamics, self._com_star(dynamics, target), cfg.com_stiffness_omega2
        )
        # The dataclasses below are built with frozen_from_fields: what their __init__ makes,
        # without its per-field cost (speed).
        swing = frozen_from_fields(
            SwingFootTarget,
            {
                "foot": self.swing_foot,
                "position_in_world_m": s_proj,
                "rotation_in_world": heading,
                "velocity_in_world": self._swing_target_velocity(time_s, s_proj),
            },
        )
        inputs = _momentum_inputs(
            l_rate, k_rate, upper_body_accelerations, (self.support_foot,), swing
        )
        return _step_tick(inputs, self.phase, target, raw_target, s_proj, avoided, False)

    def _swing_geometry(
        self, dynamics: DynamicsSnapshot
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
        """(raw s_des, s_des, s_proj, avoided) of a lifting or landing tick; switches to landing
        when the lifting phase is over."""
        cfg = self.config.stepping
        com = dynamics.com_position_in_world_m
        raw_target = desired_cop(
            com,
            dynamics.centroidal_momentum,
            dynamics.mass_kg,
            self.config.indicators.target,
            self.sizes.natural_frequency_radps,
            self._external_wrench,
        )
        target = raw_target.copy()
        avoided = False
        support_pos = dynamics.feet[self.support_foot].position_in_world_m
        swing_pos = dynamics.feet[self.swing_foot].position_in_world_m
        leg_m = self.sizes.leg_length_m
        target[:2] = within_step_length(
            target[:2], support_pos[:2], cfg.max_step_length_leg_lengths * leg_m
        )
        if self.min_width_m > 0.0 and cfg.swing_foot_rule == "no_crossover":
            target[:2] = self._keep_on_swing_side(dynamics, target[:2], self.min_width_m)
        if self._liftoff_xy is None:
            self._liftoff_xy = swing_pos[:2].copy()
        if cfg.collision_avoidance:
            xy = target[:2]
            if self.min_width_m <= 0.0:
                # (The triangle guards targets beyond the support foot; a step kept to its own
                # side needs only its landing kept clear of the support sole.)
                apex = self._liftoff_xy if cfg.collision_apex_at_liftoff else swing_pos[:2]
                xy, avoided, self._avoid_side = avoid_support_foot(
                    xy,
                    apex,
                    support_pos[:2],
                    cfg.collision_height_leg_lengths * leg_m,
                    cfg.collision_half_base_leg_lengths * leg_m,
                    self._avoid_side,
                )
            half_length, half_width = self._sole_half_sizes[self.support_foot]
            xy, cleared = keep_clear_of_support(
                xy,
                support_pos[:2],
                dynamics.feet[self.support_foot].rotation_in_world,
                half_length,
                half_width,
                cfg.landing_clearance_sole_widths * self.sizes.sole_width_m,
            )
            avoided = avoided or cleared
            target[:2] = xy
        s_proj = self.swing_target(com, target, support_pos, self.phase, swing_pos)
        if self.phase is Phase.LIFTING and self._left_ground and self._lifted(swing_pos, s_proj):
            self.phase = Phase.LANDING
            self._previous_target = None  # s_proj jumps with L: no velocity across the switch
            s_proj = self.swing_target(com, target, support_pos, self.phase, swing_pos)
        if cfg.collision_avoidance:
            s_proj[:2] = self._pass_beside_support(dynamics, s_proj[:2], swing_pos[:2])
        return raw_target, target, s_proj, avoided

    def _pass_beside_support(
        self, dynamics: DynamicsSnapshot, target_xy: np.ndarray, swing_xy: np.ndarray
    ) -> np.ndarray:
        """The swing target kept beside the support sole until the swing foot has passed it.

        In the support sole's frame (x along its heading, y toward the side the swing foot
        lifted from), while the swing sole still overlaps the support sole along x
        (|x_sw| < 2 a + c, a the half length, c the landing clearance) or lies on the other
        side of it from the target, the target's y is kept at least 2 b + c (b the half width):
        the straight path of a swing foot to a target in front of (or behind) the support foot
        would otherwise run into it, which the paper's triangle, a test on the target alone,
        does not see."""
        cfg = self.config.stepping
        origin, lateral = self._swing_side_axis(dynamics)
        heading = _lateral_axis(dynamics.feet[self.support_foot].rotation_in_world)
        heading = np.array([heading[1], -heading[0]])
        half_length, half_width = self._sole_half_sizes[self.support_foot]
        clearance = cfg.landing_clearance_sole_widths * self.sizes.sole_width_m
        swing_along = float(heading @ (swing_xy - origin))
        target_along = float(heading @ (target_xy - origin))
        target_across = float(lateral @ (target_xy - origin))
        width = 2.0 * half_width + clearance
        alongside = abs(swing_along) < 2.0 * half_length + clearance
        behind = swing_along * target_along < 0.0
        if target_across >= width or not (alongside or behind):
            return target_xy
        return origin + target_along * heading + width * lateral

    def _swing_side_axis(self, dynamics: DynamicsSnapshot) -> tuple[np.ndarray, np.ndarray]:
        """(support sole centre, ground unit vector across its heading toward the side where the
        swing foot lifted off)."""
        support = dynamics.feet[self.support_foot]
        lateral = _lateral_axis(support.rotation_in_world)
        origin = support.position_in_world_m[:2]
        reference = (
            self._liftoff_xy
            if self._liftoff_xy is not None
            else dynamics.feet[self.swing_foot].position_in_world_m[:2]
        )
        if float(lateral @ (reference - origin)) < 0.0:
            lateral = -lateral
        return origin, lateral

    def _keep_on_swing_side(
        self, dynamics: DynamicsSnapshot, target_xy: np.ndarray, width_m: float
    ) -> np.ndarray:
        """``target_xy`` moved, across the support sole's heading, to at least ``width_m`` on the
        side of the support foot where the swing foot lifted off: y_s = max(y_s, w) with y_s the
        lateral coordinate toward that side."""
        origin, lateral = self._swing_side_axis(dynamics)
        across = float(lateral @ (target_xy - origin))
        if across >= width_m:
            return target_xy
        return target_xy + (width_m - across) * lateral

    def _double_support(
        self,
        dynamics: DynamicsSnapshot,
        com_target: Sequence[float],
        stiffness: Sequence[float],
        upper_body_accelerations: np.ndarray,
        touchdown: bool,
    ) -> StepTick:
        """Both feet supporting, angular momentum respected: the preparatory phase, or the
        touchdown tick that ends the landing."""
        l_rate, k_rate = self._momentum_rates(dynamics, com_target, stiffness)
        inputs = _momentum_inputs(
            l_rate, k_rate, upper_body_accelerations, (self.swing_foot, self.support_foot), None
        )
        phase = Phase.LANDING if touchdown else Phase.PREPARATORY
        return _step_tick(inputs, phase, None, None, None, False, touchdown)
