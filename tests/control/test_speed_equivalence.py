"""The optimised controller computes what the straightforward one does (docs/performance.md).

Each optimised part is checked, with no simulator, against a reference kept here that follows
the math of DESIGN.md §3 directly (dense selection matrices, explicit loops over feet, corners
and edges, SciPy's NNLS, a dense KKT solve with SciPy):

- stage 1 (contact wrenches): ḣ_a and each foot's wrench and CoP, cold and warm-started, to
  1e-8 relative (the warm-started dual path and the NNLS reach the same unique optimum);
- stage 2 (joint accelerations): H, g, C, d and v̇, on the same stage-1 wrenches;
- stage 3 and the whole momentum controller (with the soft-momentum refit);
- the dynamics snapshot, the state conversion and the support polygon.

States: the standing configuration with random joint, base and velocity offsets; double and
single support, both respected momenta, with and without a swing target, admissible and
inadmissible momentum rates.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg
from scipy.optimize import nnls
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from reactive_stepping.control import contact_wrench as contact_wrench_module
from reactive_stepping.control import inverse_dynamics as inverse_dynamics_module
from reactive_stepping.control import joint_accelerations as joint_accelerations_module
from reactive_stepping.control import kernels as kernels_module
from reactive_stepping.control import momentum_controller as momentum_controller_module
from reactive_stepping.control import support_polygon as support_polygon_module
from reactive_stepping.control.config import MomentumControllerConfig
from reactive_stepping.control.contact_wrench import (
    LEXICOGRAPHIC_WEIGHT,
    ContactWrenchSolution,
    ContactWrenchWarmStart,
    build_and_solve_contact_wrench,
    build_contact_wrench_problem,
    friction_pyramid_edges,
    respected_weights,
    solve_contact_wrench,
)
from reactive_stepping.control.inputs import MomentumInputs, RespectedMomentum, SwingFootTarget
from reactive_stepping.control.inverse_dynamics import inverse_dynamics
from reactive_stepping.control.joint_accelerations import (
    KKT_DUAL_REGULARIZATION,
    JointAccelerationTasks,
    solve_joint_accelerations,
)
from reactive_stepping.control.momentum_controller import MomentumController
from reactive_stepping.control.support_polygon import SupportPolygon
from reactive_stepping.errors import InvalidInputError
from reactive_stepping.model import DynamicsSnapshot, RobotModel, load_robot
from reactive_stepping.model.state import (
    FootSensing,
    RobotState,
    checked_to_pinocchio,
    to_pinocchio,
)

N_STATES = 20
TOLERANCE = 1e-8  # relative
GRAVITY = np.array([0.0, 0.0, -9.81])
BOTH_FEET = ("left", "right")
#: Stage-2 rows soft while stepping (k̇_x, k̇_y), as the stepping controller configures them.
SOFT_PITCH_ROLL = (0.0, 0.0, 0.0, 1.0, 1.0, 0.0)


@pytest.fixture(scope="module")
def model() -> RobotModel:
    return RobotModel(load_robot("paper_humanoid"))


def random_state(model: RobotModel, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(q, v): the standing configuration with random joint, base and velocity offsets."""
    rng = np.random.default_rng(seed)
    q = model.standing_configuration()
    lower, upper = model.joint_position_limits_rad
    q[7:] = np.clip(q[7:] + rng.uniform(-0.08, 0.08, q.size - 7), lower, upper)
    q[:3] += rng.uniform(-0.02, 0.02, 3)
    q[3:7] = Rotation.from_rotvec(rng.uniform(-0.05, 0.05, 3)).as_quat()  # (x, y, z, w)
    return q, rng.normal(0.0, 0.4, model.nv)


def random_inputs(
    model: RobotModel, dynamics: DynamicsSnapshot, seed: int
) -> Iterator[tuple[str, MomentumInputs]]:
    """Double and single support, both respected momenta, with and without a swing target,
    admissible (small) and inadmissible (large pitch/roll) momentum rates."""
    rng = np.random.default_rng(1000 + seed)
    n_upper = len(model.description.upper_body_joints)
    upper = rng.normal(0.0, 2.0, n_upper)
    small_l, small_k = rng.normal(0.0, 5.0, 3), rng.normal(0.0, 0.5, 3)
    large_k = np.array([30.0, 150.0, 20.0]) * rng.choice([-1.0, 1.0], 3)
    for support in (BOTH_FEET, ("left",), ("right",)):
        swings: list[SwingFootTarget | None] = [None]
        if len(support) == 1:
            foot = "right" if support == ("left",) else "left"
            kin = dynamics.feet[foot]
            swings.append(
                SwingFootTarget(
                    foot=foot,
                    position_in_world_m=kin.position_in_world_m + rng.normal(0.0, 0.05, 3),
                    rotation_in_world=np.eye(3),
                    velocity_in_world=rng.normal(0.0, 0.3, 6),
                )
            )
        for swing in swings:
            for respected in RespectedMomentum:
                for label, angular in (("admissible", small_k), ("inadmissible", large_k)):
                    yield (
                        f"{support}, swing={swing is not None}, {respected.value}, {label}",
                        MomentumInputs(
                            linear_momentum_rate_n=small_l,
                            angular_momentum_rate_nm=angular,
                            upper_body_accelerations_radps2=upper,
                            support_feet=support,
                            swing=swing,
                            respected=respected,
                        ),
                    )


def relative(actual: np.ndarray, expected: np.ndarray, scale: float | None = None) -> float:
    reference = float(np.linalg.norm(expected)) if scale is None else scale
    return float(np.linalg.norm(np.asarray(actual) - expected)) / max(reference, 1e-300)


# ------------------------------------------------------------------- reference stage 1
@dataclasses.dataclass
class ReferenceContact:
    admissible_momentum_rate: np.ndarray
    wrenches: dict[str, np.ndarray]
    cops: dict[str, np.ndarray]


