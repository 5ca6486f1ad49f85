"""RobotModel (Pinocchio) against MuJoCo, and against finite differences of itself.

The MuJoCo side goes through the path the closed loop uses: MuJoCo data -> RobotState (as a
simulator reports it) -> ``model.state.to_pinocchio`` -> ``RobotModel.compute``.

Velocity layouts. MuJoCo's free-joint velocity is ``[v_base in world; ω_base in base]``,
Pinocchio's ``[v_base in base; ω_base in base]``; the hinge parts coincide. So
``qvel = T v`` with ``T = diag(R, I, I)`` (R: base -> world), and, because power and kinetic energy
do not depend on coordinates,

- ``M_pin = Tᵀ M_mj T``;
- ``b_pin = Tᵀ (b_mj + M_mj Ṫ v)`` with ``Ṫ v = [R (ω × v_lin_local); 0; 0]`` (MuJoCo's ``qacc``
  is the time derivative of ``qvel``, so ``qacc = T v̇ + Ṫ v``);
- Jacobians w.r.t. ``v`` are MuJoCo's Jacobians times ``T``.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from reactive_stepping.model import RobotDescription, RobotModel
from reactive_stepping.model.state import (
    FootSensing,
    RobotState,
    quaternion_xyzw_to_rotation,
    to_pinocchio,
)

N_STATES = 10
TOLERANCE = 1e-8  # relative error


def relative_error(actual: np.ndarray, expected: np.ndarray) -> float:
    return float(np.linalg.norm(actual - expected) / max(float(np.linalg.norm(expected)), 1e-300))


# ------------------------------------------------------------------------- MuJoCo <-> RobotState
def robot_state_from_mujoco(
    m: mujoco.MjModel, d: mujoco.MjData, description: RobotDescription
) -> RobotState:
    """What a MuJoCo simulator reports: free-joint pose/twist as MuJoCo stores them, joints by
    name, and each sole F/T reading (the foot's wrench on the sole plate, site frame) turned into
    the ground reaction in world axes, neglecting the 0.05 kg plate's own weight and inertia."""
    root = m.joint("root")
    qadr, vadr = root.qposadr[0], root.dofadr[0]
    w, x, y, z = d.qpos[qadr + 3 : qadr + 7]
    feet = {}
    for foot in description.feet:
        site_rotation = d.site_xmat[m.site(foot.sole_site).id].reshape(3, 3)
        force = d.sensor(foot.force_sensor).data  # on the plate from the foot, site frame
        torque = d.sensor(foot.torque_sensor).data
        feet[foot.name] = FootSensing(
            force_in_world_n=-(site_rotation @ force),
            torque_at_sole_in_world_nm=-(site_rotation @ torque),
        )
    return RobotState(
        time_s=float(d.time),
        base_position_in_world_m=d.qpos[qadr : qadr + 3].copy(),
        base_orientation_xyzw=np.array([x, y, z, w]),
        base_linear_velocity_in_world_mps=d.qvel[vadr : vadr + 3].copy(),
        base_angular_velocity_in_base_radps=d.qvel[vadr + 3 : vadr + 6].copy(),
        joint_positions_rad=np.array(
            [d.qpos[m.joint(j).qposadr[0]] for j in description.joint_names]
        ),
        joint_velocities_radps=np.array(
            [d.qvel[m.joint(j).dofadr[0]] for j in description.joint_names]
        ),
        feet=feet,
    )


def set_mujoco_from_pinocchio(d: mujoco.MjData, q: np.ndarray, v: np.ndarray) -> None:
    """Inverse of the above for this robot (whose MuJoCo and Pinocchio orders coincide)."""
    rotation = quaternion_xyzw_to_rotation(q[3:7])
    d.qpos[:] = q
    d.qpos[3:7] = q[[6, 3, 4, 5]]
    d.qvel[:] = v
    d.qvel[:3] = rotation @ v[:3]


def velocity_map(rotation: np.ndarray, nv: int) -> np.ndarray:
    """``T`` with ``qvel = T v`` (see the module docstring)."""
    T = np.eye(nv)
    T[:3, :3] = rotation
    return T


# ------------------------------------------------------------------------------- MuJoCo oracles
def mujoco_full_mass_matrix(m: mujoco.MjModel, d: mujoco.MjData) -> np.ndarray:
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    return M


def mujoco_centroidal_momentum_matrix(m: mujoco.MjModel, d: mujoco.MjData) -> np.ndarray:
    """A_G w.r.t. qvel, summed body by body: l = Σ m_i J_i, k = Σ m_i (c_i - c) × J_i + I_i Jr_i."""
    com = d.subtree_com[0]
    A = np.zeros((6, m.nv))
    jacp = np.zeros((3, m.nv))
    jacr = np.zeros((3, m.nv))
    for body in range(1, m.nbody):
        mujoco.mj_jacBodyCom(m, d, jacp, jacr, body)
        mass = m.body_mass[body]
        rotation = d.ximat[body].reshape(3, 3)
        inertia = rotation @ np.diag(m.body_inertia[body]) @ rotation.T
        arm = d.xipos[body] - com
        A[:3] += mass * jacp
        A[3:] += mass * np.cross(arm, jacp, axis=0) + inertia @ jacr
    return A


def mujoco_centroidal_momentum(m: mujoco.MjModel, d: mujoco.MjData) -> np.ndarray:
    """h = [l; k] about the CoM, world axes, summed over bodies from their CoM velocities."""
    com = d.subtree_com[0]
    velocity = np.zeros(6)  # MuJoCo order: [angular; linear]
    h = np.zeros(6)
    for body in range(1, m.nbody):
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, body, velocity, 0)
        mass = m.body_mass[body]
        rotation = d.ximat[body].reshape(3, 3)
        inertia = rotation @ np.diag(m.body_inertia[body]) @ rotation.T
        h[:3] += mass * velocity[3:]
        h[3:] += mass * np.cross(d.xipos[body] - com, velocity[3:]) + inertia @ velocity[:3]
    return h


