"""The stepping controller's decisions on the real robot model, with no simulator.

States are built from the standing configuration with a chosen base velocity, so that the
momentum (hence every desired-CoP indicator) is known; each test checks one rule of paper
Sec. III (or of this project's documented departures from it).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from reactive_stepping.config import apply_overrides
from reactive_stepping.control import kernels
from reactive_stepping.control.config import ControllerConfig
from reactive_stepping.control.inputs import RespectedMomentum
from reactive_stepping.control.stepping import Phase, ReactiveStep
from reactive_stepping.control.supervisor import needs_step
from reactive_stepping.model.description import load_robot
from reactive_stepping.model.dynamics import DynamicsSnapshot, RobotModel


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
    assert not needs_step(moving(model, (0, 0, 0)), ("left", "right"), corners, ControllerConfig())


@pytest.mark.parametrize("velocity", [(0.6, 0.0, 0.0), (0.0, 0.6, 0.0), (-0.6, 0.0, 0.0)])
def test_a_fast_body_triggers_a_step(model, corners, velocity):
    # Trigger indicator (4, 4): p = r + 4 r_z v / g ≈ r + 0.33 v, out of the 0.22 × 0.29 m polygon.
    assert needs_step(moving(model, velocity), ("left", "right"), corners, ControllerConfig())


def test_swing_foot_is_the_farther_one_under_the_paper_rule(model, corners):
    config = apply_overrides(ControllerConfig(), {"stepping.swing_foot_rule": "farther"})
    swing, support = ReactiveStep.choose_swing_foot(moving(model, (0, 0.9, 0)), config, corners)
    assert (swing, support) == ("right", "left")  # pushed to the left: the right foot crosses


def test_no_crossover_rule_side_steps_with_the_nearer_foot(model, corners):
    swing, support = ReactiveStep.choose_swing_foot(
        moving(model, (0, 0.9, 0)), ControllerConfig(), corners
    )
    assert (swing, support) == ("left", "right")


def test_no_crossover_rule_keeps_the_paper_choice_for_a_forward_push(model, corners):
    dynamics = moving(model, (0.6, 0.05, 0))  # drifting slightly left: the left foot is nearer
    swing, support = ReactiveStep.choose_swing_foot(dynamics, ControllerConfig(), corners)
    assert (swing, support) == ("right", "left")


def preparatory_step(model, corners, config: ControllerConfig) -> ReactiveStep:
    return ReactiveStep(config, corners, "right", "left", 0.8)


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
    gains = np.asarray(config.stepping.angular_damping)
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
    assert 0.0 <= s_proj[2] <= ControllerConfig().stepping.max_swing_height_m + 1e-12


def test_swing_target_lengths_follow_the_paper_factors(model, corners):
    config = ControllerConfig()
    unclamped = dataclasses.replace(
        config,
        stepping=dataclasses.replace(
            config.stepping, max_swing_height_m=10.0, landing_reaches_ground=False
        ),
    )
    step = ReactiveStep(unclamped, corners, "right", "left", 0.8)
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


def test_landing_follows_the_ray_down_to_the_target(model, corners):
    step = ReactiveStep(ControllerConfig(), corners, "right", "left", 0.8)
    com = np.array([0.05, 0.0, 0.8])
    target = np.array([0.6, -0.05, 0.0])
    land = step.swing_target(com, target, np.array([0.0, 0.09, 0.0]), Phase.LANDING)
    np.testing.assert_allclose(land, target, atol=1e-12)


def test_support_polygon_clamp_of_the_postural_rate():
    from reactive_stepping.control.postural import clamp_horizontal_rate
    from reactive_stepping.control.support_polygon import SupportPolygon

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
    kept = ReactiveStep(ControllerConfig(), corners, "left", "right", 0.8)
    assert kept.tick(dynamics, contacts, upper).phase is Phase.PREPARATORY
    assert kept.swing_foot == "left"  # the trigger's choice stands
    config = apply_overrides(ControllerConfig(), {"stepping.rechoose_swing_in_preparatory": True})
    again = ReactiveStep(config, corners, "left", "right", 0.8)
    tick = again.tick(dynamics, contacts, upper)
    assert tick.phase is Phase.PREPARATORY
    assert (again.swing_foot, again.support_foot) == ("right", "left")
    assert tick.inputs.linear_momentum_rate_n[1] > 0.0  # the CoM now shifts onto the left foot


def test_target_is_kept_on_the_swing_side_of_the_support_foot(model, corners):
    overrides = {"stepping.min_step_width_m": 0.12, "stepping.collision_avoidance": False}
    config = apply_overrides(ControllerConfig(), overrides)
    step = ReactiveStep(config, corners, "right", "left", 0.8)
    step.phase = Phase.LIFTING
    dynamics = moving(model, (0.4, 0.8, 0.0))  # the target lies ahead, left of the left foot
    upper = np.zeros(len(model.description.upper_body_joints))
    tick = step.tick(dynamics, {"left": True, "right": False}, upper)
    assert tick.raw_target_step_in_world_m is not None and tick.target_step_in_world_m is not None
    left_y = dynamics.feet["left"].position_in_world_m[1]
    assert tick.raw_target_step_in_world_m[1] > left_y
    assert tick.target_step_in_world_m[1] == pytest.approx(left_y - 0.12, abs=1e-9)


@pytest.mark.parametrize("speed", [0.0, 0.05, 0.1, 0.15, 0.2, 0.3, 0.6])
def test_the_inset_polygon_shortcut_gives_the_same_trigger_decision(model, corners, speed):
    """needs_step with the controller's inset polygon as ``inner`` answers as without it."""
    from reactive_stepping.control.contact_wrench import inset_sole_corners
    from reactive_stepping.control.stepping import sole_corners_in_world
    from reactive_stepping.control.support_polygon import SupportPolygon

    config = ControllerConfig()
    inset = {
        f.name: inset_sole_corners(f, config.momentum.cop_margin_m) for f in model.description.feet
    }
    feet = ("left", "right")
    for angle in np.linspace(0.0, 2.0 * np.pi, 16, endpoint=False):
        dynamics = moving(model, (speed * np.cos(angle), speed * np.sin(angle), 0.0))
        inner = SupportPolygon.from_points(sole_corners_in_world(dynamics, inset, feet))
        assert needs_step(dynamics, feet, corners, config, inner) == needs_step(
            dynamics, feet, corners, config
        )