def reference_contact(
    model: RobotModel,
    dynamics: DynamicsSnapshot,
    momentum_rate: np.ndarray,
    inputs: MomentumInputs,
    config: MomentumControllerConfig,
) -> ReferenceContact:
    """Stage 1 as DESIGN.md §3.1 states it: one column per (foot, corner, edge), two NNLS."""
    description = model.description
    mu = description.friction_coefficient * config.friction_margin
    edges_in_sole = friction_pyramid_edges(mu, config.friction_basis_per_corner)
    com = dynamics.com_position_in_world_m
    columns, rho0, owners = [], [], []
    for name in inputs.support_feet:
        foot = description.foot(name)
        kin = dynamics.feet[name]
        a = foot.sole_half_length_m - config.cop_margin_m
        b = foot.sole_half_width_m - config.cop_margin_m
        for corner_in_sole in ([a, b, 0.0], [-a, b, 0.0], [-a, -b, 0.0], [a, -b, 0.0]):
            corner = kin.position_in_world_m + kin.rotation_in_world @ np.array(corner_in_sole)
            for edge_in_sole in edges_in_sole:
                edge = kin.rotation_in_world @ edge_in_sole
                columns.append(np.concatenate([edge, np.cross(corner - com, edge)]))
                n_columns = 4 * len(edges_in_sole)
                rho0.append(config.min_normal_force_n / n_columns / edge[2])
                owners.append((name, corner, edge))
    gravity_wrench = np.concatenate([dynamics.mass_kg * GRAVITY, np.zeros(3)])
    if not columns:
        return ReferenceContact(gravity_wrench, {}, {})
    basis = np.array(columns).T
    rho_min = np.array(rho0)
    target = momentum_rate - gravity_wrench - basis @ rho_min
    w = respected_weights(inputs.respected, config.respected_weight)
    n = basis.shape[1]
    first, _ = nnls(w[:, None] * basis, w * target, maxiter=50 * n)
    best = basis @ first
    k = LEXICOGRAPHIC_WEIGHT
    stacked = np.vstack([k * basis, np.sqrt(config.force_regularization) * np.eye(n)])
    spread, _ = nnls(stacked, np.concatenate([k * best, np.zeros(n)]), maxiter=50 * n)
    rho = spread + rho_min
    wrenches: dict[str, np.ndarray] = {}
    cops: dict[str, np.ndarray] = {}
    for name in inputs.support_feet:
        origin = dynamics.feet[name].position_in_world_m
        force, torque, fz, moment = np.zeros(3), np.zeros(3), 0.0, np.zeros(3)
        for weight, (owner, corner, edge) in zip(rho, owners, strict=True):
            if owner == name:
                force += weight * edge
                torque += np.cross(corner - origin, weight * edge)
                fz += weight * edge[2]
                moment += corner * weight * edge[2]
        wrenches[name] = np.concatenate([force, torque])
        cops[name] = moment / fz
    return ReferenceContact(basis @ rho + gravity_wrench, wrenches, cops)


def assert_contact_matches(
    label: str, solution: ContactWrenchSolution, reference: ReferenceContact, weight_n: float
) -> dict[str, float]:
    # ḣ_a relative to the contact wrench it is made of (ḣ_a itself may be near zero).
    contact = reference.admissible_momentum_rate - np.array([0.0, 0.0, -weight_n, 0, 0, 0])
    errors = {
        "ha": relative(
            solution.admissible_momentum_rate,
            reference.admissible_momentum_rate,
            max(float(np.linalg.norm(contact)), weight_n),
        ),
    }
    assert set(solution.reactions) == set(reference.wrenches), label
    for name, wrench in reference.wrenches.items():
        reaction = solution.reactions[name]
        errors[f"wrench {name}"] = relative(reaction.wrench, wrench)
        errors[f"cop {name}"] = relative(reaction.cop_in_world_m, reference.cops[name], 1.0)
        np.testing.assert_allclose(
            reaction.corner_forces_in_world_n.sum(axis=0), reaction.force_in_world_n, atol=1e-9
        )
    worst = max(errors, key=lambda k: errors[k])
    assert errors[worst] <= TOLERANCE, f"{label}: {worst} differs by {errors[worst]:.2e}"
    return errors


def test_stage1_matches_the_reference_nnls(model: RobotModel) -> None:
    config = MomentumControllerConfig()
    weight_n = model.mass_kg * 9.81
    warm: dict[tuple[str, ...], ContactWrenchWarmStart] = {}
    worst = 0.0
    paths = {"admissible": 0, "inadmissible": 0}
    for seed in range(N_STATES):
        dynamics = model.compute(*random_state(model, seed))
        for label, inputs in random_inputs(model, dynamics, seed):
            problem = build_contact_wrench_problem(model.description, dynamics, inputs, config)
            reference = reference_contact(model, dynamics, inputs.momentum_rate, inputs, config)
            cold = solve_contact_wrench(problem)
            assert_contact_matches(f"seed {seed}, {label}, cold", cold, reference, weight_n)
            # Warm-started across states and inputs, as the controller does tick after tick.
            start = warm.setdefault(inputs.support_feet, ContactWrenchWarmStart())
            solution = solve_contact_wrench(problem, start)
            errors = assert_contact_matches(
                f"seed {seed}, {label}, warm", solution, reference, weight_n
            )
            worst = max(worst, *errors.values())
            paths["admissible" if start.admissible else "inadmissible"] += 1
    # Both solver paths were exercised.
    assert paths["admissible"] > 0 and paths["inadmissible"] > 0, paths
    print(f"stage 1: worst relative difference {worst:.2e} over {sum(paths.values())} solves")


def test_stage1_in_one_call_is_build_then_solve(model: RobotModel) -> None:
    """The controller's one-call stage 1 gives the very numbers of build + solve, warm start
    included, tick after tick (both paths: the dual fast path and the NNLS)."""
    config = MomentumControllerConfig()
    one_call: dict[tuple[str, ...], ContactWrenchWarmStart] = {}
    two_calls: dict[tuple[str, ...], ContactWrenchWarmStart] = {}
    for seed in range(N_STATES):
        dynamics = model.compute(*random_state(model, seed))
        for label, inputs in random_inputs(model, dynamics, seed):
            feet = inputs.support_feet
            start_a = one_call.setdefault(feet, ContactWrenchWarmStart())
            start_b = two_calls.setdefault(feet, ContactWrenchWarmStart())
            problem_a, a = build_and_solve_contact_wrench(
                model.description, dynamics, inputs, config, start_a
            )
            problem_b = build_contact_wrench_problem(model.description, dynamics, inputs, config)
            b = solve_contact_wrench(problem_b, start_b)
            where = f"seed {seed}, {label}"
            assert np.array_equal(problem_a.basis, problem_b.basis), where
            assert np.array_equal(problem_a.target, problem_b.target), where
            assert np.array_equal(a.weights, b.weights), where
            assert np.array_equal(a.admissible_momentum_rate, b.admissible_momentum_rate), where
            for name in feet:
                assert np.array_equal(a.reactions[name].wrench, b.reactions[name].wrench), where
                cop_a, cop_b = a.reactions[name].cop_in_world_m, b.reactions[name].cop_in_world_m
                assert np.array_equal(cop_a, cop_b), where
            assert start_a.admissible == start_b.admissible, where
            assert start_a.free is not None and start_b.free is not None
            assert np.array_equal(start_a.free, start_b.free), where


