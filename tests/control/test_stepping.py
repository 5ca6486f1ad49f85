"""The stepping controller's decisions on the real robot model, with no simulator.

States are built from the standing configuration with a chosen base velocity, so that the
momentum (hence every desired-CoP indicator) is known; each test checks one rule of paper
Sec. III (or of this project's documented departures from it).
"""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace
from typing import cast

import numpy as np
import pytest

from reactive_stepping.config import apply_overrides
from reactive_stepping.control.behaviors.stepping import Phase, ReactiveStep, reach_miss_m
from reactive_stepping.control.behaviors.supervisor import needs_step
from reactive_stepping.control.config import ControllerConfig
from reactive_stepping.control.inputs import RespectedMomentum
from reactive_stepping.model.description import load_robot
from reactive_stepping.model.dynamics import DynamicsSnapshot, RobotModel
from reactive_stepping.model.sizes import RobotSizes

#: The paper robot's sizes (RobotModel(...).sizes, rounded), the units of the relative settings.
SIZES = RobotSizes(
    mass_kg=56.0,
    com_height_m=0.7984,
    leg_length_m=0.7238,
    stance_width_m=0.18,
    sole_length_m=0.22,
    sole_width_m=0.11,
)
OMEGA = SIZES.natural_frequency_radps


@pytest.fixture(scope="module")
def model() -> RobotModel:
    return RobotModel(load_robot("paper_humanoid"))


@pytest.fixture(scope="module")
def corners(model: RobotModel) -> dict[str, np.ndarray]:
    return {f.name: f.sole_corners_in_sole for f in model.description.feet}


def moving(model: RobotModel, velocity_in_world: tuple[float, float, float]) -> DynamicsSnapshot:
    """Standing pose, the whole robot translating at ``velocity_in_world`` (base frame = world)."""
    q = model.standing_configuration()
    v = np.zeros(model.nv)
    v[:3] = velocity_in_world
    return model.compute(q, v)


def test_at_rest_no_step_is_needed(model, corners):
    assert not needs_step(
        moving(model, (0, 0, 0)), ("left", "right"), corners, ControllerConfig(), OMEGA
    )


@pytest.mark.parametrize("velocity", [(0.6, 0.0, 0.0), (0.0, 0.6, 0.0), (-0.6, 0.0, 0.0)])
def test_a_fast_body_triggers_a_step(model, corners, velocity):
    # Trigger indicator (1.14 ω, 1.14 ω) = (4, 4) s⁻¹: p = r + 4 r_z v / g ≈ r + 0.33 v, out of
    # the 0.22 × 0.29 m polygon.
    assert needs_step(
        moving(model, velocity), ("left", "right"), corners, ControllerConfig(), OMEGA
    )


def test_swing_foot_is_the_farther_one_under_the_paper_rule(model, corners):
    config = apply_overrides(ControllerConfig(), {"stepping.swing_foot_rule": "farther"})
    swing, support = ReactiveStep.choose_swing_foot(
        moving(model, (0, 0.9, 0)), config, model.sizes, corners
    )
    assert (swing, support) == ("right", "left")  # pushed to the left: the right foot crosses


def test_no_crossover_rule_side_steps_with_the_nearer_foot(model, corners):
    swing, support = ReactiveStep.choose_swing_foot(
        moving(model, (0, 0.9, 0)), ControllerConfig(), model.sizes, corners
    )
    assert (swing, support) == ("left", "right")


def test_no_crossover_rule_keeps_the_paper_choice_for_a_forward_push(model, corners):
    dynamics = moving(model, (0.6, 0.05, 0))  # drifting slightly left: the left foot is nearer
    swing, support = ReactiveStep.choose_swing_foot(
        dynamics, ControllerConfig(), model.sizes, corners
    )
    assert (swing, support) == ("right", "left")


def preparatory_step(model, corners, config: ControllerConfig) -> ReactiveStep:
    return ReactiveStep(config, model.sizes, corners, "right", "left", 0.8)


