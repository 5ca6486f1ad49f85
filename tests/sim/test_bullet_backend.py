"""The Bullet backend: the exact URDF, Bullet's model against MuJoCo's, its set-up, its foot
sensing, and the two engines' agreement on the same state and torques (issue 16, item 4).

Agreement tolerances (docs/bullet.md):

- In the air (no contact), same state, same open-loop torques, joints away from their limits:
  joint positions within 1e-9 rad and velocities within 1e-7 rad/s over 0.25 s (measured: 1e-15
  and 1e-14, both engines integrating the same rigid-body dynamics with semi-implicit Euler).
- Standing still 100 ms under the same torques: joints within 2e-3 rad (measured 1e-3), the base
  within 1 mm: the engines' contacts differ (MuJoCo's soft contacts start 0.5 mm deep and sink
  to their static penetration, Bullet's are rigid), so contact transients do not agree.
- Not expected to agree: anything through a joint limit (MuJoCo's soft limits vs Bullet's
  rigid ones), impacts, sliding, and runs long enough for the small contact differences to
  grow (a closed loop with a step).
"""

from __future__ import annotations

import dataclasses
import re
import sys
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pinocchio as pin
import pybullet as pb
import pytest

from reactive_stepping.model import RobotDescription
from reactive_stepping.model.state import RobotState
from reactive_stepping.sim.bullet_backend import BulletSettings, BulletSimulation
from reactive_stepping.sim.mujoco_backend import MujocoSimulation
from reactive_stepping.sim.urdf_export import mjcf_to_urdf

sys.path.insert(0, str(Path(__file__).parent))
from test_backend_contract import pd_hold


def _standing_q(robot: RobotDescription, names: list[str]) -> np.ndarray:
    return np.array([robot.default_pose_rad.get(n, 0.0) for n in names])


def _full_mass_matrix(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    mass = np.zeros((model.nv, model.nv))
    try:
        mujoco.mj_fullM(model, data, mass)
    except TypeError:  # MuJoCo before 3.3: mj_fullM(model, dst, qM)
        mujoco.mj_fullM(model, mass, data.qM)
    return mass


@pytest.fixture(scope="module")
def mj_model(robot: RobotDescription) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(robot.mjcf_path))


def test_urdf_is_exact_for_pinocchio(robot: RobotDescription, mj_model: mujoco.MjModel) -> None:
    """Pinocchio built from the generated URDF and from the MJCF: same mass, CoM, joint-space
    inertia (the MJCF's without its armature, which URDF cannot hold) and sole frames."""
    export = mjcf_to_urdf(mj_model, robot.pelvis_body, tuple(f.sole_site for f in robot.feet))
    # urdfdom does not know Bullet's <capsule>: the kinematic and inertial tree is what counts
    text = re.sub(r"<collision.*?</collision>", "", export.urdf, flags=re.S)
    from_urdf = pin.buildModelFromXML(text, pin.JointModelFreeFlyer())
    from_mjcf = pin.buildModelFromMJCF(str(robot.mjcf_path))
    urdf_names = [from_urdf.names[i] for i in range(2, from_urdf.njoints)]
    assert sorted(urdf_names) == sorted(robot.joint_names)
    order = np.array([urdf_names.index(n) for n in robot.joint_names])
    q_mjcf = pin.neutral(from_mjcf)
    q_mjcf[7:] = _standing_q(robot, list(robot.joint_names))
    q_urdf = q_mjcf.copy()
    q_urdf[7 + order] = q_mjcf[7:]
    data_urdf, data_mjcf = from_urdf.createData(), from_mjcf.createData()
    assert pin.computeTotalMass(from_urdf) == pytest.approx(pin.computeTotalMass(from_mjcf), 1e-14)
    np.testing.assert_allclose(
        pin.centerOfMass(from_urdf, data_urdf, q_urdf),
        pin.centerOfMass(from_mjcf, data_mjcf, q_mjcf),
        atol=1e-14,
    )
    m_urdf = pin.crba(from_urdf, data_urdf, q_urdf)
    m_mjcf = pin.crba(from_mjcf, data_mjcf, q_mjcf)
    m_urdf = np.triu(m_urdf) + np.triu(m_urdf, 1).T
    m_mjcf = np.triu(m_mjcf) + np.triu(m_mjcf, 1).T - np.diag(from_mjcf.armature)
    index = np.concatenate([np.arange(6), 6 + order])
    np.testing.assert_allclose(m_urdf[np.ix_(index, index)], m_mjcf, atol=1e-12)
    pin.framesForwardKinematics(from_urdf, data_urdf, q_urdf)
    pin.framesForwardKinematics(from_mjcf, data_mjcf, q_mjcf)
    for foot in robot.feet:
        a = data_urdf.oMf[from_urdf.getFrameId(foot.sole_site)]
        b = data_mjcf.oMf[from_mjcf.getFrameId(foot.sole_site)]
        np.testing.assert_allclose(a.homogeneous, b.homogeneous, atol=1e-14)
    armature = [
        mj_model.dof_armature[mj_model.jnt_dofadr[mj_model.joint(n).id]] for n in urdf_names
    ]
    assert [export.armature[n] for n in urdf_names] == armature