def test_stage1_kernel_gives_way_to_scipy_when_its_nnls_does_not_settle(
    model: RobotModel,
) -> None:
    """A kernel result saying "did not settle" is replaced by the long way's (SciPy's NNLS)."""
    config = MomentumControllerConfig()
    dynamics = model.compute(*random_state(model, 2))
    _, inputs = next(random_inputs(model, dynamics, 2))
    problem = build_contact_wrench_problem(model.description, dynamics, inputs, config)
    delta = problem.regularization / LEXICOGRAPHIC_WEIGHT**2
    reference_start = ContactWrenchWarmStart()
    reference_start.match(problem.feet, problem.basis.shape[1])
    expected = contact_wrench_module._solve_with_kernels(
        problem, reference_start, problem.target, delta
    )
    start = ContactWrenchWarmStart()
    start.match(problem.feet, problem.basis.shape[1])
    not_settled = (kernels_module.NEEDS_SCIPY,) + (None,) * 10
    solution = contact_wrench_module._finish_solve(
        problem, start, problem.target, delta, not_settled
    )
    assert np.array_equal(solution.weights, expected.weights)


def test_stage1_warm_start_follows_a_slowly_moving_state(model: RobotModel) -> None:
    """Tick-to-tick: the warm start's free set carries over; results still match the NNLS."""
    config = MomentumControllerConfig()
    weight_n = model.mass_kg * 9.81
    q0, v0 = random_state(model, 7)
    q1, v1 = random_state(model, 8)
    start = ContactWrenchWarmStart()
    for s in np.linspace(0.0, 1.0, 25):
        q = q0 + s * (q1 - q0)
        q[3:7] /= np.linalg.norm(q[3:7])
        dynamics = model.compute(q, v0 + s * (v1 - v0))
        inputs = MomentumInputs(
            linear_momentum_rate_n=np.array([5.0, -3.0, 2.0]) * (1.0 + s),
            angular_momentum_rate_nm=np.array([0.5, 0.3, -0.2]) + s * np.array([0.0, 60.0, 0.0]),
            upper_body_accelerations_radps2=np.zeros(len(model.description.upper_body_joints)),
            support_feet=BOTH_FEET,
            swing=None,
            respected=RespectedMomentum.ANGULAR,
        )
        problem = build_contact_wrench_problem(model.description, dynamics, inputs, config)
        reference = reference_contact(model, dynamics, inputs.momentum_rate, inputs, config)
        solution = solve_contact_wrench(problem, start)
        assert_contact_matches(f"s={s:.2f}", solution, reference, weight_n)


def test_flight_has_gravity_only(model: RobotModel) -> None:
    config = MomentumControllerConfig()
    dynamics = model.compute(*random_state(model, 0))
    inputs = MomentumInputs(
        np.zeros(3), np.zeros(3), np.zeros(21), (), None, RespectedMomentum.LINEAR
    )
    solution = solve_contact_wrench(
        build_contact_wrench_problem(model.description, dynamics, inputs, config),
        ContactWrenchWarmStart(),
    )
    np.testing.assert_array_equal(
        solution.admissible_momentum_rate, [0.0, 0.0, -9.81 * dynamics.mass_kg, 0.0, 0.0, 0.0]
    )
    assert solution.reactions == {} and solution.cop_in_world_m is None


