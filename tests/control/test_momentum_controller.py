"""The momentum controller (stage 1, the stage-2 QP, stage 3) on the paper humanoid, with no
simulator.

Each test hands :meth:`MomentumController.compute` a dynamics snapshot of a perturbed standing
state (random joint offsets and velocities) and checks the math of DESIGN.md §3:

- an admissible ḣ_d is produced: A_G v̇ + Ȧ_G v = ḣ_d (to the QP's weighting);
- an inadmissible one keeps the respected momentum and gives up the other (stage 1);
- every foot's CoP lies in its sole and its force in the friction pyramid;
- the supporting feet do not accelerate: J v̇ + J̇ v = 0;
- stage 3 is consistent: the floating-base rows of M v̇ + b − Σ Jᵀ w vanish, and the momentum
  rate of the motion equals the contact wrench's (Newton-Euler);
- torques are finite and within the motor limits, whatever finite input it is given, and the
  joint-limit bounds hold;
- the QP assembled from the tasks is the sum of their objectives, and the two solvers agree.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from reactive_stepping.control.config import MomentumControllerConfig
from reactive_stepping.control.inputs import MomentumInputs, RespectedMomentum, SwingFootTarget
from reactive_stepping.control.momentum import MomentumController, MomentumControlResult
from reactive_stepping.control.momentum.context import knee_ranges
from reactive_stepping.control.momentum.limits import joint_position
from reactive_stepping.control.momentum.problem import assemble
from reactive_stepping.control.momentum.tasks.swing_foot import clip_rise_first
from reactive_stepping.errors import ControllerError
from reactive_stepping.model import DynamicsSnapshot, RobotModel, load_robot

GRAVITY = 9.81
SEEDS = (0, 1, 2, 3, 4)
BOTH_FEET = ("left", "right")

#: A small momentum rate change that both feet can produce (double support).
ADMISSIBLE_LINEAR_N = np.array([5.0, -3.0, 2.0])
ADMISSIBLE_ANGULAR_NM = np.array([0.5, 0.3, -0.2])
#: A pitch/roll rate change no CoP in the soles can give with the horizontal force fixed at a
#: few newtons (|k̇_y| > m g × half a sole length), but that horizontal forces within friction can.
INADMISSIBLE_ANGULAR_NM = np.array([30.0, 150.0, 20.0])


@pytest.fixture(scope="module")
def model() -> RobotModel:
    return RobotModel(load_robot("paper_humanoid"))


@pytest.fixture(scope="module")
def controller(model: RobotModel) -> MomentumController:
    return MomentumController(model)


def perturbed_dynamics(
    model: RobotModel,
    seed: int,
    joint_noise_rad: float = 0.08,
    velocity_noise: float = 0.4,
) -> DynamicsSnapshot:
    """Dynamics at the standing configuration plus random joint, base and velocity offsets."""
    rng = np.random.default_rng(seed)
    q = model.standing_configuration()
    lower, upper = model.joint_position_limits_rad
    q[7:] = np.clip(
        q[7:] + rng.uniform(-joint_noise_rad, joint_noise_rad, q.size - 7), lower, upper
    )
    q[:3] += rng.uniform(-0.02, 0.02, 3)
    tilt = Rotation.from_rotvec(rng.uniform(-0.05, 0.05, 3))
    q[3:7] = tilt.as_quat()  # (x, y, z, w), Pinocchio's order
    v = rng.normal(0.0, velocity_noise, model.nv)
    return model.compute(q, v)


def upper_body_zero(model: RobotModel) -> np.ndarray:
    return np.zeros(len(model.description.upper_body_joints))


def make_inputs(
    model: RobotModel,
    linear: np.ndarray,
    angular: np.ndarray,
    respected: RespectedMomentum,
    support: tuple[str, ...] = BOTH_FEET,
    swing: SwingFootTarget | None = None,
    upper: np.ndarray | None = None,
) -> MomentumInputs:
    return MomentumInputs(
        linear_momentum_rate_n=np.asarray(linear, dtype=float),
        angular_momentum_rate_nm=np.asarray(angular, dtype=float),
        upper_body_accelerations_radps2=upper_body_zero(model) if upper is None else upper,
        support_feet=support,
        swing=swing,
        respected=respected,
    )


def achieved_momentum_rate(dynamics: DynamicsSnapshot, result: MomentumControlResult) -> np.ndarray:
    """ḣ = A_G v̇ + Ȧ_G v of the QP's accelerations."""
    return dynamics.centroidal_matrix @ result.joint_accelerations + dynamics.centroidal_bias