def test_preparatory_phase_shifts_toward_the_support_foot(model, corners):
    config = ControllerConfig()
    step = preparatory_step(model, corners, config)
    dynamics = moving(model, (0.05, 0.0, 0.0))  # slow: the lift indicator stays inside
    upper = np.zeros(len(model.description.upper_body_joints))
    tick = step.tick(dynamics, {"left": True, "right": True}, upper)
    assert tick.phase is Phase.PREPARATORY
    assert set(tick.inputs.support_feet) == {"left", "right"}
    assert tick.inputs.respected is RespectedMomentum.ANGULAR
    # l̇_d points toward the support (left, +y) foot: r_Gd = r*_Gd + α s_lat.
    assert tick.inputs.linear_momentum_rate_n[1] > 0.0
    # k_d = 0: k̇_d = −Γ_kd k.
    gains = np.asarray(config.stepping.angular_damping_omega) * model.sizes.natural_frequency_radps
    np.testing.assert_allclose(
        tick.inputs.angular_momentum_rate_nm, -gains * dynamics.centroidal_momentum[3:]
    )


def test_lift_starts_when_the_lift_indicator_leaves_the_scaled_polygon(model, corners):
    step = preparatory_step(model, corners, ControllerConfig())
    dynamics = moving(model, (0.8, 0.0, 0.0))
    upper = np.zeros(len(model.description.upper_body_joints))
    tick = step.tick(dynamics, {"left": True, "right": True}, upper)
    assert tick.phase is Phase.LIFTING
    assert tick.inputs.support_feet == ("left",)
    assert tick.inputs.swing is not None and tick.inputs.swing.foot == "right"
    # The swing target lies on the ray from the CoM toward s_des, ahead of the body.
    com = dynamics.com_position_in_world_m
    s_proj, s_des = tick.swing_target_in_world_m, tick.target_step_in_world_m
    assert s_proj is not None and s_des is not None
    assert s_des[0] > com[0] + 0.2
    assert (
        0.0
        <= s_proj[2]
        <= ControllerConfig().stepping.max_swing_height_leg_lengths * model.sizes.leg_length_m
        + 1e-12
    )


def test_swing_target_lengths_follow_the_paper_factors(model, corners):
    config = ControllerConfig()
    unclamped = dataclasses.replace(
        config,
        stepping=dataclasses.replace(
            config.stepping, max_swing_height_leg_lengths=10.0, landing_reaches_ground=False
        ),
    )
    step = ReactiveStep(unclamped, model.sizes, corners, "right", "left", 0.8)
    com = np.array([0.05, 0.0, 0.8])
    support = np.array([0.0, 0.09, 0.0])
    target = np.array([0.6, -0.05, 0.0])
    reach = np.linalg.norm(com - support)
    lift = step.swing_target(com, target, support, Phase.LIFTING)
    land = step.swing_target(com, target, support, Phase.LANDING)
    assert np.linalg.norm(lift - com) == pytest.approx(0.8 * reach)
    assert np.linalg.norm(land - com) == pytest.approx(1.0 * reach)
    direction = (target - com) / np.linalg.norm(target - com)
    np.testing.assert_allclose((lift - com) / np.linalg.norm(lift - com), direction, atol=1e-12)


def test_landing_follows_the_ray_down_to_just_below_the_target(model, corners):
    """In landing the swing target lies on the ray through s_des, the landing press below
    the ground: a target on the ground surface would leave the sole resting there unloaded
    (a touchdown needs force), sliding after a receding s_des."""
    config = ControllerConfig()
    step = ReactiveStep(config, model.sizes, corners, "right", "left", 0.8)
    com = np.array([0.05, 0.0, 0.8])
    target = np.array([0.6, -0.05, 0.0])
    land = step.swing_target(com, target, np.array([0.0, 0.09, 0.0]), Phase.LANDING)
    press = config.stepping.landing_press_leg_lengths * model.sizes.leg_length_m
    assert land[2] == pytest.approx(-press, abs=1e-12)
    direction = (target - com) / np.linalg.norm(target - com)
    np.testing.assert_allclose((land - com) / np.linalg.norm(land - com), direction, atol=1e-12)
    # just past s_des: by the press over the CoM height, of the horizontal distance
    overshoot = np.linalg.norm(land[:2] - target[:2])
    assert overshoot == pytest.approx(press / com[2] * np.linalg.norm(target[:2] - com[:2]))