def _fake_dynamics(rng: np.random.Generator, model: RobotModel) -> DynamicsSnapshot:
    """A standing snapshot with the CoM, the momentum and the feet poses perturbed."""
    import types

    base = model.compute(model.standing_configuration(), np.zeros(model.nv))
    feet = {}
    for name, kin in base.feet.items():
        angle = rng.normal(scale=0.3)
        tilt = rng.normal(scale=0.05, size=2)
        c, s = np.cos(angle), np.sin(angle)
        yaw = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        roll = np.array(
            [
                [1.0, 0.0, 0.0],
                [0.0, np.cos(tilt[0]), -np.sin(tilt[0])],
                [0.0, np.sin(tilt[0]), np.cos(tilt[0])],
            ]
        )
        position = kin.position_in_world_m + rng.normal(scale=[0.1, 0.1, 0.03])
        feet[name] = types.SimpleNamespace(
            position_in_world_m=position, rotation_in_world=yaw @ roll @ kin.rotation_in_world
        )
    return types.SimpleNamespace(  # type: ignore[return-value]
        feet=feet,
        com_position_in_world_m=base.com_position_in_world_m + rng.normal(scale=0.05, size=3),
        centroidal_momentum=rng.normal(scale=[40.0, 40.0, 5.0, 3.0, 3.0, 1.0]),
        mass_kg=base.mass_kg,
        base_rotation_in_world=base.base_rotation_in_world,
    )


@pytest.mark.parametrize(
    "overrides",
    [{}, {"stepping.landing_descent_slope": 0.5}, {"stepping.collision_apex_at_liftoff": False}],
)
def test_compiled_swing_geometry_matches_the_numpy_form(model, corners, overrides):
    """_swing_geometry_compiled (one kernel) and _swing_geometry (NumPy) agree, to rounding
    (bit for bit on FMA hardware with OpenBLAS), on s_des, s_proj, the avoidance flag and side,
    and the phase switch, over random states in lifting and landing."""
    from reactive_stepping.control import stepping as module

    if not module._USE_KERNELS:
        pytest.skip("REACTIVE_STEPPING_JIT=0: only the NumPy form exists")
    config = apply_overrides(ControllerConfig(), overrides) if overrides else ControllerConfig()
    rng = np.random.default_rng(11)
    names = sorted(corners)
    switched = avoided = 0
    for trial in range(400):
        dynamics = _fake_dynamics(rng, model)
        swing, support = names[trial % 2], names[1 - trial % 2]
        phase = Phase.LIFTING if trial % 3 else Phase.LANDING
        side = int(rng.integers(-1, 2))
        offset = rng.normal(scale=0.05, size=2)
        steps = []
        for _ in range(2):
            step = ReactiveStep(config, corners, swing, support, 0.8)
            step.phase = phase
            step._left_ground = bool(trial % 4)
            step._avoid_side = side
            if trial % 5:
                step._liftoff_xy = dynamics.feet[swing].position_in_world_m[:2] + offset
            steps.append(step)
        a = steps[0]._swing_geometry_compiled(dynamics)
        b = steps[1]._swing_geometry(dynamics)
        for x, y in zip(a[:3], b[:3], strict=True):
            np.testing.assert_allclose(x, y, rtol=0.0, atol=1e-12)
        assert a[3] == b[3]
        assert steps[0].phase is steps[1].phase
        assert steps[0]._avoid_side == steps[1]._avoid_side
        np.testing.assert_array_equal(steps[0]._liftoff_xy, steps[1]._liftoff_xy)
        switched += steps[0].phase is not phase
        avoided += bool(a[3])
    assert switched > 0 and avoided > 0  # both branches were exercised