def weight_n(model: RobotModel) -> float:
    return model.mass_kg * GRAVITY


# --------------------------------------------------------------------------- momentum
@pytest.mark.parametrize("respected", list(RespectedMomentum))
@pytest.mark.parametrize("seed", SEEDS)
def test_admissible_momentum_rate_is_achieved(model, controller, seed, respected):
    """Stage 1 meets an admissible ḣ_d (to its regularisation); the motion realises the
    respected rows of it (weight 100 against the tasks), and trades the given-up ones (0.1 under
    postural balance, 1 while stepping) for the posture tasks by at most a few tens of N·m."""
    dynamics = perturbed_dynamics(model, seed)
    inputs = make_inputs(model, ADMISSIBLE_LINEAR_N, ADMISSIBLE_ANGULAR_NM, respected)
    context = controller.context(dynamics, inputs)
    assert context.admissible is not None
    stage1_error = context.admissible[1] - inputs.momentum_rate
    assert np.max(np.abs(stage1_error)) <= 1e-3 * weight_n(model), f"ḣ_a − ḣ_d = {stage1_error}"
    result = controller.compute(dynamics, inputs)
    error = achieved_momentum_rate(dynamics, result) - inputs.momentum_rate
    kept = [0, 1, 2] if respected is RespectedMomentum.LINEAR else [2, 5]
    assert np.max(np.abs(error[kept])) <= 0.01 * weight_n(model), f"ḣ − ḣ_d = {error}"
    assert np.max(np.abs(error)) <= 0.1 * weight_n(model), f"ḣ − ḣ_d = {error}"


@pytest.mark.parametrize("seed", SEEDS)
def test_motion_and_contact_wrench_satisfy_newton_euler(model, controller, seed):
    """A_G v̇ + Ȧ_G v = Φ ρ + [m g; 0]: the momentum rate of the motion is the one the contact
    forces produce (the floating-base rows), whatever the tasks traded."""
    for label, inputs in _cases(model, seed):
        dynamics = perturbed_dynamics(model, seed)
        result = controller.compute(dynamics, inputs)
        rate = achieved_momentum_rate(dynamics, result)
        wrench = np.zeros(6)
        com = dynamics.com_position_in_world_m
        for name, reaction in result.contact.reactions.items():
            origin = dynamics.feet[name].position_in_world_m
            wrench[:3] += reaction.force_in_world_n
            wrench[3:] += reaction.torque_at_sole_in_world_nm + np.cross(
                origin - com, reaction.force_in_world_n
            )
        wrench[2] -= weight_n(model)
        assert np.allclose(rate, wrench, atol=1e-6 * weight_n(model)), (label, rate - wrench)
        assert np.allclose(result.contact.admissible_momentum_rate, wrench, atol=1e-6), label


@pytest.mark.parametrize("seed", SEEDS)
def test_inadmissible_rate_with_linear_respected_keeps_linear(model, controller, seed):
    dynamics = perturbed_dynamics(model, seed)
    inputs = make_inputs(
        model, ADMISSIBLE_LINEAR_N, INADMISSIBLE_ANGULAR_NM, RespectedMomentum.LINEAR
    )
    context = controller.context(dynamics, inputs)
    assert context.admissible is not None
    _, admissible = context.admissible
    linear_error = admissible[:3] - inputs.linear_momentum_rate_n
    assert np.max(np.abs(linear_error)) <= 1e-3 * weight_n(model), f"l̇ − l̇_d = {linear_error}"
    angular_error = np.linalg.norm(admissible[3:] - inputs.angular_momentum_rate_nm)
    assert angular_error > 10.0, f"k̇ was met to {angular_error} N·m: not inadmissible"


@pytest.mark.parametrize("seed", SEEDS)
def test_inadmissible_rate_with_angular_respected_keeps_angular(model, controller, seed):
    dynamics = perturbed_dynamics(model, seed)
    inputs = make_inputs(
        model, ADMISSIBLE_LINEAR_N, INADMISSIBLE_ANGULAR_NM, RespectedMomentum.ANGULAR
    )
    context = controller.context(dynamics, inputs)
    assert context.admissible is not None
    _, admissible = context.admissible
    angular_error = admissible[3:] - inputs.angular_momentum_rate_nm
    assert np.max(np.abs(angular_error)) <= 1e-3 * weight_n(model), f"k̇ − k̇_d = {angular_error}"
    vertical_error = admissible[2] - inputs.linear_momentum_rate_n[2]
    assert abs(vertical_error) <= 1e-3 * weight_n(model), f"l̇_z − l̇_z,d = {vertical_error} N"
    horizontal_error = np.linalg.norm(admissible[:2] - inputs.linear_momentum_rate_n[:2])
    assert horizontal_error > 10.0, f"horizontal l̇ was met to {horizontal_error} N"