def test_support_polygon_clamp_of_the_postural_rate():
    from reactive_stepping.control.behaviors.postural import clamp_horizontal_rate
    from reactive_stepping.control.geometry.support_polygon import SupportPolygon

    polygon = SupportPolygon.from_points(
        np.array([[0.1, 0.1], [-0.1, 0.1], [-0.1, -0.1], [0.1, -0.1]])
    )
    com = np.array([0.0, 0.0, 0.8])
    mass = 50.0
    small = np.array([-100.0, 0.0, 0.0])  # CoP 0.8 × 100 / 490.5 = 0.16 m ahead: outside
    clamped = clamp_horizontal_rate(small, com, mass, polygon)
    # The CoP of the clamped rate is on the polygon's front edge (x = 0.1).
    fz = mass * 9.81
    assert com[0] - com[2] * clamped[0] / fz == pytest.approx(0.1)
    gentle = np.array([-20.0, 10.0, 0.0])  # CoP inside: unchanged
    np.testing.assert_allclose(clamp_horizontal_rate(gentle, com, mass, polygon), gentle[:2])


def test_swing_foot_is_chosen_again_while_both_feet_are_down(model, corners):
    dynamics = moving(model, (0.0, 0.3, 0.0))  # slow: still preparatory; target just left
    upper = np.zeros(len(model.description.upper_body_joints))
    contacts = {"left": True, "right": True}
    kept = ReactiveStep(ControllerConfig(), model.sizes, corners, "left", "right", 0.8)
    assert kept.tick(dynamics, contacts, upper).phase is Phase.PREPARATORY
    assert kept.swing_foot == "left"  # the trigger's choice stands
    config = apply_overrides(ControllerConfig(), {"stepping.rechoose_swing_in_preparatory": True})
    again = ReactiveStep(config, model.sizes, corners, "left", "right", 0.8)
    tick = again.tick(dynamics, contacts, upper)
    assert tick.phase is Phase.PREPARATORY
    assert (again.swing_foot, again.support_foot) == ("right", "left")
    assert tick.inputs.linear_momentum_rate_n[1] > 0.0  # the CoM now shifts onto the left foot


def test_target_is_kept_on_the_swing_side_of_the_support_foot(model, corners):
    overrides = {
        "stepping.min_step_width_stance_widths": 0.12 / 0.18,
        "stepping.collision_avoidance": False,
    }
    config = apply_overrides(ControllerConfig(), overrides)
    step = ReactiveStep(config, model.sizes, corners, "right", "left", 0.8)
    step.phase = Phase.LIFTING
    dynamics = moving(model, (0.4, 0.8, 0.0))  # the target lies ahead, left of the left foot
    upper = np.zeros(len(model.description.upper_body_joints))
    tick = step.tick(dynamics, {"left": True, "right": False}, upper)
    assert tick.raw_target_step_in_world_m is not None and tick.target_step_in_world_m is not None
    left_y = dynamics.feet["left"].position_in_world_m[1]
    assert tick.raw_target_step_in_world_m[1] > left_y
    assert tick.target_step_in_world_m[1] == pytest.approx(left_y - 0.12, abs=1e-9)


def test_record_lazy_fields_equal_the_eager_values_and_the_record_is_frozen(model):
    """The record's lazily computed fields are the tick's values; the record cannot be changed,
    and pickles and copies as a plain record."""
    import copy
    import pickle

    from reactive_stepping.control.controller import BalanceController
    from reactive_stepping.control.geometry.desired_cop import desired_cop
    from reactive_stepping.model.state import FootSensing, RobotState, to_pinocchio

    q = model.standing_configuration()
    weight = 56.0 * 9.81 / 2
    state = RobotState(
        time_s=0.0,
        base_position_in_world_m=q[:3].copy(),
        base_orientation_xyzw=q[3:7].copy(),
        base_linear_velocity_in_world_mps=np.array([0.3, 0.1, 0.0]),
        base_angular_velocity_in_base_radps=np.zeros(3),
        joint_positions_rad=q[7:].copy(),
        joint_velocities_radps=np.zeros(model.nv - 6),
        feet={
            f: FootSensing(np.array([0.0, 0.0, weight]), np.zeros(3))
            for f in model.description.foot_names
        },
    )
    controller = BalanceController(model)
    controller.reset()
    out = controller.step(state)
    record = out.record
    clone = pickle.loads(pickle.dumps(record))
    copied = copy.deepcopy(record)
    snapshot = model.compute(*to_pinocchio(state))
    indicators = controller.config.indicators
    for name, gains in (
        ("trigger_cop_m", indicators.trigger),
        ("lift_cop_m", indicators.lift),
        ("target_cop_m", indicators.target),
    ):
        expected = desired_cop(
            snapshot.com_position_in_world_m,
            snapshot.centroidal_momentum,
            snapshot.mass_kg,
            gains,
            model.sizes.natural_frequency_radps,
        )
        for r in (record, clone, copied):
            np.testing.assert_array_equal(getattr(r, name), expected)
    assert record.trigger_cop_m is record.trigger_cop_m  # computed once
    assert record.desired_momentum_rate.shape == (6,)
    for name, kin in snapshot.feet.items():
        np.testing.assert_array_equal(record.foot_positions_m[name], kin.position_in_world_m)
        np.testing.assert_array_equal(record.foot_rotations[name], kin.rotation_in_world)
    assert set(record.foot_cops_m) == set(out.momentum.contact.reactions)
    assert "_lazy" not in vars(clone)
    with pytest.raises(dataclasses.FrozenInstanceError):
        record.trigger_cop_m = np.zeros(3)  # type: ignore[misc]
    with pytest.raises(AttributeError):
        _ = record.no_such_field
    assert {f.name for f in dataclasses.fields(record)} <= set(vars(record))