def test_bullet_model_agrees_with_mujoco(robot: RobotDescription, mj_model: mujoco.MjModel) -> None:
    """Bullet's own mass matrix (PyBullet's calculateMassMatrix) in the standing pose, against
    MuJoCo's without armature; Bullet orders the free base (ω, v), MuJoCo (v, ω)."""
    sim = BulletSimulation(robot, settings=BulletSettings(armature=False))
    q = _standing_q(robot, list(robot.joint_names))
    bullet = np.array(
        pb.calculateMassMatrix(sim.robot_id, q.tolist(), physicsClientId=sim.client_id)
    )
    data = mujoco.MjData(mj_model)
    data.qpos[3] = 1.0
    data.qpos[7:] = q
    model = mujoco.MjModel.from_xml_path(str(robot.mjcf_path))
    model.dof_armature[:] = 0.0
    mujoco.mj_forward(model, data)
    mass = _full_mass_matrix(model, data)
    order = np.concatenate([[3, 4, 5, 0, 1, 2], np.arange(6, model.nv)])
    np.testing.assert_allclose(bullet, mass[np.ix_(order, order)], atol=1e-10)
    assert sim.total_mass_kg == pytest.approx(float(mj_model.body_subtreemass[1]), rel=1e-12)


def test_collision_shapes_and_friction_follow_the_description(
    robot: RobotDescription, mj_model: mujoco.MjModel
) -> None:
    sim = BulletSimulation(robot)
    links = sim.link_index
    for foot in robot.feet:
        plate = int(mj_model.site_bodyid[mj_model.site(foot.sole_site).id])
        geom = int(np.flatnonzero(mj_model.geom_bodyid == plate)[0])
        link = links[mj_model.body(plate).name]
        (shape,) = pb.getCollisionShapeData(sim.robot_id, link, physicsClientId=sim.client_id)
        assert shape[2] == pb.GEOM_BOX
        np.testing.assert_allclose(np.array(shape[3]) / 2, mj_model.geom_size[geom], atol=1e-12)
        friction = pb.getDynamicsInfo(sim.robot_id, link, physicsClientId=sim.client_id)[1]
        assert friction == pytest.approx(robot.friction_coefficient)
    floor = pb.getDynamicsInfo(sim.floor_id, -1, physicsClientId=sim.client_id)[1]
    assert floor == 1.0  # Bullet multiplies the two: the sole-floor coefficient is μ
    params = pb.getPhysicsEngineParameters(physicsClientId=sim.client_id)
    assert params["fixedTimeStep"] == pytest.approx(0.001)
    assert params["numSubSteps"] == 0


def _airborne(state: RobotState, lift_m: float = 2.0) -> RobotState:
    return dataclasses.replace(
        state,
        base_position_in_world_m=state.base_position_in_world_m + np.array([0.0, 0.0, lift_m]),
        base_linear_velocity_in_world_mps=np.array([0.1, 0.0, 0.5]),
        base_angular_velocity_in_base_radps=np.array([0.2, -0.1, 0.3]),
    )


def test_torque_control_without_hidden_motors_and_with_joint_limits(
    robot: RobotDescription,
) -> None:
    """In the air: a zero torque lets a joint move (no velocity motor holds it); a large torque
    stops at the joint's limit; the torques are clipped to the motor limits."""
    sim = BulletSimulation(robot)
    start = sim.read_state()
    sim.set_state(_airborne(start))
    names = list(robot.joint_names)
    knee = names.index("left_knee")
    torque = np.zeros(len(names))
    torque[knee] = -1e6  # toward the knee's lower limit, 0 rad
    for _ in range(300):
        sim.step(torque)
    state = sim.read_state()
    assert sim.applied_torques_nm[knee] == -robot.torque_limits_nm["left_knee"]
    assert -0.02 < state.joint_positions_rad[knee] < 0.05  # at the limit, not through it
    assert np.abs(state.joint_velocities_radps[np.arange(len(names)) != knee]).max() > 1e-3