# --------------------------------------------------------------------------- contacts
def _cases(model: RobotModel, seed: int) -> list[tuple[str, MomentumInputs]]:
    """Double and single support, admissible and not, both behaviours."""
    rng = np.random.default_rng(100 + seed)
    cases: list[tuple[str, MomentumInputs]] = []
    for angular in (ADMISSIBLE_ANGULAR_NM, INADMISSIBLE_ANGULAR_NM):
        for respected in RespectedMomentum:
            cases.append(
                (
                    f"double {respected.value} k̇={angular}",
                    make_inputs(model, ADMISSIBLE_LINEAR_N, angular, respected),
                )
            )
    for support, swing in (("left", "right"), ("right", "left")):
        target = SwingFootTarget(
            foot=swing,
            position_in_world_m=rng.uniform(-0.3, 0.3, 3) + np.array([0.0, 0.0, 0.35]),
            rotation_in_world=np.eye(3),
            velocity_in_world=np.zeros(6),
        )
        for respected in RespectedMomentum:
            cases.append(
                (
                    f"single {support} {respected.value}",
                    make_inputs(
                        model,
                        rng.normal(0, 50, 3),
                        rng.normal(0, 10, 3),
                        respected,
                        (support,),
                        target,
                    ),
                )
            )
    return cases


@pytest.mark.parametrize("seed", SEEDS)
def test_foot_cops_in_soles_and_forces_in_friction_pyramids(model, controller, seed):
    description = model.description
    mu = description.friction_coefficient * controller.config.friction_margin
    dynamics = perturbed_dynamics(model, seed)
    for label, inputs in _cases(model, seed):
        result = controller.compute(dynamics, inputs)
        assert set(result.contact.reactions) == set(inputs.support_feet), label
        for name, reaction in result.contact.reactions.items():
            foot = description.foot(name)
            kin = dynamics.feet[name]
            force_in_sole = kin.rotation_in_world.T @ reaction.force_in_world_n
            assert force_in_sole[2] >= -1e-9, f"{label}: {name} pulls on the ground"
            tangential = np.linalg.norm(force_in_sole[:2])
            assert tangential <= mu * force_in_sole[2] + 1e-6, f"{label}: {name} slips"
            if force_in_sole[2] < 1e-6:
                continue
            cop_in_sole = kin.rotation_in_world.T @ (
                reaction.cop_in_world_m - kin.position_in_world_m
            )
            assert abs(cop_in_sole[0]) <= foot.sole_half_length_m + 1e-9, f"{label}: {name} CoP x"
            assert abs(cop_in_sole[1]) <= foot.sole_half_width_m + 1e-9, f"{label}: {name} CoP y"
            assert abs(cop_in_sole[2]) <= 1e-9, f"{label}: {name} CoP off the sole plane"


@pytest.mark.parametrize("seed", SEEDS)
def test_support_feet_do_not_accelerate(model, controller, seed):
    dynamics = perturbed_dynamics(model, seed)
    for label, inputs in _cases(model, seed):
        result = controller.compute(dynamics, inputs)
        for name in inputs.support_feet:
            kin = dynamics.feet[name]
            acceleration = kin.jacobian @ result.joint_accelerations + kin.bias_acceleration
            assert np.max(np.abs(acceleration)) <= 1e-8, (
                f"{label}: {name} J v̇ + J̇ v = {acceleration}"
            )


@pytest.mark.parametrize("seed", SEEDS)
def test_inverse_dynamics_is_consistent_and_within_limits(model, controller, seed):
    for label, inputs in _cases(model, seed):
        dynamics = perturbed_dynamics(model, seed)
        result = controller.compute(dynamics, inputs)
        assert not result.fallback, label
        assert result.inverse_dynamics.base_residual <= 1e-6, (
            f"{label}: base-row residual {result.inverse_dynamics.base_residual}"
        )
        ratio = np.abs(result.inverse_dynamics.unclipped_torques_nm) / model.torque_limits_nm
        assert np.max(ratio) <= 1.0 + 1e-6, f"{label}: torque ratio {np.max(ratio)}"
        assert not result.inverse_dynamics.saturated, label