def _stance(
    left_xy: tuple[float, float],
    right_xy: tuple[float, float],
    com_xy: tuple[float, float],
    velocity_xy: tuple[float, float],
    angular_momentum_xy: tuple[float, float] = (0.0, 0.0),
    pelvis_yaw_deg: float = 0.0,
    mass_kg: float = 56.0,
) -> DynamicsSnapshot:
    """The fields of a DynamicsSnapshot that ReactiveStep.swing_choice reads: level feet at the
    given ground points, the pelvis turned ``pelvis_yaw_deg`` from +x, the CoM 0.75 m high
    moving horizontally, the centroidal angular momentum (k_x, k_y, 0)."""
    feet = {
        name: SimpleNamespace(position_in_world_m=np.array([*xy, 0.0]), rotation_in_world=np.eye(3))
        for name, xy in (("left", left_xy), ("right", right_xy))
    }
    momentum = np.zeros(6)
    momentum[:2] = mass_kg * np.asarray(velocity_xy)
    momentum[3:5] = angular_momentum_xy
    c, s = np.cos(np.radians(pelvis_yaw_deg)), np.sin(np.radians(pelvis_yaw_deg))
    stand_in = SimpleNamespace(
        feet=feet,
        com_position_in_world_m=np.array([*com_xy, 0.75]),
        centroidal_momentum=momentum,
        mass_kg=mass_kg,
        base_rotation_in_world=np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]),
    )
    return cast(DynamicsSnapshot, stand_in)


@pytest.mark.parametrize("pelvis_yaw_deg", [0.0, 6.3])
def test_the_loaded_front_foot_is_not_lifted_to_shuffle(corners, pelvis_yaw_deg):
    """Front-to-back stance after a long forward step, the body still running forward and a
    little to the right, pitching forward (170 N forward, 60 ms after the first touchdown; the
    pelvis had turned 6.3°, k_y puts the target at about (0.99, −0.10)). The front foot's own
    step, kept within reach of the rear foot, would move it 6 cm and land no nearer the target
    than its sole reaches now; lifting it would drop the body. Either the rear foot steps
    through (pelvis straight: the target is within the margin of the front foot's line) or,
    where that step would cross over (pelvis turned), no step is useful and the robot brakes."""
    dynamics = _stance(
        (-0.01, 0.096), (0.58, -0.078), (0.28, -0.027), (1.14, -0.18), (0.4, 7.9), pelvis_yaw_deg
    )
    choice = ReactiveStep.swing_choice(dynamics, ControllerConfig(), SIZES, corners, None, 0.18)
    assert choice.swing == "left" and choice.useful == (pelvis_yaw_deg == 0.0)
    assert not choice.closing


def test_a_side_step_that_moves_the_foot_toward_the_target_is_useful(corners):
    dynamics = _stance((0.0, 0.09), (0.0, -0.09), (0.0, 0.0), (0.0, 0.9))
    choice = ReactiveStep.swing_choice(dynamics, ControllerConfig(), SIZES, corners, None, 0.18)
    assert choice == ("left", "right", True, False)