def mujoco_site_velocity(m: mujoco.MjModel, d: mujoco.MjData, site: int) -> np.ndarray:
    jacp = np.zeros((3, m.nv))
    jacr = np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, d, jacp, jacr, site)
    return np.concatenate([jacp @ d.qvel, jacr @ d.qvel])


# ------------------------------------------------------------------------------------- states
def random_states(robot: RobotModel, count: int, seed: int = 7):
    """Random joint angles within limits, base pose and velocities (Pinocchio layout)."""
    rng = np.random.default_rng(seed)
    lower, upper = robot.joint_position_limits_rad
    for _ in range(count):
        q = np.empty(robot.nq)
        q[:3] = rng.uniform([-1.0, -1.0, 0.5], [1.0, 1.0, 1.5])
        quat = rng.normal(size=4)
        q[3:7] = quat / np.linalg.norm(quat)
        q[7:] = rng.uniform(lower, upper)
        v = rng.normal(scale=1.0, size=robot.nv)
        yield q, v


@pytest.fixture(scope="module")
def mujoco_states(description, robot, mj_model):
    """(RobotState, Pinocchio q, v, MjData after mj_forward + mj_subtreeVel), per random state."""
    states = []
    for q_ref, v_ref in random_states(robot, N_STATES):
        d = mujoco.MjData(mj_model)
        set_mujoco_from_pinocchio(d, q_ref, v_ref)
        mujoco.mj_forward(mj_model, d)
        mujoco.mj_subtreeVel(mj_model, d)
        state = robot_state_from_mujoco(mj_model, d, description)
        q, v = to_pinocchio(state)
        np.testing.assert_allclose(q, q_ref, atol=1e-15)
        np.testing.assert_allclose(v, v_ref, atol=1e-14)
        states.append((state, q, v, d))
    return states


# ------------------------------------------------------------------------------------- tests
def test_quaternion_convention_matches_mujoco() -> None:
    rng = np.random.default_rng(3)
    for _ in range(5):
        wxyz = rng.normal(size=4)
        expected = np.zeros(9)
        mujoco.mju_quat2Mat(expected, wxyz / np.linalg.norm(wxyz))
        xyzw = 2.5 * wxyz[[1, 2, 3, 0]]  # not normalised on purpose
        np.testing.assert_allclose(
            quaternion_xyzw_to_rotation(xyzw), expected.reshape(3, 3), atol=1e-15
        )