@pytest.mark.parametrize("seed", SEEDS)
def test_joint_accelerations_respect_the_joint_limit_bounds(model, controller, seed):
    """θ̈ within the joint-position bounds (limits/joint_position.py) whenever no limit had to be
    softened; and a joint driven fast toward its stop is braked."""
    for label, inputs in _cases(model, seed):
        dynamics = perturbed_dynamics(model, seed)
        result = controller.compute(dynamics, inputs)
        if result.relaxed:
            continue
        bounds = joint_position.bounds(controller.context(dynamics, inputs))
        joint_acc = result.joint_accelerations[6:]
        assert np.all(joint_acc >= bounds.lower - 1e-6), label
        assert np.all(joint_acc <= bounds.upper + 1e-6), label


def test_a_knee_straightening_fast_onto_its_stop_is_braked(model, controller):
    """Knees 0.05 rad from their stop at 0, straightening at 3 rad/s: the QP decelerates them so
    that they stop at the margin, well before reaching the stop."""
    q = model.standing_configuration()
    v = np.zeros(model.nv)
    cfg = controller.config
    for foot in ("left", "right"):
        k = model.joint_velocity_index(f"{foot}_knee")
        q[k + 1] = 0.05
        v[k] = -3.0
    dynamics = model.compute(q, v)
    inputs = make_inputs(
        model, ADMISSIBLE_LINEAR_N, ADMISSIBLE_ANGULAR_NM, RespectedMomentum.LINEAR
    )
    result = controller.compute(dynamics, inputs)
    for foot in ("left", "right"):
        k = model.joint_velocity_index(f"{foot}_knee")
        allowed_velocity = (0.05 - cfg.joint_limit_margin_rad) / cfg.joint_limit_time_constant_s
        needed = (-allowed_velocity + 3.0) / cfg.joint_limit_response_s
        assert result.joint_accelerations[k] >= needed - 1e-6, (foot, result.relaxed)


def test_upper_body_joints_stop_their_own_margin_short_of_their_stops(model):
    """At rest, a clavicle 0.05 rad short of its stop and a knee 0.05 rad short of straight,
    with ``upper_body_joint_limit_margin_rad`` = 0.06: the clavicle is past its margin and
    pushed back at (0.05 − 0.06) / T_p within T_a; the knee keeps the legs' 0.03 rad and may
    still approach."""
    config = MomentumControllerConfig(upper_body_joint_limit_margin_rad=0.06)
    controller = MomentumController(model, config)
    cfg = controller.config
    assert cfg.joint_limit_margin_rad < 0.05
    q = model.standing_configuration()
    upper = model.joint_position_limits_rad[1]
    clavicle = model.joint_velocity_index("left_clavicle_yaw")
    knee = model.joint_velocity_index("left_knee")
    q[clavicle + 1] = upper[clavicle - 6] - 0.05
    q[knee + 1] = 0.05
    dynamics = model.compute(q, np.zeros(model.nv))
    inputs = make_inputs(
        model, ADMISSIBLE_LINEAR_N, ADMISSIBLE_ANGULAR_NM, RespectedMomentum.LINEAR
    )
    bounds = joint_position.bounds(controller.context(dynamics, inputs))
    back = (0.05 - cfg.upper_body_joint_limit_margin_rad) / cfg.joint_limit_time_constant_s
    assert bounds.upper[clavicle - 6] == pytest.approx(back / cfg.joint_limit_response_s)
    assert bounds.upper[clavicle - 6] < 0.0
    assert bounds.lower[knee - 6] < 0.0  # may still straighten toward 0.03 rad


def test_knees_are_kept_on_their_flexed_side_of_straight(model):
    """The QP's knee range ends at straight (0) on the side away from the standing bend; the
    other joints keep their stops (the bundled robot's knee stop is at straight already)."""
    lower, upper = knee_ranges(model)
    stops_lower, stops_upper = model.joint_position_limits_rad
    knees = [model.joint_velocity_index(f"{foot}_knee") - 6 for foot in ("left", "right")]
    assert model.default_joint_positions()[knees].min() > 0.0
    assert np.all(lower[knees] == np.maximum(stops_lower[knees], 0.0))
    others = np.setdiff1d(np.arange(model.nv - 6), knees)
    assert np.array_equal(lower[others], stops_lower[others])
    assert np.array_equal(upper, stops_upper)