def test_reach_miss_is_the_pendulum_capture_point_beyond_the_step_length(corners):
    """ξ = r + ṙ/ω moves away from the sole point c nearest it as c + (ξ − c) e^κ."""
    config = ControllerConfig()
    at_rest = _stance((0.0, 0.09), (0.0, -0.09), (0.0, 0.3), (0.0, 0.0))
    # At rest, 0.3 m left of the right sole's centre, 0.245 m beyond its inner edge.
    edge = -0.09 + float(np.max(corners["right"][:, 1]))  # the right sole's inner edge
    grown = edge + (0.3 - edge) * np.exp(config.stepping.step_time_constants)
    expected = abs(grown + 0.09) - config.stepping.max_step_length_leg_lengths * SIZES.leg_length_m
    assert reach_miss_m(at_rest, "right", corners, config, SIZES) == pytest.approx(expected)
    # A capture point on the sole stays where it is: the CoP can hold it.
    on_left = _stance((0.0, 0.09), (0.0, -0.09), (0.05, 0.12), (0.0, 0.0))
    assert reach_miss_m(on_left, "left", corners, config, SIZES) == pytest.approx(
        np.hypot(0.05, 0.03) - config.stepping.max_step_length_leg_lengths * SIZES.leg_length_m
    )


def test_the_trailing_foot_closes_in_when_a_side_step_would_leave_it_alone(corners):
    """A sustained push to the right, after the first side step (88 N × 0.89 s at 272°, at the
    second trigger): the right foot stands 0.44 m right of the left one, the body moves right
    at 0.63 m/s over the right foot. The right foot's side step would leave the body on the
    left foot, whose reach the capture point leaves before the step is over; on the right foot
    it stays in reach. The left foot closes in instead (no cross-over), and a foot already at
    the stance width does not."""
    config = ControllerConfig()
    wide = _stance((-0.010, 0.094), (0.089, -0.343), (-0.003, -0.210), (0.0, -0.63))
    choice = ReactiveStep.swing_choice(wide, config, SIZES, corners, None, 0.18)
    assert choice == ("left", "right", True, True)
    assert reach_miss_m(wide, "left", corners, config, SIZES) > 0.0
    # Without the stance width (or with the option off), the paper-side side step.
    assert ReactiveStep.swing_choice(wide, config, SIZES, corners).closing is False
    off = apply_overrides(config, {"stepping.closing_steps": False})
    assert ReactiveStep.swing_choice(wide, off, SIZES, corners, None, 0.18).closing is False
    # After the closing step: the feet 0.19 m apart, the right foot side-steps.
    closed = _stance((-0.005, -0.152), (0.089, -0.344), (-0.002, -0.300), (0.01, -0.75))
    assert ReactiveStep.swing_choice(closed, config, SIZES, corners, None, 0.18) == (
        "right",
        "left",
        True,
        False,
    )


def test_the_trailing_foot_closes_in_before_a_stance_wider_than_the_legs_stand_in(corners):
    """After a first side step the left foot stands 0.38 m from the right one and the body
    moves left at 0.65 m/s (a robot with longer legs: l_max = 0.746 m, as Talos's, so the
    pendulum stays within the right foot's reach). The left foot's second side step would
    land about 0.6 m from the right foot, wider than the legs stand in with the CoM over one
    sole (RobotSizes.widest_stance_m, here 0.39 m): the right foot closes in instead. Without
    that size (inf), or with the option off, the left foot steps out again."""
    config = ControllerConfig()
    long_legs = dataclasses.replace(SIZES, leg_length_m=0.9)
    narrow = dataclasses.replace(long_legs, widest_stance_m=0.39)
    dynamics = _stance((0.0, 0.28), (0.0, -0.10), (0.0, 0.15), (0.0, 0.65))
    assert reach_miss_m(dynamics, "right", corners, config, long_legs) < 0.0
    side_step = ("left", "right", True, False)
    assert ReactiveStep.swing_choice(dynamics, config, long_legs, corners, None, 0.18) == side_step
    closing = ("right", "left", True, True)
    assert ReactiveStep.swing_choice(dynamics, config, narrow, corners, None, 0.18) == closing
    off = apply_overrides(config, {"stepping.closing_before_widest_stance": False})
    assert ReactiveStep.swing_choice(dynamics, off, narrow, corners, None, 0.18) == side_step
    # From the standing stance the first side step is taken whatever its width.
    standing = _stance((0.0, 0.09), (0.0, -0.09), (0.0, 0.0), (0.0, 0.9))
    tight = dataclasses.replace(SIZES, widest_stance_m=0.19)
    assert ReactiveStep.swing_choice(standing, config, tight, corners, None, 0.18) == (
        "left",
        "right",
        True,
        False,
    )