@pytest.mark.parametrize("hold_standing_height", [True, False])
def test_compiled_swing_tick_heading_and_rates_equal_the_python_values(
    model, corners, hold_standing_height
):
    """The swing kernel's support heading and momentum rates are, bit for bit,
    level_heading_rotation and _momentum_rates with r*_Gd (plain float arithmetic and libm)."""
    from reactive_stepping.control import stepping as module
    from reactive_stepping.control.joint_accelerations import level_heading_rotation

    if not module._USE_KERNELS:
        pytest.skip("REACTIVE_STEPPING_JIT=0: only the Python form exists")
    config = apply_overrides(
        ControllerConfig(), {"stepping.hold_standing_height": hold_standing_height}
    )
    rng = np.random.default_rng(5)
    names = sorted(corners)
    for trial in range(300):
        dynamics = _fake_dynamics(rng, model)
        if trial % 7 == 0:  # a -0.0 heading component, as level_heading_rotation sums from 0.0
            dynamics.feet[names[1 - trial % 2]].rotation_in_world[1, 0] = -0.0
        step = ReactiveStep(config, corners, names[trial % 2], names[1 - trial % 2], 0.8)
        step.phase = Phase.LIFTING if trial % 3 else Phase.LANDING
        *_, heading, l_rate, k_rate = step._swing_tick_compiled(dynamics)
        support = dynamics.feet[step.support_foot].rotation_in_world
        np.testing.assert_array_equal(heading, level_heading_rotation([support]))
        expected = step._momentum_rates(
            dynamics, step._com_star(dynamics), config.stepping.com_stiffness
        )
        np.testing.assert_array_equal(l_rate, expected[0])
        np.testing.assert_array_equal(k_rate, expected[1])


def test_compiled_postural_rates_equal_the_python_form(model):
    """postural_inputs' kernel (midpoint, eq. 1-2, the polygon clamp) gives _postural_rates'
    values bit for bit, with one or two support feet, clamped or not."""
    from reactive_stepping.control import postural as module
    from reactive_stepping.control.config import PosturalConfig
    from reactive_stepping.control.support_polygon import SupportPolygon

    if not module._USE_KERNELS:
        pytest.skip("REACTIVE_STEPPING_JIT=0: only the Python form exists")
    config = PosturalConfig(com_stiffness=(40.0, 35.0, 41.0), angular_damping=(9.0, 10.0, 11.0))
    rng = np.random.default_rng(8)
    names = tuple(model.description.foot_names)
    clamped = 0
    for trial in range(400):
        dynamics = _fake_dynamics(rng, model)
        feet = names if trial % 3 else names[trial % 2 : trial % 2 + 1]
        polygon = SupportPolygon.from_points(rng.normal(scale=0.1, size=(8, 2)))
        use = polygon if trial % 4 else None
        height = float(rng.uniform(0.6, 0.9))
        k_rates = kernels.k_postural_rates(
            dynamics.feet[feet[0]].position_in_world_m,
            dynamics.feet[feet[-1]].position_in_world_m,
            len(feet),
            dynamics.com_position_in_world_m,
            dynamics.centroidal_momentum,
            float(dynamics.mass_kg),
            height,
            module.postural_gains(config),
            polygon.vertices if use is not None else module._NO_VERTICES,
            use is not None,
        )
        l_rate, k_rate = module._postural_rates(dynamics, feet, height, config, use)
        assert k_rates.tolist() == [*l_rate, *k_rate]
        if use is not None:
            unclamped = module._postural_rates(dynamics, feet, height, config, None)[0]
            clamped += unclamped[:2] != l_rate[:2]
    assert clamped > 0  # the clamp was exercised