def test_mass_matrix_and_bias_forces(robot, mj_model, mujoco_states) -> None:
    for _, q, v, d in mujoco_states:
        snapshot = robot.compute(q, v)
        R = snapshot.base_rotation_in_world
        np.testing.assert_allclose(R, d.xmat[mj_model.body("pelvis").id].reshape(3, 3), atol=1e-14)
        T = velocity_map(R, robot.nv)
        M_mj = mujoco_full_mass_matrix(mj_model, d)
        np.testing.assert_array_equal(snapshot.mass_matrix, snapshot.mass_matrix.T)
        assert relative_error(snapshot.mass_matrix, T.T @ M_mj @ T) < TOLERANCE
        T_dot_v = np.zeros(robot.nv)
        T_dot_v[:3] = R @ np.cross(v[3:6], v[:3])
        expected_b = T.T @ (d.qfrc_bias + M_mj @ T_dot_v)
        assert relative_error(snapshot.nonlinear_effects, expected_b) < TOLERANCE
        # mj_rne gives the same bias (flg_acc = 0: no inertial term).
        rne = np.zeros(robot.nv)
        mujoco.mj_rne(mj_model, d, 0, rne)
        assert relative_error(T.T @ (rne + M_mj @ T_dot_v), expected_b) < TOLERANCE


def test_com_and_centroidal_momentum(robot, mj_model, mujoco_states) -> None:
    pelvis = mj_model.body("pelvis").id
    for _, q, v, d in mujoco_states:
        snapshot = robot.compute(q, v)
        assert snapshot.mass_kg == pytest.approx(mj_model.body_subtreemass[pelvis], rel=1e-12)
        com = d.subtree_com[pelvis]
        assert relative_error(snapshot.com_position_in_world_m, com) < TOLERANCE
        assert (
            relative_error(snapshot.com_velocity_in_world_mps, d.subtree_linvel[pelvis]) < TOLERANCE
        )
        h_bodies = mujoco_centroidal_momentum(mj_model, d)
        h_subtree = np.concatenate(
            [snapshot.mass_kg * d.subtree_linvel[pelvis], d.subtree_angmom[pelvis]]
        )
        assert relative_error(h_bodies, h_subtree) < TOLERANCE  # the two MuJoCo routes agree
        assert relative_error(snapshot.centroidal_momentum, h_bodies) < TOLERANCE
        np.testing.assert_allclose(
            snapshot.centroidal_momentum, snapshot.centroidal_matrix @ v, rtol=0, atol=1e-12
        )
        T = velocity_map(snapshot.base_rotation_in_world, robot.nv)
        A_mj = mujoco_centroidal_momentum_matrix(mj_model, d)
        assert relative_error(snapshot.centroidal_matrix, A_mj @ T) < TOLERANCE


def test_sole_kinematics(description, robot, mj_model, mujoco_states) -> None:
    for _, q, v, d in mujoco_states:
        snapshot = robot.compute(q, v)
        T = velocity_map(snapshot.base_rotation_in_world, robot.nv)
        for foot in description.feet:
            kin = snapshot.feet[foot.name]
            site = mj_model.site(foot.sole_site).id
            np.testing.assert_allclose(kin.position_in_world_m, d.site_xpos[site], atol=1e-13)
            np.testing.assert_allclose(
                kin.rotation_in_world, d.site_xmat[site].reshape(3, 3), atol=1e-13
            )
            jacp = np.zeros((3, robot.nv))
            jacr = np.zeros((3, robot.nv))
            mujoco.mj_jacSite(mj_model, d, jacp, jacr, site)
            J_mj = np.vstack([jacp, jacr])
            assert kin.jacobian.shape == (6, robot.nv)
            assert relative_error(kin.jacobian, J_mj @ T) < TOLERANCE
            assert relative_error(kin.velocity_in_world, J_mj @ d.qvel) < TOLERANCE


def _five_point_derivative(values: list[np.ndarray], step: float) -> np.ndarray:
    """Derivative at 0 from samples at -2h, -h, +h, +2h (error O(h⁴))."""
    f_m2, f_m1, f_p1, f_p2 = values
    return (f_m2 - 8.0 * f_m1 + 8.0 * f_p1 - f_p2) / (12.0 * step)