def test_a_closing_step_lands_at_the_stance_width_on_its_own_side(model, corners):
    """A closing step's target is kept at the standing stance width on the swing foot's side
    of the support foot, and the collision triangle (made for targets beyond the support foot)
    does not move it."""
    config = ControllerConfig()
    step = ReactiveStep(config, model.sizes, corners, "right", "left", 0.8, None, 0.18)
    step.phase = Phase.LIFTING
    dynamics = moving(model, (0.0, 0.8, 0.0))  # the target lies left of the left foot
    upper = np.zeros(len(model.description.upper_body_joints))
    tick = step.tick(dynamics, {"left": True, "right": False}, upper)
    assert tick.target_step_in_world_m is not None and tick.raw_target_step_in_world_m is not None
    left_y = dynamics.feet["left"].position_in_world_m[1]
    assert tick.raw_target_step_in_world_m[1] > left_y
    assert tick.target_step_in_world_m[1] == pytest.approx(left_y - 0.18, abs=1e-9)
    assert tick.target_step_in_world_m[0] == pytest.approx(
        tick.raw_target_step_in_world_m[0], abs=1e-9
    )


def _lunge(hip_height_m: float, offset_m: float) -> DynamicsSnapshot:
    """Two soles on the ground ``offset_m`` ahead of and behind their hips (both hips at
    ``hip_height_m``), the CoM 0.05 m above the hips."""
    feet = {
        "left": SimpleNamespace(
            position_in_world_m=np.array([-offset_m, 0.1, 0.0]),
            hip_position_in_world_m=np.array([0.0, 0.1, hip_height_m]),
        ),
        "right": SimpleNamespace(
            position_in_world_m=np.array([offset_m, -0.1, 0.0]),
            hip_position_in_world_m=np.array([0.0, -0.1, hip_height_m]),
        ),
    }
    return cast(
        DynamicsSnapshot,
        SimpleNamespace(
            feet=feet, com_position_in_world_m=np.array([0.0, 0.0, hip_height_m + 0.05])
        ),
    )


def test_the_com_is_lowered_until_the_legs_reach_with_the_pelvis_upright():
    """Legs of reach 0.7 m, soles 0.3 m ahead of and behind the hips: the hips can stand at
    most √(0.7² − 0.3²) = 0.632 m high, so the CoM is held 0.05 m above that, not at its
    standing height; within reach nothing changes, and the drop is capped."""
    from reactive_stepping.control.behaviors.postural import reachable_com_height_m

    reach = {"left": 0.7, "right": 0.7}
    feet = ("left", "right")
    lunge = _lunge(0.66, 0.3)
    expected = np.sqrt(0.7**2 - 0.3**2) + 0.05
    assert reachable_com_height_m(lunge, feet, reach, 0.71, 1.0) == pytest.approx(expected)
    assert reachable_com_height_m(lunge, feet, reach, 0.71, 0.01) == pytest.approx(0.70)
    # The same height whatever the hips' height now: the CoM is kept where it is on them.
    lower = _lunge(0.62, 0.3)
    assert reachable_com_height_m(lower, feet, reach, 0.71, 1.0) == pytest.approx(expected)
    standing = _lunge(0.66, 0.05)
    assert reachable_com_height_m(standing, feet, reach, 0.71, 1.0) == 0.71


def test_a_step_from_single_support_starts_in_its_lifting_phase(model, corners):
    """With one foot already in the air the step skips the weight shift, and the swing foot
    counts as having left the ground."""
    step = ReactiveStep(
        ControllerConfig(), model.sizes, corners, "right", "left", 0.8, airborne=True
    )
    assert step.phase is Phase.LIFTING
    dynamics = moving(model, (0.8, 0.0, 0.0))
    upper = np.zeros(len(model.description.upper_body_joints))
    tick = step.tick(dynamics, {"left": True, "right": False}, upper)
    assert tick.phase in (Phase.LIFTING, Phase.LANDING)
    assert tick.inputs.support_feet == ("left",)
    assert tick.inputs.swing is not None and tick.inputs.swing.foot == "right"