def test_assembled_qp_is_the_sum_of_the_task_objectives(model, controller):
    """½ xᵀ H x + gᵀ x + Σ ‖W^½ b‖² = Σ_tasks ‖W^½ (A x − b)‖² + ε ‖x‖² at random x."""
    dynamics = perturbed_dynamics(model, 3)
    inputs = _cases(model, 3)[-1][1]
    context = controller.context(dynamics, inputs)
    objectives = controller.objectives(context)
    n = context.variables.size
    eps = controller.config.acceleration_regularization
    problem = assemble(n, objectives, [], [], eps)
    constant = sum(float(o.target @ (o.weights * o.target)) for o in objectives)
    rng = np.random.default_rng(0)
    for _ in range(5):
        x = rng.normal(size=n)
        value = 0.5 * x @ problem.hessian @ x + problem.gradient @ x + constant
        expected = sum(o.cost(x) for o in objectives) + eps * float(x @ x)
        assert value == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize("seed", SEEDS[:3])
def test_daqp_and_proxqp_find_the_same_solution(model, seed):
    """One problem, two maintained solvers: the same v̇ and forces to solver tolerance."""
    daqp = MomentumController(model)
    proxqp = MomentumController(model, MomentumControllerConfig(solver="proxqp"))
    for label, inputs in _cases(model, seed):
        dynamics = perturbed_dynamics(model, seed)
        a = daqp.compute(dynamics, inputs)
        b = proxqp.compute(dynamics, inputs)
        assert a.relaxed == b.relaxed, label
        assert np.allclose(
            a.torques_nm, b.torques_nm, atol=1e-3 * np.max(model.torque_limits_nm)
        ), label


def test_the_same_ticks_give_the_same_torques_bit_for_bit(model, controller):
    """Two controllers from reset fed the same sequence of ticks agree bit for bit (the
    solvers' warm starts are part of the sequence); a reset forgets them."""
    ticks = [
        (perturbed_dynamics(model, seed), inputs)
        for seed in (1, 2)
        for _, inputs in _cases(model, seed)
    ]
    fresh = MomentumController(model)
    controller.reset()
    for dynamics, inputs in ticks:
        first = controller.compute(dynamics, inputs).torques_nm
        second = fresh.compute(dynamics, inputs).torques_nm
        assert np.array_equal(first, second)
    controller.reset()
    dynamics, inputs = ticks[0]
    assert np.array_equal(
        controller.compute(dynamics, inputs).torques_nm,
        MomentumController(model).compute(dynamics, inputs).torques_nm,
    )


def test_a_warm_started_solve_finds_the_cold_solution(model):
    """Each tick's QP solved from the previous tick's active set (the controller's way) and
    from scratch give the same torques to solver tolerance."""
    warm = MomentumController(model)
    limit = np.max(model.torque_limits_nm)
    for seed in SEEDS:
        for label, inputs in _cases(model, seed):
            dynamics = perturbed_dynamics(model, seed)
            a = warm.compute(dynamics, inputs)
            b = MomentumController(model).compute(dynamics, inputs)
            assert a.relaxed == b.relaxed, label
            assert np.allclose(a.torques_nm, b.torques_nm, rtol=0.0, atol=1e-6 * limit), label


def test_leaving_the_torque_rows_out_first_gives_the_solution_with_them(model):
    """Stage 2 solved first without its torque rows (while the last tick kept clear of them)
    and checked gives the torques of the solve with them, also when the first solution breaks a
    limit (large momentum rates: the torque limits active), and within the limits."""
    rng = np.random.default_rng(7)
    screened, full = MomentumController(model), MomentumController(model)
    limits = model.torque_limits_nm
    active = 0
    for trial in range(20):
        dynamics = perturbed_dynamics(model, 200 + trial)
        scale = 10.0 ** rng.uniform(1.0, 3.5)
        inputs = make_inputs(
            model,
            rng.normal(0.0, scale, 3),
            rng.normal(0.0, scale / 5.0, 3),
            RespectedMomentum.LINEAR if trial % 2 else RespectedMomentum.ANGULAR,
        )
        screened._rows_clear = True  # leave the rows out first
        full._rows_clear = False  # solve with them
        a = screened.compute(dynamics, inputs)
        b = full.compute(dynamics, inputs)
        assert a.relaxed == b.relaxed, trial
        assert np.allclose(a.torques_nm, b.torques_nm, rtol=0.0, atol=1e-6 * np.max(limits))
        assert np.all(np.abs(a.inverse_dynamics.unclipped_torques_nm) <= limits * (1 + 1e-6))
        active += not screened._rows_clear
    assert active > 0, "no trial had a torque limit active: the test checks nothing"


