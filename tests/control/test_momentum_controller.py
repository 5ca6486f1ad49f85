"""The momentum controller (stages 1-3) on the paper humanoid, with no simulator.

Each test hands :meth:`MomentumController.compute` a dynamics snapshot of a perturbed standing
state (random joint offsets and velocities) and checks the math of DESIGN.md §3:

- an admissible ḣ_d is produced exactly: A_G v̇ + Ȧ_G v = ḣ_d;
- an inadmissible one keeps the respected momentum and gives up the other;
- every foot's CoP lies in its sole and its force in the friction pyramid;
- the supporting feet do not accelerate: J v̇ + J̇ v = 0;
- stage 3 is consistent with stages 1-2 (the floating-base rows of M v̇ + b − Σ Jᵀ w vanish);
- torques are finite and within the motor limits, whatever finite input it is given.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from reactive_stepping.control.config import MomentumControllerConfig
from reactive_stepping.control.inputs import MomentumInputs, RespectedMomentum, SwingFootTarget
from reactive_stepping.control.momentum_controller import MomentumController, MomentumControlResult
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
    """ḣ = A_G v̇ + Ȧ_G v of the stage-2 accelerations."""
    return dynamics.centroidal_matrix @ result.joint_accelerations + dynamics.centroidal_bias


def weight_n(model: RobotModel) -> float:
    return model.mass_kg * GRAVITY


# --------------------------------------------------------------------------- momentum
@pytest.mark.parametrize("respected", list(RespectedMomentum))
@pytest.mark.parametrize("seed", SEEDS)
def test_admissible_momentum_rate_is_achieved(model, controller, seed, respected):
    dynamics = perturbed_dynamics(model, seed)
    inputs = make_inputs(model, ADMISSIBLE_LINEAR_N, ADMISSIBLE_ANGULAR_NM, respected)
    result = controller.compute(dynamics, inputs)
    error = achieved_momentum_rate(dynamics, result) - inputs.momentum_rate
    assert np.max(np.abs(error)) <= 1e-6, (
        f"ḣ − ḣ_d = {error} (l̇ in N, k̇ in N·m); stage 1 gave ḣ_a − ḣ_d = "
        f"{result.contact.admissible_momentum_rate - inputs.momentum_rate}"
    )


@pytest.mark.parametrize("seed", SEEDS)
def test_stage2_realises_the_admissible_rate(model, controller, seed):
    """Stage 2 holds A_G v̇ + Ȧ_G v = ḣ_a (hard constraint), admissible input or not."""
    dynamics = perturbed_dynamics(model, seed)
    for angular in (ADMISSIBLE_ANGULAR_NM, INADMISSIBLE_ANGULAR_NM):
        for respected in RespectedMomentum:
            inputs = make_inputs(model, ADMISSIBLE_LINEAR_N, angular, respected)
            result = controller.compute(dynamics, inputs)
            error = (
                achieved_momentum_rate(dynamics, result) - result.contact.admissible_momentum_rate
            )
            assert np.max(np.abs(error)) <= 1e-6, f"{respected}: ḣ − ḣ_a = {error}"


@pytest.mark.parametrize("seed", SEEDS)
def test_inadmissible_rate_with_linear_respected_keeps_linear(model, controller, seed):
    dynamics = perturbed_dynamics(model, seed)
    inputs = make_inputs(
        model, ADMISSIBLE_LINEAR_N, INADMISSIBLE_ANGULAR_NM, RespectedMomentum.LINEAR
    )
    result = controller.compute(dynamics, inputs)
    rate = achieved_momentum_rate(dynamics, result)
    linear_error = rate[:3] - inputs.linear_momentum_rate_n
    assert np.max(np.abs(linear_error)) <= 1e-6 * weight_n(model), f"l̇ − l̇_d = {linear_error} N"
    angular_error = np.linalg.norm(rate[3:] - inputs.angular_momentum_rate_nm)
    assert angular_error > 10.0, f"k̇ was met to {angular_error} N·m: the input was admissible"


@pytest.mark.parametrize("seed", SEEDS)
def test_inadmissible_rate_with_angular_respected_keeps_angular(model, controller, seed):
    dynamics = perturbed_dynamics(model, seed)
    inputs = make_inputs(
        model, ADMISSIBLE_LINEAR_N, INADMISSIBLE_ANGULAR_NM, RespectedMomentum.ANGULAR
    )
    result = controller.compute(dynamics, inputs)
    rate = achieved_momentum_rate(dynamics, result)
    tolerance = 1e-6 * weight_n(model)  # N, and N·m for a 1 m lever
    angular_error = rate[3:] - inputs.angular_momentum_rate_nm
    assert np.max(np.abs(angular_error)) <= tolerance, f"k̇ − k̇_d = {angular_error} N·m"
    vertical_error = rate[2] - inputs.linear_momentum_rate_n[2]
    assert abs(vertical_error) <= tolerance, f"l̇_z − l̇_z,d = {vertical_error} N"
    horizontal_error = np.linalg.norm(rate[:2] - inputs.linear_momentum_rate_n[:2])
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
    dynamics = perturbed_dynamics(model, seed)
    limits = model.torque_limits_nm
    for label, inputs in _cases(model, seed):
        result = controller.compute(dynamics, inputs)
        assert not result.fallback, label
        # floating-base rows of M v̇ + b − Σ Jᵀ w: zero when v̇ and the wrenches agree
        assert result.inverse_dynamics.base_residual <= 1e-6, (
            f"{label}: base-row residual {result.inverse_dynamics.base_residual}"
        )
        torques = result.torques_nm
        assert torques.shape == limits.shape
        assert np.all(np.isfinite(torques)), label
        assert np.all(np.abs(torques) <= limits), label


def test_small_admissible_input_needs_no_torque_clipping(model, controller):
    dynamics = perturbed_dynamics(model, 0)
    inputs = make_inputs(
        model, ADMISSIBLE_LINEAR_N, ADMISSIBLE_ANGULAR_NM, RespectedMomentum.LINEAR
    )
    result = controller.compute(dynamics, inputs)
    assert not result.inverse_dynamics.saturated
    ratio = np.max(np.abs(result.inverse_dynamics.unclipped_torques_nm) / model.torque_limits_nm)
    assert ratio < 1.0


# --------------------------------------------------------------------------- robustness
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


@pytest.mark.parametrize("path", ["compiled", "numpy"])
@pytest.mark.parametrize(
    "where", ["linear", "angular", "upper body", "swing position", "swing velocity"]
)
def test_every_non_finite_input_is_rejected_before_any_solve(model, monkeypatch, path, where):
    """A NaN in any value input raises, on the one-call kernel path (which checks them first)
    as on the NumPy path, and the controller then still computes the next tick."""
    from reactive_stepping.control import momentum_controller as module

    if path == "numpy":
        monkeypatch.setattr(module, "_USE_KERNELS", False)
    elif not module._USE_KERNELS:
        pytest.skip("compiled kernels disabled")
    controller = MomentumController(model)
    dynamics = perturbed_dynamics(model, 1)
    kin = dynamics.feet["right"]
    values = {
        "linear": np.array([0.0, 0.0, weight_n(model)]),
        "angular": np.zeros(3),
        "upper body": upper_body_zero(model).astype(float),
        "swing position": kin.position_in_world_m + np.array([0.0, 0.0, 0.05]),
        "swing velocity": np.zeros(6),
    }
    good = dict(values)
    values[where] = values[where].copy()
    values[where][1] = np.nan

    def inputs_of(v: dict[str, np.ndarray]) -> MomentumInputs:
        swing = SwingFootTarget("right", v["swing position"], np.eye(3), v["swing velocity"])
        return make_inputs(
            model,
            v["linear"],
            v["angular"],
            RespectedMomentum.LINEAR,
            support=("left",),
            swing=swing,
            upper=v["upper body"],
        )

    with pytest.raises(ControllerError, match="NaN or infinite"):
        controller.compute(dynamics, inputs_of(values))
    assert np.isfinite(controller.compute(dynamics, inputs_of(good)).torques_nm).all()


def test_swing_target_may_be_given_as_sequences(model, controller):
    """A swing target whose position, rotation and velocity are lists gives the torques of the
    same values as arrays (no numba typing of Python lists)."""
    import warnings

    dynamics = perturbed_dynamics(model, 3)
    position = dynamics.feet["right"].position_in_world_m + np.array([0.02, 0.0, 0.05])
    weight = np.array([0.0, 0.0, weight_n(model)])

    def torques(swing: SwingFootTarget) -> np.ndarray:
        inputs = make_inputs(
            model, weight, np.zeros(3), RespectedMomentum.ANGULAR, ("left",), swing
        )
        return controller.compute(dynamics, inputs).torques_nm

    as_arrays = torques(SwingFootTarget("right", position, np.eye(3), np.zeros(6)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numba's reflected-list deprecation would raise
        rotation: Any = np.eye(3).tolist()  # sequences on purpose, not the annotated arrays
        velocity: Any = [0.0] * 6
        as_lists = torques(SwingFootTarget("right", position.tolist(), rotation, velocity))
    np.testing.assert_array_equal(as_lists, as_arrays)


def test_default_config_is_used_when_none_given(model):
    assert MomentumController(model).config == MomentumControllerConfig()


def test_finiteness_check_of_kernel_made_arrays_is_compiled(monkeypatch):
    """Inputs built by numba kernels (float64 arrays whose dtype is equal to, not the same object
    as, np.dtype(float)) take the compiled finiteness test, and a NaN among them is caught."""
    import numba

    from reactive_stepping.control import momentum_controller as module

    if not module._USE_KERNELS:
        pytest.skip("compiled kernels disabled")
    made = numba.njit(lambda n: np.zeros(n))(3)
    calls = []
    compiled = module.k_all_finite

    def spy(arrays):
        calls.append(len(arrays))
        return compiled(arrays)

    monkeypatch.setattr(module, "k_all_finite", spy)
    assert module._all_finite([made, made.copy()])
    bad = made.copy()
    bad[1] = np.nan
    assert not module._all_finite([made, bad])
    assert calls == [2, 2]


def test_upper_body_accelerations_may_be_any_sequence(model, controller):
    """θ̈_d^u given as a list gives the torques of the same values as an array."""
    dynamics = perturbed_dynamics(model, 7)
    upper = np.linspace(-0.5, 0.5, len(model.description.upper_body_joints))
    weight = np.array([0.0, 0.0, weight_n(model)])
    as_array = make_inputs(model, weight, np.zeros(3), RespectedMomentum.LINEAR, upper=upper)
    as_list = make_inputs(
        model, weight, np.zeros(3), RespectedMomentum.LINEAR, upper=upper.tolist()
    )
    first = controller.compute(dynamics, as_array).torques_nm
    np.testing.assert_array_equal(controller.compute(dynamics, as_list).torques_nm, first)