# ------------------------------------------------------------------- reference stage 2
def reference_stage2(
    model: RobotModel,
    dynamics: DynamicsSnapshot,
    inputs: MomentumInputs,
    admissible: np.ndarray,
    config: MomentumControllerConfig,
    contact_force: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """H, g, C, d of DESIGN.md §3.2 with one dense (rows, targets, weight) block per task."""
    nv = model.nv
    v = dynamics.v
    blocks: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    if inputs.swing is not None:
        kin = dynamics.feet[inputs.swing.foot]
        pos = config.swing_kp * (inputs.swing.position_in_world_m - kin.position_in_world_m)
        pos += config.swing_kd * (inputs.swing.velocity_in_world[:3] - kin.velocity_in_world[:3])
        rot_err = pin.log3(inputs.swing.rotation_in_world @ kin.rotation_in_world.T)
        ang = config.swing_rotation_kp * rot_err + config.swing_rotation_kd * (
            inputs.swing.velocity_in_world[3:] - kin.velocity_in_world[3:]
        )
        for part, limit in (
            (pos, config.swing_max_acceleration_mps2),
            (ang, config.swing_max_angular_acceleration_radps2),
        ):
            norm = np.linalg.norm(part)
            if norm > limit:
                part *= limit / norm
        a_sw = np.concatenate([pos, ang])
        blocks.append((kin.jacobian, a_sw - kin.bias_acceleration, np.full(6, config.swing_weight)))
    rot = dynamics.base_rotation_in_world
    heading = np.sum([k.rotation_in_world[:, 0] for k in dynamics.feet.values()], axis=0)
    yaw = np.arctan2(heading[1], heading[0])
    desired = Rotation.from_euler("z", yaw).as_matrix()
    alpha = config.pelvis_kp * pin.log3(desired @ rot.T) - config.pelvis_kd * (rot @ v[3:6])
    pelvis = np.zeros((3, nv))
    pelvis[:, 3:6] = np.eye(3)
    blocks.append((pelvis, rot.T @ alpha, np.full(3, config.pelvis_weight)))
    indices = model.velocity_indices(model.description.upper_body_joints)
    upper = np.zeros((indices.size, nv))
    upper[np.arange(indices.size), indices] = 1.0
    blocks.append(
        (
            upper,
            inputs.upper_body_accelerations_radps2,
            np.full(indices.size, config.upper_body_weight),
        )
    )
    posture = np.zeros((nv - 6, nv))
    posture[:, 6:] = np.eye(nv - 6)
    blocks.append(
        (
            posture,
            config.posture_kp * (model.default_joint_positions() - dynamics.q[7:])
            - config.posture_kd * v[6:],
            np.full(nv - 6, config.posture_weight),
        )
    )
    scale = 1.0 / model.torque_limits_nm
    blocks.append(
        (
            scale[:, None] * dynamics.mass_matrix[6:],
            scale * (contact_force[6:] - dynamics.nonlinear_effects[6:]),
            np.full(nv - 6, config.torque_weight),
        )
    )
    soft_weights = np.asarray(
        config.momentum_weights_linear_respected
        if inputs.respected is RespectedMomentum.LINEAR
        else config.momentum_weights_angular_respected
    )
    rhs = admissible - dynamics.centroidal_bias
    soft = soft_weights > 0.0
    blocks.append((dynamics.centroidal_matrix[soft], rhs[soft], soft_weights[soft]))
    hessian = 2.0 * config.acceleration_regularization * np.eye(nv)
    gradient = np.zeros(nv)
    for a, b, w in blocks:
        hessian += 2.0 * a.T @ (w[:, None] * a)
        gradient += 2.0 * a.T @ (w * b)
    rows = [dynamics.feet[f].jacobian for f in inputs.support_feet]
    rows.append(dynamics.centroidal_matrix[~soft])
    targets = [-dynamics.feet[f].bias_acceleration for f in inputs.support_feet]
    targets.append(rhs[~soft])
    return hessian, gradient, np.vstack(rows), np.concatenate(targets)


def reference_kkt(
    hessian: np.ndarray, gradient: np.ndarray, matrix: np.ndarray, vector: np.ndarray
) -> np.ndarray:
    nv, nc = hessian.shape[0], matrix.shape[0]
    kkt = np.block([[hessian, matrix.T], [matrix, -KKT_DUAL_REGULARIZATION * np.eye(nc)]])
    return scipy.linalg.solve(kkt, np.concatenate([gradient, vector]))[:nv]


@pytest.mark.parametrize("soft", [False, True], ids=["all-hard", "soft-pitch-roll"])
def test_stage2_matches_the_dense_reference(model: RobotModel, soft: bool) -> None:
    config = MomentumControllerConfig()
    if soft:
        config = dataclasses.replace(
            config,
            momentum_weights_linear_respected=SOFT_PITCH_ROLL,
            momentum_weights_angular_respected=SOFT_PITCH_ROLL,
        )
    tasks = JointAccelerationTasks(model)
    worst = {"H": 0.0, "g": 0.0, "vdot": 0.0, "vdot vs own KKT": 0.0}
    for seed in range(N_STATES):
        dynamics = model.compute(*random_state(model, seed))
        for label, inputs in random_inputs(model, dynamics, seed):
            problem = build_contact_wrench_problem(model.description, dynamics, inputs, config)
            contact = solve_contact_wrench(problem)
            force = np.zeros(model.nv)
            for name, reaction in contact.reactions.items():
                force += dynamics.feet[name].jacobian.T @ reaction.wrench
            built = tasks.build(dynamics, inputs, contact.admissible_momentum_rate, config, force)
            h, g, c, d = reference_stage2(
                model, dynamics, inputs, contact.admissible_momentum_rate, config, force
            )
            errors = {
                "H": relative(built.hessian, h),
                "g": relative(built.gradient, g),
                "C": relative(built.constraint_matrix, c),
                "d": relative(built.constraint_vector, d),
            }
            vdot = solve_joint_accelerations(built)
            # The one-call path the controller uses computes the very same numbers.
            fused = tasks.solve(dynamics, inputs, contact.admissible_momentum_rate, config, force)
            assert np.array_equal(fused, vdot), f"seed {seed}, {label}: solve != build + solve"
            expected = reference_kkt(h, g, c, d)
            errors["vdot"] = relative(vdot, expected)
            # The LAPACK path against SciPy's solver on the very same system.
            errors["vdot vs own KKT"] = relative(
                vdot,
                reference_kkt(
                    built.hessian,
                    built.gradient,
                    built.constraint_matrix,
                    built.constraint_vector,
                ),
            )
            for key, value in errors.items():
                assert value <= (1e-12 if key in "HgCd" else TOLERANCE), (
                    f"seed {seed}, {label}: {key} differs by {value:.2e}"
                )
                if key in worst:
                    worst[key] = max(worst[key], value)
    print(f"stage 2 ({'soft' if soft else 'hard'}): worst relative differences {worst}")


def test_kkt_without_torque_term_matches(model: RobotModel) -> None:
    """A configuration without the torque term (diagonal-only H) still solves the same."""
    config = dataclasses.replace(MomentumControllerConfig(), torque_weight=0.0)
    tasks = JointAccelerationTasks(model)
    dynamics = model.compute(*random_state(model, 3))
    _, inputs = next(random_inputs(model, dynamics, 3))
    admissible = inputs.momentum_rate
    built = tasks.build(dynamics, inputs, admissible, config, np.zeros(model.nv))
    h, g, c, d = reference_stage2(model, dynamics, inputs, admissible, config, np.zeros(model.nv))
    assert relative(built.hessian, h) <= 1e-12 and relative(built.gradient, g) <= 1e-12
    assert relative(solve_joint_accelerations(built), reference_kkt(h, g, c, d)) <= TOLERANCE


# ------------------------------------------------------------ stage 3, whole controller
def test_stage3_and_controller_match_the_reference_pipeline(model: RobotModel) -> None:
    """MomentumController (warm-started, refit with soft rows) against stages 1-3 written out."""
    worst = 0.0
    for soft in (False, True):
        config = MomentumControllerConfig()
        if soft:
            config = dataclasses.replace(config, momentum_weights_angular_respected=SOFT_PITCH_ROLL)
        controller = MomentumController(model, config)
        for seed in range(N_STATES // 2):
            dynamics = model.compute(*random_state(model, seed))
            for label, inputs in random_inputs(model, dynamics, seed):
                result = controller.compute(dynamics, inputs)
                if result.fallback:
                    continue
                contact = reference_contact(model, dynamics, inputs.momentum_rate, inputs, config)
                force = np.zeros(model.nv)
                for name, wrench in contact.wrenches.items():
                    force += dynamics.feet[name].jacobian.T @ wrench
                h, g, c, d = reference_stage2(
                    model, dynamics, inputs, contact.admissible_momentum_rate, config, force
                )
                vdot = reference_kkt(h, g, c, d)
                soft_rows = np.asarray(config.momentum_weights_angular_respected) > 0.0
                if inputs.respected is RespectedMomentum.ANGULAR and soft_rows.any():
                    produced = dynamics.centroidal_matrix @ vdot + dynamics.centroidal_bias
                    refit = reference_contact(model, dynamics, produced, inputs, config)
                    force = np.zeros(model.nv)
                    for name, wrench in refit.wrenches.items():
                        force += dynamics.feet[name].jacobian.T @ wrench
                generalized = dynamics.mass_matrix @ vdot + dynamics.nonlinear_effects - force
                limits = model.torque_limits_nm
                torques = np.clip(generalized[6:], -limits, limits)
                scale = float(np.linalg.norm(limits))
                error = max(
                    relative(
                        result.joint_accelerations, vdot, max(float(np.linalg.norm(vdot)), 1.0)
                    ),
                    relative(result.torques_nm, torques, scale),
                    relative(result.inverse_dynamics.unclipped_torques_nm, generalized[6:], scale),
                )
                assert error <= TOLERANCE, f"soft={soft}, seed {seed}, {label}: {error:.2e}"
                assert result.inverse_dynamics.base_residual == pytest.approx(
                    np.linalg.norm(generalized[:6]), abs=1e-6
                )
                # The public stage-3 function with the reactions gives the same torques.
                same = inverse_dynamics(
                    dynamics, result.joint_accelerations, result.contact.reactions, limits
                )
                if not soft:
                    np.testing.assert_allclose(same.torques_nm, result.torques_nm, atol=1e-9)
                worst = max(worst, error)
    print(f"controller: worst relative difference {worst:.2e}")


# ----------------------------------------------------------------- dynamics and state
def reference_snapshot(model: RobotModel, q: np.ndarray, v: np.ndarray) -> dict[str, np.ndarray]:
    pmodel = model.pinocchio_model
    data = pmodel.createData()
    pin.computeAllTerms(pmodel, data, q, v)
    mass = np.triu(data.M) + np.triu(data.M, 1).T
    bias = pin.computeCentroidalMomentumTimeVariation(pmodel, data, q, v, np.zeros(model.nv))
    out = {
        "M": mass,
        "b": data.nle.copy(),
        "Ag": data.Ag.copy(),
        "dAg v": bias.vector.copy(),
        "com": data.com[0].copy(),
    }
    for foot in model.description.feet:
        fid = pmodel.getFrameId(foot.sole_site)
        frame = pin.LOCAL_WORLD_ALIGNED
        out[f"J {foot.name}"] = pin.getFrameJacobian(pmodel, data, fid, frame)
        out[f"dJ v {foot.name}"] = pin.getFrameClassicalAcceleration(
            pmodel, data, fid, frame
        ).vector.copy()
    return out


def test_dynamics_snapshot_matches_the_two_pass_reference(model: RobotModel) -> None:
    for seed in range(N_STATES):
        q, v = random_state(model, seed)
        snapshot = model.compute(q, v)
        expected = reference_snapshot(model, q, v)
        actual = {
            "M": snapshot.mass_matrix,
            "b": snapshot.nonlinear_effects,
            "Ag": snapshot.centroidal_matrix,
            "dAg v": snapshot.centroidal_bias,
            "com": snapshot.com_position_in_world_m,
        }
        for foot, kin in snapshot.feet.items():
            actual[f"J {foot}"] = kin.jacobian
            actual[f"dJ v {foot}"] = kin.bias_acceleration
        for key, value in expected.items():
            assert relative(actual[key], value) <= 1e-12, f"seed {seed}: {key}"
        # The snapshot owns its arrays: the next computation leaves it untouched.
        kept = {key: np.array(value) for key, value in actual.items()}
        model.compute(*random_state(model, seed + 100))
        for key, value in kept.items():
            np.testing.assert_array_equal(actual[key], value, err_msg=key)


def test_state_conversion_and_finiteness() -> None:
    rng = np.random.default_rng(5)
    quat = rng.normal(size=4)
    state = RobotState(
        time_s=0.1,
        base_position_in_world_m=rng.normal(size=3),
        base_orientation_xyzw=quat,
        base_linear_velocity_in_world_mps=rng.normal(size=3),
        base_angular_velocity_in_base_radps=rng.normal(size=3),
        joint_positions_rad=rng.normal(size=33),
        joint_velocities_radps=rng.normal(size=33),
        feet={"left": FootSensing(np.zeros(3), np.zeros(3))},
    )
    q, v = to_pinocchio(state)
    unit = quat / np.linalg.norm(quat)
    rotation = Rotation.from_quat(unit).as_matrix()
    np.testing.assert_allclose(q[3:7], unit, atol=1e-15)
    np.testing.assert_allclose(
        v[:3], rotation.T @ state.base_linear_velocity_in_world_mps, atol=1e-14
    )
    assert state.is_finite()
    for field in ("joint_velocities_radps", "base_orientation_xyzw"):
        for bad in (np.nan, np.inf):
            values = getattr(state, field).copy()
            values[1] = bad
            assert not dataclasses.replace(state, **{field: values}).is_finite()
    assert not dataclasses.replace(state, time_s=float("nan")).is_finite()
    with pytest.raises(InvalidInputError, match="non-zero quaternion"):
        to_pinocchio(dataclasses.replace(state, base_orientation_xyzw=np.zeros(4)))


# --------------------------------------------------------------------- support polygon
def qhull_polygon(points: np.ndarray) -> np.ndarray:
    pts = points[:, :2]
    return pts[ConvexHull(pts).vertices]


def test_support_polygon_matches_qhull() -> None:
    rng = np.random.default_rng(11)
    sole = np.array([[0.11, 0.055], [-0.11, 0.055], [-0.11, -0.055], [0.11, -0.055]])
    offset = np.array([0.0, 0.09])
    sets = [np.vstack([sole + offset, sole - offset])]  # aligned feet: collinear corners
    for _ in range(300):
        feet = []
        for side in (1.0, -1.0):
            yaw = rng.uniform(-0.4, 0.4)
            rot = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
            feet.append(sole @ rot.T + [rng.uniform(-0.3, 0.3), side * rng.uniform(0.0, 0.25)])
        sets.append(np.vstack(feet) if rng.random() < 0.7 else feet[0])
    sets += [rng.normal(size=(int(rng.integers(3, 40)), 2)) for _ in range(100)]
    for points in sets:
        polygon = SupportPolygon.from_points(points)
        expected = qhull_polygon(points)
        # Same vertices, counter-clockwise, up to the starting vertex.
        assert polygon.vertices.shape == expected.shape
        start = int(np.argmin(np.linalg.norm(expected - polygon.vertices[0], axis=1)))
        np.testing.assert_allclose(np.roll(expected, -start, axis=0), polygon.vertices, atol=1e-15)
        # Area centroid and signed distances as the vectorised formulas give them.
        w = np.roll(expected, -1, axis=0)
        cross = expected[:, 0] * w[:, 1] - w[:, 0] * expected[:, 1]
        centroid = ((expected + w) * cross[:, None]).sum(axis=0) / (3.0 * cross.sum())
        np.testing.assert_allclose(polygon.centroid, centroid, atol=1e-12)
        for point in points.mean(axis=0) + rng.normal(0.0, 0.2, (5, 2)):
            edge = w - expected
            rel = point - expected
            outward = rel[:, 0] * edge[:, 1] - rel[:, 1] * edge[:, 0]
            t = np.clip((rel * edge).sum(axis=1) / (edge**2).sum(axis=1), 0.0, 1.0)
            distance = np.min(np.linalg.norm(rel - t[:, None] * edge, axis=1))
            signed = distance if np.any(outward > 0.0) else -distance
            assert polygon.signed_distance(point) == pytest.approx(signed, abs=1e-12)


# ------------------------------------------------------------ compiled kernels (numba)
KERNEL_MODULES = (
    contact_wrench_module,
    joint_accelerations_module,
    inverse_dynamics_module,
    support_polygon_module,
)


@pytest.fixture
def numpy_path(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """Run stages 1-3 on their NumPy implementation (the compiled kernels turned off)."""
    for module in KERNEL_MODULES:
        monkeypatch.setattr(module, "_USE_KERNELS", False)
    yield


def run_stages(
    model: RobotModel, config: MomentumControllerConfig, seeds: range
) -> list[tuple[str, ContactWrenchSolution, ContactWrenchSolution, dict[str, np.ndarray]]]:
    """Per state and input: stage 1 cold and warm, then stage 2's H, g, C, d, v̇ and stage 3's τ."""
    tasks = JointAccelerationTasks(model)
    warm: dict[tuple[str, ...], ContactWrenchWarmStart] = {}
    out = []
    for seed in seeds:
        dynamics = model.compute(*random_state(model, seed))
        for label, inputs in random_inputs(model, dynamics, seed):
            problem = build_contact_wrench_problem(model.description, dynamics, inputs, config)
            cold = solve_contact_wrench(problem)
            start = warm.setdefault(inputs.support_feet, ContactWrenchWarmStart())
            solution = solve_contact_wrench(problem, start)
            force = np.zeros(model.nv)
            for name, reaction in solution.reactions.items():
                force += dynamics.feet[name].jacobian.T @ reaction.wrench
            built = tasks.build(dynamics, inputs, solution.admissible_momentum_rate, config, force)
            vdot = solve_joint_accelerations(built)
            torques = inverse_dynamics(
                dynamics, vdot, solution.reactions, model.torque_limits_nm
            ).torques_nm
            arrays = {
                "H": built.hessian,
                "g": built.gradient,
                "C": built.constraint_matrix,
                "d": built.constraint_vector,
                "vdot": vdot,
                "tau": torques,
            }
            out.append((f"seed {seed}, {label}", cold, solution, arrays))
    return out


def test_compiled_kernels_match_the_numpy_path(
    model: RobotModel, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Stages 1-3 compiled (the default) and in NumPy compute the same, cold and warm."""
    if not all(module._USE_KERNELS for module in KERNEL_MODULES):
        pytest.skip("compiled kernels turned off (REACTIVE_STEPPING_JIT=0)")
    config = dataclasses.replace(
        MomentumControllerConfig(), momentum_weights_angular_respected=SOFT_PITCH_ROLL
    )
    compiled = run_stages(model, config, range(8))
    for module in KERNEL_MODULES:
        monkeypatch.setattr(module, "_USE_KERNELS", False)
    plain = run_stages(model, config, range(8))
    weight_n = model.mass_kg * 9.81
    worst: dict[str, float] = {}
    for (label, cold, warm, arrays), (_, cold_np, warm_np, arrays_np) in zip(
        compiled, plain, strict=True
    ):
        for kind, a, b in (("cold", cold, cold_np), ("warm", warm, warm_np)):
            reference = ReferenceContact(
                b.admissible_momentum_rate,
                {n: r.wrench for n, r in b.reactions.items()},
                {n: r.cop_in_world_m for n, r in b.reactions.items()},
            )
            assert_contact_matches(f"{label}, {kind}", a, reference, weight_n)
            if b.cop_in_world_m is not None:
                assert a.cop_in_world_m is not None
                assert relative(a.cop_in_world_m, b.cop_in_world_m, 1.0) <= TOLERANCE
        for key, value in arrays.items():
            error = relative(value, arrays_np[key])
            worst[key] = max(worst.get(key, 0.0), error)
            # H and C do not depend on stage 1's solution; g, d, v̇ and τ do (to its 1e-11).
            limit = 1e-12 if key in ("H", "C") else TOLERANCE
            assert error <= limit, f"{label}: {key} differs by {error:.2e}"
    print(f"compiled vs NumPy: worst relative differences {worst}")


def test_numpy_path_matches_the_reference(model: RobotModel, numpy_path: None) -> None:
    """The NumPy implementation (REACTIVE_STEPPING_JIT=0) also matches the references."""
    test_stage1_matches_the_reference_nnls(model)
    test_stage2_matches_the_dense_reference(model, soft=True)


def test_nnls_kernel_matches_scipy_on_stage1_problems(model: RobotModel) -> None:
    """The compiled Lawson-Hanson NNLS (warm-started) reaches SciPy's optimum on both
    lexicographic steps of stage 1, on the problems stage 1 meets."""
    if not contact_wrench_module._USE_KERNELS:
        pytest.skip("compiled kernels turned off (REACTIVE_STEPPING_JIT=0)")
    config = MomentumControllerConfig()
    nnls_kernel = kernels_module.k_nnls
    worst = 0.0
    settled = 0
    for seed in range(N_STATES):
        dynamics = model.compute(*random_state(model, seed))
        for _, inputs in random_inputs(model, dynamics, seed):
            problem = build_contact_wrench_problem(model.description, dynamics, inputs, config)
            basis, w = problem.basis, problem.weights
            n = basis.shape[1]
            target = problem.target - basis @ problem.minimum_weights
            a1, b1 = w[:, None] * basis, w * target
            a2 = np.vstack(
                [LEXICOGRAPHIC_WEIGHT * basis, np.sqrt(problem.regularization) * np.eye(n)]
            )
            for start in (np.zeros(n, dtype=bool), np.ones(n, dtype=bool)):
                status, x1, _ = nnls_kernel(a1, b1, start, 50 * n)
                expected1, _ = nnls(a1, b1, maxiter=50 * n)
                best = basis @ expected1
                if status:
                    settled += 1
                    # The closest admissible wrench is unique (its weights need not be).
                    worst = max(worst, relative(basis @ x1, best, float(np.linalg.norm(target))))
                b2 = np.concatenate([LEXICOGRAPHIC_WEIGHT * best, np.zeros(n)])
                status, x2, _ = nnls_kernel(a2, b2, start, 50 * n)
                expected2, _ = nnls(a2, b2, maxiter=50 * n)
                if status:
                    settled += 1
                    worst = max(worst, relative(x2, expected2))
    assert settled > 0
    assert worst <= TOLERANCE, f"NNLS kernel differs from SciPy by {worst:.2e}"
    print(f"NNLS kernel: {settled} solves settled, worst relative difference {worst:.2e}")


def _householder_least_squares(
    a: np.ndarray, b: np.ndarray, passive: np.ndarray
) -> tuple[list[float], bool]:
    """k_least_squares' docstring in plain Python floats, column by column: the reference for
    its operation order (a reflection's column sums run down the rows, one column at a time)."""
    m, n = a.shape
    cols = [j for j in range(n) if passive[j]]
    k = len(cols)
    z = [0.0] * n
    if k == 0:
        return z, True
    if k > m:
        return z, False
    q = [[float(a[i, j]) for j in cols] for i in range(m)]
    norms = []
    for j in cols:
        acc = 0.0
        for i in range(m):
            acc += float(a[i, j]) * float(a[i, j])
        norms.append(float(np.sqrt(acc)))
    rhs = [float(x) for x in b]
    for j in range(k):
        acc = 0.0
        for i in range(j, m):
            acc += q[i][j] * q[i][j]
        norm = float(np.sqrt(acc))
        if not norm > 1e-12 * norms[j]:
            return [0.0] * n, False
        alpha = -norm if q[j][j] > 0.0 else norm
        v = [0.0] * m
        for i in range(j, m):
            v[i] = q[i][j]
        v[j] -= alpha
        vv = 0.0
        for i in range(j, m):
            vv += v[i] * v[i]
        if vv > 0.0:
            for col in range(j, k):
                s = 0.0
                for i in range(j, m):
                    s += v[i] * q[i][col]
                s *= 2.0 / vv
                for i in range(j, m):
                    q[i][col] -= s * v[i]
            s = 0.0
            for i in range(j, m):
                s += v[i] * rhs[i]
            s *= 2.0 / vv
            for i in range(j, m):
                rhs[i] -= s * v[i]
        q[j][j] = alpha
    solution = [0.0] * k
    for j in range(k - 1, -1, -1):
        acc = rhs[j]
        for col in range(j + 1, k):
            acc -= q[j][col] * solution[col]
        solution[j] = acc / q[j][j]
    for c, j in enumerate(cols):
        z[j] = solution[c]
    return z, True


def test_least_squares_kernel_is_the_column_by_column_householder() -> None:
    """k_least_squares (its wide reflections run row by row, vectorized) gives the bits of the
    plain column-by-column Householder QR, on stage-1-like sizes, narrow and wide passive sets,
    and rank-deficient ones."""
    if not contact_wrench_module._USE_KERNELS:
        pytest.skip("compiled kernels turned off (REACTIVE_STEPPING_JIT=0)")
    rng = np.random.default_rng(5)
    widths = []
    for trial in range(120):
        m = int(rng.choice([6, 22, 38]))
        n = int(rng.integers(3, 33))
        a = rng.normal(size=(m, n)) * rng.uniform(0.05, 20.0, size=n)
        if trial % 9 == 0:
            a[:, 1] = 3.0 * a[:, 0]  # a dependent pair
        b = rng.normal(size=m)
        passive = rng.random(n) < rng.uniform(0.1, 1.0)
        z, ok = kernels_module.k_least_squares(a, b, passive)
        expected, expected_ok = _householder_least_squares(a, b, passive)
        assert ok == expected_ok
        assert z.tolist() == expected
        widths.append(int(passive.sum()) if ok else 0)
    assert max(widths) >= 16 and min(w for w in widths if w) <= 3  # both loop forms ran


def test_inverse_dynamics_kernel_keeps_nan(model: RobotModel) -> None:
    """A NaN acceleration gives NaN torques (the controller's fallback then takes over),
    as NumPy's clipping does, not a clipped finite value."""
    dynamics = model.compute(*random_state(model, 1))
    vdot = np.full(model.nv, np.nan)
    result = inverse_dynamics(dynamics, vdot, {}, model.torque_limits_nm)
    assert np.isnan(result.torques_nm).all() and result.saturated


def test_support_polygon_of_aligned_soles_with_rounding_noise() -> None:
    """Two level soles side by side whose heel (toe) corners share x up to rounding (1e-17):
    the x order of those corners is then decided by rounding, not by y. The hull must still
    be the outer four corners (the monotone chain drops an outer heel corner as "collinear"
    and returns a wrong, smaller polygon; found in a closed-loop run)."""
    points = np.array(
        [
            (0.09504335341833098, 0.1300000000000001),
            (-0.0949564713526869, 0.13000000000000006),
            (-0.0949564713526869, 0.05000000000000007),
            (0.09504335341833098, 0.050000000000000086),
            (0.09504335341833091, -0.049999999999999996),
            (-0.09495647135268699, -0.05000000000000016),
            (-0.09495647135268691, -0.13000000000000017),
            (0.09504335341833099, -0.13),
        ]
    )
    rng = np.random.default_rng(5)
    sets = [points]
    sole = np.array([[0.1, 0.04], [-0.1, 0.04], [-0.1, -0.04], [0.1, -0.04]])
    offset = np.array([0.0, 0.09])
    for _ in range(200):
        noise = rng.normal(0.0, 1e-17, (8, 2))
        sets.append(np.vstack([sole + offset, sole - offset]) + noise)
    for candidate in sets:
        polygon = SupportPolygon.from_points(candidate)
        expected = qhull_polygon(candidate)
        assert polygon.vertices.shape == expected.shape == (4, 2)
        start = int(np.argmin(np.linalg.norm(expected - polygon.vertices[0], axis=1)))
        np.testing.assert_allclose(np.roll(expected, -start, axis=0), polygon.vertices, atol=1e-15)
        python_hull = support_polygon_module._drop_collinear(
            support_polygon_module._monotone_chain([(x, y) for x, y in candidate.tolist()])
        )
        np.testing.assert_array_equal(np.array(python_hull), polygon.vertices)


def test_swing_task_kernel_is_the_float_formula(model: RobotModel) -> None:
    """The compiled swing-foot PD (with its clipping) gives the plain-float one's bits."""
    config = MomentumControllerConfig()
    rng = np.random.default_rng(5)
    for seed in range(N_STATES):
        dynamics = model.compute(*random_state(model, seed))
        kin = dynamics.feet["left"]
        swing = SwingFootTarget(
            foot="left",
            position_in_world_m=kin.position_in_world_m + rng.normal(0.0, 0.3, 3),
            rotation_in_world=np.eye(3),
            velocity_in_world=rng.normal(0.0, 1.0, 6),
        )
        expected = np.subtract(
            joint_accelerations_module._swing_acceleration(swing, kin, config),
            kin.bias_acceleration,
        )
        got = kernels_module.k_swing_rhs(
            swing.position_in_world_m,
            kin.position_in_world_m,
            joint_accelerations_module.rotation_error(
                swing.rotation_in_world, kin.rotation_in_world
            ),
            swing.velocity_in_world,
            kin.velocity_in_world,
            kin.bias_acceleration,
            *joint_accelerations_module._swing_gains(config),
        )
        assert np.array_equal(got, expected), f"seed {seed}"


def test_checked_conversion_is_the_check_then_the_conversion() -> None:
    """checked_to_pinocchio == to_pinocchio bit for bit when finite, None when not."""
    rng = np.random.default_rng(9)
    for _ in range(50):
        state = RobotState(
            time_s=0.1,
            base_position_in_world_m=rng.normal(size=3),
            base_orientation_xyzw=rng.normal(size=4),
            base_linear_velocity_in_world_mps=rng.normal(size=3),
            base_angular_velocity_in_base_radps=rng.normal(size=3),
            joint_positions_rad=rng.normal(size=33),
            joint_velocities_radps=rng.normal(size=33),
            feet={},
        )
        checked = checked_to_pinocchio(state)
        assert checked is not None
        for got, expected in zip(checked, to_pinocchio(state), strict=True):
            assert np.array_equal(got, expected)
    for field in (
        "base_position_in_world_m",
        "base_orientation_xyzw",
        "base_linear_velocity_in_world_mps",
        "base_angular_velocity_in_base_radps",
        "joint_positions_rad",
        "joint_velocities_radps",
    ):
        for bad in (np.nan, -np.inf):
            values = getattr(state, field).copy()
            values[-1] = bad
            assert checked_to_pinocchio(dataclasses.replace(state, **{field: values})) is None
    assert checked_to_pinocchio(dataclasses.replace(state, time_s=float("inf"))) is None
    with pytest.raises(InvalidInputError, match="non-zero quaternion"):
        checked_to_pinocchio(dataclasses.replace(state, base_orientation_xyzw=np.zeros(4)))
    # Other array types take the Python path, with the same answer.
    single = dataclasses.replace(
        state, joint_positions_rad=state.joint_positions_rad.astype(np.float32)
    )
    checked = checked_to_pinocchio(single)
    assert checked is not None
    assert np.array_equal(checked[0], to_pinocchio(single)[0])


def test_pelvis_heading_kernel_and_input_check_match_numpy() -> None:
    """The compiled Rᵀ R_d of the pelvis task and the inputs' finiteness test give NumPy's
    answers (bit for bit for the matrix)."""
    rng = np.random.default_rng(13)
    for i in range(200):
        base, left, right = Rotation.random(3, random_state=i).as_matrix()
        got = kernels_module.k_heading_error_matrix(base, (left, right))
        expected = base.T @ joint_accelerations_module.level_heading_rotation([left, right])
        assert np.array_equal(got, expected), i
    values = [rng.normal(size=3), rng.normal(size=3), rng.normal(size=17)]
    assert momentum_controller_module._all_finite(values)
    for k in range(3):
        for bad in (np.nan, np.inf):
            broken = [v.copy() for v in values]
            broken[k][-1] = bad
            assert not momentum_controller_module._all_finite(broken)
    assert momentum_controller_module._all_finite([np.zeros(3), [0.0, 1.0], np.zeros((2, 2))])