@pytest.mark.parametrize(
    ("kind", "overrides"),
    [
        ("stepping", {}),
        ("postural", {}),
        ("stepping", {"postural.clamp_to_support_polygon": False}),
        ("stepping", {"momentum.cop_margin_m": -0.01}),
    ],
    ids=["stepping", "postural", "no-clamp", "negative-margin"],
)
def test_fused_postural_tick_equals_the_supervisor_and_postural_balance(model, kind, overrides):
    """Both feet down, no step in progress: the one-call tick (k_postural_tick) answers as
    needs_step with the inset polygon, and its inputs are postural_inputs', bit for bit."""
    from reactive_stepping.control.controller import BalanceController
    from reactive_stepping.control.postural import postural_inputs

    config = apply_overrides(ControllerConfig(), overrides)
    controller = BalanceController(model, config, kind=kind)
    if not controller._fused_postural:
        pytest.skip("REACTIVE_STEPPING_JIT=0: no fused tick")
    rng = np.random.default_rng(21)
    names = tuple(model.description.foot_names)
    upper = rng.normal(size=len(model.description.upper_body_joints))
    postural = clamped = 0
    for _ in range(300):
        dynamics = _fake_dynamics(rng, model)
        answer, fused = controller._fused_postural_tick(dynamics, upper)
        polygon = controller._inset_support_polygon(dynamics, names)
        inner = polygon if controller._inset_is_inner else None
        step = kind == "stepping" and needs_step(
            dynamics, names, controller.corners_in_sole, config, inner
        )
        assert (answer == kernels.POSTURAL_NEEDS_STEP) == step
        assert (fused is None) == step
        if fused is None:
            continue
        postural += 1
        clamp = polygon if config.postural.clamp_to_support_polygon else None
        reference = postural_inputs(
            dynamics,
            names,
            controller.standing_com_height_m,
            upper,
            config.postural,
            controller.stance_offsets,
            clamp,
        )
        for field in dataclasses.fields(reference):
            mine, theirs = getattr(fused, field.name), getattr(reference, field.name)
            if isinstance(theirs, np.ndarray):
                assert mine.tolist() == theirs.tolist(), field.name
            else:
                assert mine == theirs, field.name
        if clamp is not None:
            unclamped = postural_inputs(
                dynamics, names, controller.standing_com_height_m, upper, config.postural
            )
            clamped += unclamped.linear_momentum_rate_n[:2].tolist() != (
                reference.linear_momentum_rate_n[:2].tolist()
            )
    assert postural > 30  # both answers were exercised
    assert kind == "postural" or postural < 270
    assert clamped > 0 or not config.postural.clamp_to_support_polygon


def test_capture_point_controller_keeps_its_own_supervisor(model):
    """The fused postural tick is BalanceController's supervisor: a subclass with its own
    trigger (the capture-point baseline) does not use it."""
    from reactive_stepping.control.capture_point_stepping import CapturePointController

    assert not CapturePointController(model)._fused_postural


def test_compiled_sole_heights_and_upper_body_match_the_numpy_form(model, corners):
    """The controller's lowest-corner height, stepping's swing-sole height and the upper-body
    PD: their kernels give the Python/NumPy values."""
    from reactive_stepping.control import controller as ctrl_module
    from reactive_stepping.control import stepping as module
    from reactive_stepping.control import upper_body as ub_module
    from reactive_stepping.control.controller import BalanceController
    from reactive_stepping.control.stepping import sole_corners_xyz

    controller = BalanceController(model)
    rng = np.random.default_rng(3)
    for _ in range(100):
        dynamics = _fake_dynamics(rng, model)
        for name in corners:
            kin = dynamics.feet[name]
            r20, r21, r22 = kin.rotation_in_world[2].tolist()
            expected = float(kin.position_in_world_m[2]) + min(
                r20 * x + r21 * y + r22 * z for x, y, z in corners[name].tolist()
            )
            assert controller._lowest_corner_z(dynamics, name) == expected
            if module._USE_KERNELS:
                lowest = kernels.k_lowest_corner_z_blas(
                    kin.position_in_world_m,
                    kin.rotation_in_world,
                    np.ascontiguousarray(corners[name]),
                )
                reference = float(np.min(sole_corners_xyz(dynamics, corners, name)[:, 2]))
                assert lowest == pytest.approx(reference, abs=1e-12)
    q = model.standing_configuration() + rng.normal(scale=0.1, size=model.nq)
    v = rng.normal(size=model.nv)
    dynamics = model.compute(q, v)
    pose = controller.upper_body
    compiled = pose.accelerations(dynamics)
    saved = ub_module._USE_KERNELS
    ub_module._USE_KERNELS = False
    try:
        np.testing.assert_array_equal(pose.accelerations(dynamics), compiled)
    finally:
        ub_module._USE_KERNELS = saved
    assert ctrl_module._USE_KERNELS in (True, False)


def test_record_lazy_fields_equal_the_eager_values_and_the_record_is_frozen(model):
    """The record's lazily computed fields are the tick's values; the record cannot be changed,
    and pickles and copies as a plain record."""
    import copy
    import pickle

    from reactive_stepping.control.controller import BalanceController
    from reactive_stepping.control.desired_cop import desired_cop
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
            snapshot.com_position_in_world_m, snapshot.centroidal_momentum, snapshot.mass_kg, gains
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