def test_random_finite_inputs_never_give_non_finite_torques(model, controller):
    rng = np.random.default_rng(2024)
    limits = model.torque_limits_nm
    n_upper = len(model.description.upper_body_joints)
    states = [perturbed_dynamics(model, 1000 + k) for k in range(10)]
    supports: list[tuple[tuple[str, ...], str | None]] = [
        (BOTH_FEET, None),
        (("left",), "right"),
        (("right",), "left"),
        (("left",), None),
        ((), None),
    ]

    def vector(size: int) -> np.ndarray:
        """Random direction, magnitude log-uniform in [1e-3, 1e6]."""
        return rng.normal(size=size) * 10.0 ** rng.uniform(-3.0, 6.0)

    for trial in range(200):
        dynamics = states[trial % len(states)]
        support, swing_foot = supports[rng.integers(len(supports))]
        swing = None
        if swing_foot is not None:
            swing = SwingFootTarget(
                foot=swing_foot,
                position_in_world_m=vector(3),
                rotation_in_world=Rotation.random(
                    random_state=int(rng.integers(1 << 31))
                ).as_matrix(),
                velocity_in_world=vector(6),
            )
        inputs = make_inputs(
            model,
            vector(3),
            vector(3),
            RespectedMomentum(rng.choice([m.value for m in RespectedMomentum])),
            support,
            swing,
            upper=vector(n_upper),
        )
        result = controller.compute(dynamics, inputs)
        torques = result.torques_nm
        assert np.all(np.isfinite(torques)), f"trial {trial}: {inputs}"
        assert np.all(np.abs(torques) <= limits), f"trial {trial}"


# --------------------------------------------------------------------------- bad inputs
def test_unknown_support_foot_is_rejected(model, controller):
    dynamics = perturbed_dynamics(model, 0)
    inputs = make_inputs(
        model,
        ADMISSIBLE_LINEAR_N,
        ADMISSIBLE_ANGULAR_NM,
        RespectedMomentum.LINEAR,
        ("left", "tail"),
    )
    with pytest.raises(ControllerError, match="tail"):
        controller.compute(dynamics, inputs)


def test_unknown_swing_foot_is_rejected(model, controller):
    dynamics = perturbed_dynamics(model, 0)
    swing = SwingFootTarget("hand", np.zeros(3), np.eye(3), np.zeros(6))
    inputs = make_inputs(
        model,
        ADMISSIBLE_LINEAR_N,
        ADMISSIBLE_ANGULAR_NM,
        RespectedMomentum.ANGULAR,
        ("left",),
        swing,
    )
    with pytest.raises(ControllerError, match="hand"):
        controller.compute(dynamics, inputs)


def test_swing_foot_that_also_supports_is_rejected(model, controller):
    dynamics = perturbed_dynamics(model, 0)
    swing = SwingFootTarget("left", np.zeros(3), np.eye(3), np.zeros(6))
    inputs = make_inputs(
        model,
        ADMISSIBLE_LINEAR_N,
        ADMISSIBLE_ANGULAR_NM,
        RespectedMomentum.ANGULAR,
        BOTH_FEET,
        swing,
    )
    with pytest.raises(ControllerError, match="left"):
        controller.compute(dynamics, inputs)


@pytest.mark.parametrize("delta", [-1, 1])
def test_wrong_upper_body_length_is_rejected(model, controller, delta):
    dynamics = perturbed_dynamics(model, 0)
    n = len(model.description.upper_body_joints)
    inputs = make_inputs(
        model,
        ADMISSIBLE_LINEAR_N,
        ADMISSIBLE_ANGULAR_NM,
        RespectedMomentum.LINEAR,
        upper=np.zeros(n + delta),
    )
    with pytest.raises(ControllerError, match=str(n)):
        controller.compute(dynamics, inputs)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_input_is_rejected(model, controller, bad):
    dynamics = perturbed_dynamics(model, 0)
    inputs = make_inputs(
        model, np.array([0.0, bad, 0.0]), ADMISSIBLE_ANGULAR_NM, RespectedMomentum.LINEAR
    )
    with pytest.raises(ControllerError, match="NaN or infinite"):
        controller.compute(dynamics, inputs)