def test_foot_sensing_is_the_contact_wrench_on_the_sole_plate(
    robot: RobotDescription, mj_model: mujoco.MjModel
) -> None:
    """The reading after a step is the sum of Bullet's contact forces on the sole plate during
    that step, and their moment about the sole origin at the start of the step."""
    sim = BulletSimulation(robot)
    controller = pd_hold(sim)
    state = sim.read_state()
    for _ in range(200):
        sim.step(controller(state))
        state = sim.read_state()
    origins = sim.sole_positions_in_world_m()
    sim.step(controller(state))
    state = sim.read_state()
    points = pb.getContactPoints(bodyA=sim.robot_id, physicsClientId=sim.client_id)
    links = sim.link_index
    for foot in robot.feet:
        plate = links[mj_model.body(mj_model.site_bodyid[mj_model.site(foot.sole_site).id]).name]
        force, moment = np.zeros(3), np.zeros(3)
        for cp in points:
            if cp[3] != plate:
                continue
            f = cp[9] * np.array(cp[7]) + cp[10] * np.array(cp[11]) + cp[12] * np.array(cp[13])
            r = (np.array(cp[5]) + np.array(cp[6])) / 2 - origins[foot.name]
            force, moment = force + f, moment + np.cross(r, f)
        sensed = state.feet[foot.name]
        assert force[2] > 200.0
        np.testing.assert_allclose(sensed.force_in_world_n, force, atol=1e-9)
        # the points listed now were moved to the new state by its collision detection (their
        # forces kept): the moments differ by the force times a micrometre-sized shift
        np.testing.assert_allclose(sensed.torque_at_sole_in_world_nm, moment, atol=1e-3)


def _open_loop_torques(sim: MujocoSimulation, ticks: int) -> np.ndarray:
    """Smooth torques per joint, scaled by the joint's inertia: a few degrees of motion."""
    mass = _full_mass_matrix(sim.model, sim.data)
    diagonal = np.diag(mass)[[sim.joint_dof_address[n] for n in sim.description.joint_names]]
    rng = np.random.default_rng(0)
    n = diagonal.size
    amplitude = 0.5 * rng.uniform(0.5, 1.5, n)  # rad/s²
    frequency = rng.uniform(1.0, 4.0, n)
    phase = rng.uniform(0.0, 2 * np.pi, n)
    t = np.arange(ticks)[:, None] * sim.timestep_s
    return diagonal * amplitude * np.sin(2 * np.pi * frequency * t + phase)


def _run_both(
    robot: RobotDescription, start: RobotState, torques: np.ndarray, armature: bool
) -> tuple[np.ndarray, np.ndarray]:
    sims: list[Any] = [
        MujocoSimulation(robot),
        BulletSimulation(robot, settings=BulletSettings(armature=armature)),
    ]
    if not armature:
        sims[0].model.dof_armature[:] = 0.0
    traces = []
    for sim in sims:
        sim.set_state(start)
        rows = []
        for tau in torques:
            sim.step(tau)
            s = sim.read_state()
            rows.append(np.concatenate([s.joint_positions_rad, s.joint_velocities_radps]))
        assert not any(sim.contact_facts().feet_in_contact)
        traces.append(np.array(rows))
    return traces[0], traces[1]


@pytest.mark.parametrize("armature", [True, False])
def test_engines_agree_in_the_air(robot: RobotDescription, armature: bool) -> None:
    """Same state, same open-loop torques, no contact, no joint limit: the same trajectories
    (with MuJoCo's armature, Bullet's by the torque correction; or neither)."""
    mujoco_sim = MujocoSimulation(robot)
    start = _airborne(mujoco_sim.reset())
    mujoco_sim.set_state(start)
    torques = _open_loop_torques(mujoco_sim, 250)
    a, b = _run_both(robot, start, torques, armature)
    n = len(robot.joint_names)
    assert np.abs(a[-1, :n] - start.joint_positions_rad).max() > 0.05  # it moved
    np.testing.assert_allclose(b[:, :n], a[:, :n], atol=1e-9)
    np.testing.assert_allclose(b[:, n:], a[:, n:], atol=1e-7)


def test_without_the_armature_correction_bullet_is_another_robot(robot: RobotDescription) -> None:
    """The correction matters: MuJoCo's robot (with armature) against Bullet's without it."""
    mujoco_sim = MujocoSimulation(robot)
    start = _airborne(mujoco_sim.reset())
    mujoco_sim.set_state(start)
    torques = _open_loop_torques(mujoco_sim, 200)
    sims: list[Any] = [
        MujocoSimulation(robot),
        BulletSimulation(robot, settings=BulletSettings(armature=False)),
    ]
    finals = []
    for sim in sims:
        sim.set_state(start)
        for tau in torques:
            sim.step(tau)
        finals.append(sim.read_state().joint_positions_rad)
    assert np.abs(finals[1] - finals[0]).max() > 0.05


def test_engines_agree_standing_still_for_100_ms(robot: RobotDescription) -> None:
    """Same torques (PD standing, computed from MuJoCo's state) in both engines for 100 ms."""
    mujoco_sim, bullet_sim = MujocoSimulation(robot), BulletSimulation(robot)
    controller = pd_hold(mujoco_sim)
    a = mujoco_sim.read_state()
    for _ in range(100):
        tau = controller(a)
        mujoco_sim.step(tau)
        bullet_sim.step(tau)
        a, b = mujoco_sim.read_state(), bullet_sim.read_state()
        np.testing.assert_allclose(b.joint_positions_rad, a.joint_positions_rad, atol=2e-3)
        np.testing.assert_allclose(
            b.base_position_in_world_m, a.base_position_in_world_m, atol=1e-3
        )
    assert bullet_sim.feet_in_contact() == {"left": True, "right": True}