def test_centroidal_and_sole_bias_against_mujoco_along_a_trajectory(
    description, robot, mj_model, mujoco_states
) -> None:
    """Along q(t) = q ⊕ t v with v constant (v̇ = 0), ḣ = Ȧ_G v and the soles' classical
    accelerations are J̇ v; MuJoCo supplies h and the sole velocities at the sampled states."""
    pin_model = robot.pinocchio_model
    step = 1e-3
    d = mujoco.MjData(mj_model)
    sites = [mj_model.site(foot.sole_site).id for foot in description.feet]
    for _, q, v, _ in mujoco_states:
        snapshot = robot.compute(q, v)
        momenta, sole_velocities = [], []
        for t in (-2 * step, -step, step, 2 * step):
            set_mujoco_from_pinocchio(d, pin.integrate(pin_model, q, t * v), v)
            mujoco.mj_kinematics(mj_model, d)
            mujoco.mj_comPos(mj_model, d)
            mujoco.mj_comVel(mj_model, d)
            momenta.append(mujoco_centroidal_momentum(mj_model, d))
            sole_velocities.append([mujoco_site_velocity(mj_model, d, s) for s in sites])
        h_dot = _five_point_derivative(momenta, step)
        assert relative_error(snapshot.centroidal_bias, h_dot) < TOLERANCE
        sole_accelerations = _five_point_derivative([np.array(sv) for sv in sole_velocities], step)
        for foot, expected in zip(description.feet, sole_accelerations, strict=True):
            assert relative_error(snapshot.feet[foot.name].bias_acceleration, expected) < TOLERANCE


def test_sole_jacobian_by_finite_differences(description, robot, mujoco_states) -> None:
    """Column k of J is the sole's (linear, angular) velocity for v = e_k."""
    pin_model = robot.pinocchio_model
    step = 1e-6
    eye = np.eye(robot.nv)
    for _, q, v, _ in mujoco_states[:4]:
        snapshot = robot.compute(q, v)
        for foot in description.feet:
            fd = np.zeros((6, robot.nv))
            for k in range(robot.nv):
                plus = robot.compute(pin.integrate(pin_model, q, step * eye[k]), v).feet[foot.name]
                minus = robot.compute(pin.integrate(pin_model, q, -step * eye[k]), v).feet[
                    foot.name
                ]
                fd[:3, k] = (plus.position_in_world_m - minus.position_in_world_m) / (2 * step)
                fd[3:, k] = pin.log3(plus.rotation_in_world @ minus.rotation_in_world.T) / (
                    2 * step
                )
            assert relative_error(snapshot.feet[foot.name].jacobian, fd) < TOLERANCE


def test_bias_terms_by_finite_differences_with_a_chosen_acceleration(
    description, robot, mujoco_states
) -> None:
    """With v(t) = v + t v̇ and q(t) = q ⊕ t v: d/dt (J v) = J v̇ + J̇ v and
    d/dt (A_G v) = A_G v̇ + Ȧ_G v, all evaluated by RobotModel itself."""
    pin_model = robot.pinocchio_model
    rng = np.random.default_rng(11)
    step = 1e-3
    for _, q, v, _ in mujoco_states:
        v_dot = rng.normal(scale=5.0, size=robot.nv)
        snapshot = robot.compute(q, v)
        samples = [
            robot.compute(pin.integrate(pin_model, q, t * v), v + t * v_dot)
            for t in (-2 * step, -step, step, 2 * step)
        ]
        h_dot = _five_point_derivative([s.centroidal_momentum for s in samples], step)
        expected = snapshot.centroidal_matrix @ v_dot + snapshot.centroidal_bias
        assert relative_error(expected, h_dot) < TOLERANCE
        for foot in description.feet:
            kin = snapshot.feet[foot.name]
            fd = _five_point_derivative(
                [s.feet[foot.name].velocity_in_world for s in samples], step
            )
            assert relative_error(kin.jacobian @ v_dot + kin.bias_acceleration, fd) < TOLERANCE


def test_compute_rejects_wrong_shapes(robot) -> None:
    from reactive_stepping.errors import InvalidInputError

    q = robot.standing_configuration()
    with pytest.raises(InvalidInputError, match="shapes"):
        robot.compute(q[:-1], np.zeros(robot.nv))
    with pytest.raises(InvalidInputError, match="shapes"):
        robot.compute(q, np.zeros(robot.nv + 1))


def test_snapshot_does_not_alias_the_next_call(robot) -> None:
    q = robot.standing_configuration()
    first = robot.compute(q, np.zeros(robot.nv))
    mass_matrix = first.mass_matrix.copy()
    jacobian = first.feet["left"].jacobian.copy()
    q_other = q.copy()
    q_other[7:] += 0.1
    robot.compute(q_other, np.ones(robot.nv))
    np.testing.assert_array_equal(first.mass_matrix, mass_matrix)
    np.testing.assert_array_equal(first.feet["left"].jacobian, jacobian)