def test_unknown_solver_is_a_clear_error(model):
    from reactive_stepping.errors import InvalidInputError

    controller = MomentumController(model, MomentumControllerConfig(solver="quadprog"))
    inputs = make_inputs(
        model, ADMISSIBLE_LINEAR_N, ADMISSIBLE_ANGULAR_NM, RespectedMomentum.LINEAR
    )
    with pytest.raises(InvalidInputError, match="daqp"):
        controller.compute(perturbed_dynamics(model, 0), inputs)


def test_default_config_is_used_when_none_given(model):
    assert MomentumController(model).config == MomentumControllerConfig()


def test_a_rising_swing_foot_is_not_starved_by_a_far_target():
    """The swing PD's clip: rising, the upward part is clipped on its own (a target 0.8 m ahead
    and 0.08 m up still gets the full upward acceleration); descending, the norm is clipped with
    the direction kept."""
    rising = clip_rise_first(np.array([2000.0, 0.0, 200.0]), 100.0)
    np.testing.assert_allclose(rising, [100.0, 0.0, 100.0])
    small = np.array([30.0, -40.0, 20.0])
    np.testing.assert_array_equal(clip_rise_first(small, 100.0), small)
    falling = clip_rise_first(np.array([300.0, 0.0, -400.0]), 100.0)
    np.testing.assert_allclose(falling, [60.0, 0.0, -80.0])


def test_the_joint_limit_bounds_hold_the_expected_realised_acceleration(model, controller):
    """With a bias b (the realised accelerations' lately observed gap to the plan), the bounds
    are the unbiased ones minus b, and the plan θ̈ keeps θ̈ + b within the unbiased bounds."""
    dynamics = perturbed_dynamics(model, 0)
    inputs = make_inputs(
        model, ADMISSIBLE_LINEAR_N, ADMISSIBLE_ANGULAR_NM, RespectedMomentum.LINEAR
    )
    plain = joint_position.bounds(controller.context(dynamics, inputs))
    bias = np.random.default_rng(3).normal(scale=5.0, size=model.nv - 6)
    shifted = joint_position.bounds(controller.context(dynamics, inputs, bias))
    np.testing.assert_allclose(shifted.lower, plain.lower - bias, rtol=0, atol=1e-12)
    np.testing.assert_allclose(shifted.upper, plain.upper - bias, rtol=0, atol=1e-12)
    result = controller.compute(dynamics, inputs, bias)
    if not result.relaxed:
        expected = result.joint_accelerations[6:] + bias
        assert np.all(expected >= plain.lower - 1e-6)
        assert np.all(expected <= plain.upper + 1e-6)


def test_a_bias_beyond_the_braking_a_motor_has_shifts_the_bounds_by_that_braking_only(
    model, controller
):
    """b̂ = clip(b, −a_b, a_b), a_b = β τ_max / M_jj: a gap of 10⁴ rad/s² (a push on the limb
    itself, an impact) shifts each joint's bounds by its braking deceleration; on the upper body
    (where the controller keeps b) the QP keeps a solution without softening a limit."""
    dynamics = perturbed_dynamics(model, 0)
    inputs = make_inputs(
        model, ADMISSIBLE_LINEAR_N, ADMISSIBLE_ANGULAR_NM, RespectedMomentum.LINEAR
    )
    context = controller.context(dynamics, inputs)
    plain = joint_position.bounds(context)
    braking = (
        context.config.joint_limit_braking_fraction
        * context.robot.torque_limits_nm
        / np.diagonal(dynamics.mass_matrix)[6:]
    )
    sign = np.where(np.arange(model.nv - 6) % 2 == 0, 1.0, -1.0)
    shifted = joint_position.bounds(controller.context(dynamics, inputs, 1.0e4 * sign))
    np.testing.assert_allclose(shifted.upper, plain.upper - sign * braking, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(shifted.lower, plain.lower - sign * braking, rtol=1e-12, atol=1e-9)
    upper_body = np.zeros(model.nv - 6)
    upper = context.robot.upper_body_indices - 6
    upper_body[upper] = 1.0e4 * sign[upper]
    result = controller.compute(dynamics, inputs, upper_body)
    assert not result.fallback and not result.relaxed, result.relaxed
