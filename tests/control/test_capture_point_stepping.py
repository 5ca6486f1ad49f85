"""The capture-point stepping baseline's plan and decisions, with no simulator.

States are the standing configuration with a chosen base velocity (so the capture point is
known); the plan's pieces (LIP reference, swing spline, landing constraints) are checked
against their formulas.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from reactive_stepping.control.behaviors.capture_point import (
    CapturePointConfig,
    CapturePointController,
    CapturePointStep,
    LipReference,
    SwingSpline,
    capture_point_config,
    choose_swing_foot,
    constrain_landing,
    predicted_capture_point,
    split_overrides,
)
from reactive_stepping.control.behaviors.stepping import Phase
from reactive_stepping.control.controller import CONTROLLER_KINDS, ControlOutput
from reactive_stepping.control.inputs import RespectedMomentum
from reactive_stepping.errors import InvalidInputError, UnknownNameError
from reactive_stepping.model.description import load_robot
from reactive_stepping.model.dynamics import RobotModel
from reactive_stepping.model.state import FootSensing, RobotState

OMEGA = math.sqrt(9.81 / 0.8)


@pytest.fixture(scope="module")
def model() -> RobotModel:
    return RobotModel(load_robot("paper_humanoid"))


def state_moving(model: RobotModel, velocity: tuple[float, float], time_s: float) -> RobotState:
    """Standing pose translating horizontally at ``velocity``, each foot carrying half of m g."""
    q = model.standing_configuration()
    weight = 56.0 * 9.81 / 2
    feet = {
        f: FootSensing(np.array([0.0, 0.0, weight]), np.zeros(3))
        for f in model.description.foot_names
    }
    return RobotState(
        time_s=time_s,
        base_position_in_world_m=q[:3].copy(),
        base_orientation_xyzw=q[3:7].copy(),
        base_linear_velocity_in_world_mps=np.array([velocity[0], velocity[1], 0.0]),
        base_angular_velocity_in_base_radps=np.zeros(3),
        joint_positions_rad=q[7:].copy(),
        joint_velocities_radps=np.zeros(model.nv - 6),
        feet=feet,
    )


def test_lip_reference_follows_the_pendulum():
    ref = LipReference(
        1.0, np.array([0.02, 0.0]), np.array([0.5, 0.1]), np.array([0.0, -0.09]), OMEGA
    )
    r0, v0, _ = ref.at(1.0)
    np.testing.assert_allclose(r0, [0.02, 0.0])
    np.testing.assert_allclose(v0, [0.5, 0.1])
    h = 1e-6
    for t in (1.1, 1.3):
        r, v, a = ref.at(t)
        np.testing.assert_allclose(a, OMEGA**2 * (r - ref.pivot_xy_m), atol=1e-12)
        np.testing.assert_allclose((ref.at(t + h)[0] - ref.at(t - h)[0]) / (2 * h), v, atol=1e-6)
        np.testing.assert_allclose((ref.at(t + h)[1] - ref.at(t - h)[1]) / (2 * h), a, atol=1e-5)
    # Its capture point is the predicted one: ξ(T) = p + (ξ₀ − p) e^{ωT}.
    r, v, _ = ref.at(1.3)
    xi0 = ref.com_xy_m + ref.com_velocity_xy_mps / OMEGA
    np.testing.assert_allclose(
        r + v / OMEGA, predicted_capture_point(xi0, ref.pivot_xy_m, OMEGA, 0.3), atol=1e-12
    )


def test_swing_spline_ends_at_rest_and_peaks_at_the_apex():
    start, end = np.array([0.0, -0.09, 0.0]), np.array([0.4, -0.15, -0.01])
    spline = SwingSpline(2.0, 0.3, start, end, 0.08)
    p0, v0 = spline.at(2.0)
    p1, v1 = spline.at(2.3)
    np.testing.assert_allclose(p0, start, atol=1e-12)
    np.testing.assert_allclose(p1, end, atol=1e-12)
    np.testing.assert_allclose(v0, 0.0, atol=1e-12)
    np.testing.assert_allclose(v1, 0.0, atol=1e-12)
    mid, _ = spline.at(2.15)
    assert mid[2] == pytest.approx(0.08 + 0.5 * (end[2] - start[2]))
    np.testing.assert_allclose(mid[:2], 0.5 * (start[:2] + end[:2]))
    h = 1e-6
    for t in (2.05, 2.2):
        _, v = spline.at(t)
        np.testing.assert_allclose(
            (spline.at(t + h)[0] - spline.at(t - h)[0]) / (2 * h), v, atol=1e-6
        )
    assert spline.at(2.5)[0] == pytest.approx(end)  # held after the planned touchdown


def test_landing_is_reachable_and_never_crosses_over():
    support = np.array([0.0, -0.09])
    level = np.eye(3)
    # Far ahead: shortened to l_max, at the minimum width to the left (the swing foot's side).
    far = constrain_landing(np.array([1.5, -0.09]), support, level, +1.0, 0.15, 0.6)
    assert np.linalg.norm(far - support) == pytest.approx(0.6)
    assert far[1] - support[1] == pytest.approx(0.15)
    # Across the support foot: moved back to the swing side.
    across = constrain_landing(np.array([0.1, -0.4]), support, level, +1.0, 0.15, 0.6)
    np.testing.assert_allclose(across, [0.1, -0.09 + 0.15])
    # Reachable and beside: unchanged.
    fine = constrain_landing(np.array([0.2, 0.2]), support, level, +1.0, 0.15, 0.6)
    np.testing.assert_allclose(fine, [0.2, 0.2])
    # A yawed support foot: the width is measured in its frame.
    yaw = math.radians(90.0)
    rot = np.array(
        [[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]]
    )
    turned = constrain_landing(np.array([0.0, 0.3]), np.zeros(2), rot, +1.0, 0.15, 0.6)
    np.testing.assert_allclose(turned, [-0.15, 0.3], atol=1e-12)


def test_overrides_and_validation():
    base, cp = split_overrides(
        {"stepping.alpha_stance_widths": 0.3, "capture_point.swing_duration_time_constants": 1.2}
    )
    assert base == {"stepping.alpha_stance_widths": 0.3}
    assert cp == {"swing_duration_time_constants": 1.2}
    assert capture_point_config(cp).swing_duration_time_constants == 1.2
    with pytest.raises(
        UnknownNameError, match=r"'capture_point\.nope'.*capture_point\.apex_height_leg_lengths"
    ):
        capture_point_config({"nope": 1})  # named as the user wrote it, with its prefix
    with pytest.raises(
        InvalidInputError, match=r"capture_point\.apex_height_leg_lengths must be a number"
    ):
        capture_point_config({"apex_height_leg_lengths": "high"})
    with pytest.raises(InvalidInputError, match="respected"):
        capture_point_config({"respected": "both"})
    with pytest.raises(InvalidInputError, match="swing_duration_time_constants"):
        capture_point_config({"swing_duration_time_constants": 0.0})
    assert "capture-point" in CONTROLLER_KINDS


def test_standing_still_needs_no_step(model):
    controller = CapturePointController(model)
    controller.reset()
    out = controller.step(state_moving(model, (0.0, 0.0), 0.0))
    assert isinstance(out, ControlOutput)
    assert out.record.phase is Phase.POSTURAL
    assert np.all(np.isfinite(out.torques_nm))
    assert controller.step_in_progress is None


def test_a_fast_forward_body_plans_a_step_ahead_and_lifts_after_the_weight_shift(model):
    cfg = CapturePointConfig()
    controller = CapturePointController(model, cp_config=cfg)
    controller.reset()
    out = controller.step(state_moving(model, (0.6, 0.0), 0.0))
    record = out.record
    assert record.phase is Phase.PREPARATORY
    assert set(record.support_feet) == {"left", "right"}
    step = controller.step_in_progress
    assert isinstance(step, CapturePointStep) and step.landing_m is not None
    # Landing near the ICP predicted at touchdown, ahead of the body, beside the support foot.
    support = record.foot_positions_m[step.support_foot]
    assert step.landing_m[0] > support[0] + 0.2
    sizes = model.sizes
    width = cfg.min_step_width_stance_widths * sizes.stance_width_m
    assert abs(step.landing_m[1] - support[1]) >= width - 1e-9
    reach = cfg.max_step_length_leg_lengths * sizes.leg_length_m
    assert np.linalg.norm(step.landing_m[:2] - support[:2]) <= reach + 1e-9
    # After the weight shift: single support, the swing foot on its spline.
    out = controller.step(state_moving(model, (0.6, 0.0), step.preparatory_s + 0.01))
    record = out.record
    assert record.phase is Phase.LIFTING
    assert record.support_feet == (step.support_foot,)
    assert record.swing_foot == step.swing_foot
    assert record.swing_target_m is not None and record.target_step_m is not None
    assert np.all(np.isfinite(out.torques_nm))


def test_momentum_inputs_track_the_lip_reference(model):
    controller = CapturePointController(model)
    controller.reset()
    controller.step(state_moving(model, (0.6, 0.0), 0.0))
    step = controller.step_in_progress
    assert isinstance(step, CapturePointStep) and step.reference is not None
    dynamics = model.compute(*_pin(state_moving(model, (0.6, 0.0), 0.0)))
    upper = np.zeros(len(model.description.upper_body_joints))
    inputs = step._momentum_inputs(dynamics, 0.0, upper, ("left", "right"), None)
    # At the plan's start, r = r_ref and ṙ = ṙ_ref: l̇_d = m r̈_ref horizontally.
    _, _, a_ref = step.reference.at(0.0)
    np.testing.assert_allclose(
        inputs.linear_momentum_rate_n[:2], dynamics.mass_kg * a_ref, atol=1e-9
    )
    assert inputs.respected is RespectedMomentum.ANGULAR


def _pin(state: RobotState):
    from reactive_stepping.model.state import to_pinocchio

    return to_pinocchio(state)


@pytest.mark.parametrize(("velocity", "swing"), [((0.0, 0.9), "left"), ((0.0, -0.9), "right")])
def test_a_side_push_steps_with_the_foot_on_its_side(model, velocity, swing):
    dynamics = model.compute(*_pin(state_moving(model, velocity, 0.0)))
    chosen, support = choose_swing_foot(
        dynamics, ("left", "right"), CapturePointConfig(), model.sizes, 0.35
    )
    assert (chosen, support) == (swing, "right" if swing == "left" else "left")
