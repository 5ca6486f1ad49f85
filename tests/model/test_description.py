"""The paper humanoid's description: the numbers of the paper, in both Pinocchio and MuJoCo."""

from __future__ import annotations

import dataclasses
import itertools

import mujoco
import numpy as np
import pytest

from reactive_stepping.errors import RobotDescriptionError, UnknownNameError
from reactive_stepping.model import RobotDescription, RobotModel, available_robots, load_robot

EXPECTED_TORQUE_LIMITS_NM = {
    "hip_yaw": 80.0,
    "hip_roll": 150.0,
    "hip_pitch": 150.0,
    "knee": 200.0,
    "ankle_pitch": 120.0,
    "ankle_roll": 80.0,
    "waist_yaw": 150.0,
    "waist_roll": 150.0,
    "waist_pitch": 150.0,
    "neck_yaw": 20.0,
    "neck_pitch": 20.0,
    "clavicle_yaw": 40.0,
    "clavicle_roll": 40.0,
    "shoulder_pitch": 60.0,
    "shoulder_roll": 60.0,
    "shoulder_yaw": 60.0,
    "elbow": 40.0,
    "wrist_yaw": 10.0,
    "wrist_pitch": 10.0,
}


def _expected_limit(joint: str) -> float:
    return EXPECTED_TORQUE_LIMITS_NM[joint.removeprefix("left_").removeprefix("right_")]


def _mujoco_qpos(q: np.ndarray) -> np.ndarray:
    """Pinocchio q (quaternion x, y, z, w) -> MuJoCo qpos (quaternion w, x, y, z)."""
    qpos = np.array(q, dtype=float)
    qpos[3:7] = q[[6, 3, 4, 5]]
    return qpos


def _geom_z_extent(m: mujoco.MjModel, d: mujoco.MjData, geom: int) -> tuple[float, float]:
    """Lowest and highest world z of a (non-plane) geom, from its local bounding box."""
    rotation = d.geom_xmat[geom].reshape(3, 3)
    centre = d.geom_xpos[geom] + rotation @ m.geom_aabb[geom, :3]
    half_height = float(np.abs(rotation[2]) @ m.geom_aabb[geom, 3:])
    return centre[2] - half_height, centre[2] + half_height


def test_loads_with_feet_left_first(description: RobotDescription) -> None:
    assert "paper_humanoid" in available_robots()
    assert description.foot_names == ("left", "right")
    assert description.pelvis_body == "pelvis"
    assert description.trunk_body == "trunk"
    assert description.friction_coefficient == 1.0
    for foot in description.feet:
        assert 2 * foot.sole_half_length_m == pytest.approx(0.22)
        assert 2 * foot.sole_half_width_m == pytest.approx(0.11)
        assert foot.leg_joints[0] == f"{foot.name}_hip_yaw"
        assert foot.leg_joints[-1] == f"{foot.name}_ankle_roll"


def test_mass_is_56_kg_in_both_engines(robot: RobotModel, mj_model: mujoco.MjModel) -> None:
    assert robot.mass_kg == pytest.approx(56.0, abs=0.5)
    assert float(mj_model.body_mass.sum()) == pytest.approx(robot.mass_kg, abs=1e-9)


def test_height_is_1_50_m_with_all_joints_at_zero(mj_model, mj_data) -> None:
    mj_data.qpos[:] = mj_model.qpos0
    assert np.all(mj_data.qpos[7:] == 0.0)
    mujoco.mj_kinematics(mj_model, mj_data)
    robot_geoms = [g for g in range(mj_model.ngeom) if mj_model.geom_bodyid[g] != 0]
    extents = np.array([_geom_z_extent(mj_model, mj_data, g) for g in robot_geoms])
    sole_bottom = min(
        _geom_z_extent(mj_model, mj_data, mj_model.geom(f"{side}_sole").id)[0]
        for side in ("left", "right")
    )
    assert extents[:, 0].min() == pytest.approx(sole_bottom, abs=1e-12)  # soles lowest
    assert extents[:, 1].max() - sole_bottom == pytest.approx(1.50, abs=0.01)


def test_sizes_nq_40_nv_39(robot: RobotModel, mj_model: mujoco.MjModel) -> None:
    assert (robot.nq, robot.nv) == (40, 39)
    assert (mj_model.nq, mj_model.nv) == (40, 39)
    assert mj_model.joint("root").type == mujoco.mjtJoint.mjJNT_FREE
    assert mj_model.body(mj_model.jnt_bodyid[mj_model.joint("root").id]).name == "pelvis"


def test_33_hinges_in_16_documented_anatomical_joints(
    description: RobotDescription, robot: RobotModel, mj_model: mujoco.MjModel
) -> None:
    hinges = [
        j for j in range(mj_model.njnt) if mj_model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
    ]
    assert len(hinges) == 33
    assert tuple(mj_model.joint(j).name for j in hinges) == description.joint_names
    groups = description.joint_groups
    assert len(groups) == 16
    assert sorted(j for g in groups.values() for j in g) == sorted(description.joint_names)
    # Each anatomical joint is exactly the hinges of one MuJoCo body ...
    hinges_by_body: dict[int, list[str]] = {}
    for j in hinges:
        hinges_by_body.setdefault(int(mj_model.jnt_bodyid[j]), []).append(mj_model.joint(j).name)
    assert sorted(map(tuple, hinges_by_body.values())) == sorted(groups.values())
    # ... and one Pinocchio joint after the free flyer.
    pin_model = robot.pinocchio_model
    assert pin_model.njoints == 2 + 16
    assert sorted(pin_model.nvs[2:]) == sorted(len(g) for g in groups.values())
    # The MJCF documents the grouping, the masses and the collision bits.
    header = description.mjcf_path.read_text()
    for text in ("16 anatomical joints", "Masses", "Collision filtering", "bit 3"):
        assert text in header
    for joint in description.joint_names:
        assert joint.removeprefix("left_").removeprefix("right_") in header


def test_33_motors_with_documented_torque_limits(
    description: RobotDescription, robot: RobotModel, mj_model: mujoco.MjModel
) -> None:
    assert mj_model.nu == 33
    for a in range(mj_model.nu):
        joint = mj_model.joint(mj_model.actuator_trnid[a, 0]).name
        assert mj_model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
        assert mj_model.actuator_gear[a, 0] == 1.0
        assert mj_model.actuator_ctrllimited[a]
        limit = _expected_limit(joint)
        np.testing.assert_array_equal(mj_model.actuator_ctrlrange[a], [-limit, limit])
        assert description.torque_limits_nm[joint] == limit
    expected = [_expected_limit(j) for j in robot.joint_names]
    np.testing.assert_array_equal(robot.torque_limits_nm, expected)


def test_physics_options_and_scene(mj_model: mujoco.MjModel) -> None:
    assert mj_model.opt.timestep == 0.001
    np.testing.assert_array_equal(mj_model.opt.gravity, [0.0, 0.0, -9.81])
    assert mj_model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert mj_model.geom("floor").type == mujoco.mjtGeom.mjGEOM_PLANE
    assert mj_model.geom_friction[mj_model.geom("floor").id, 0] == 1.0
    assert mj_model.camera("track").mode == mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM
    assert mj_model.nlight >= 1
    assert np.all(mj_model.dof_damping == 0.0) and np.all(mj_model.dof_frictionloss == 0.0)
    assert np.all(mj_model.dof_armature[:6] == 0.0)
    hinge_armature = mj_model.dof_armature[6:]
    assert np.all((hinge_armature >= 0.01) & (hinge_armature <= 0.05))


def test_joint_ranges_agree_and_default_pose_is_inside(
    robot: RobotModel, mj_model: mujoco.MjModel
) -> None:
    lower, upper = robot.joint_position_limits_rad
    ranges = np.array([mj_model.joint(j).range for j in robot.joint_names])
    assert all(mj_model.joint(j).limited for j in robot.joint_names)
    np.testing.assert_allclose(lower, ranges[:, 0], atol=1e-12)
    np.testing.assert_allclose(upper, ranges[:, 1], atol=1e-12)
    assert np.all(lower < upper)
    pose = robot.default_joint_positions()
    assert np.all((lower <= pose) & (pose <= upper))
    assert pose[robot.joint_names.index("left_knee")] > 0.0  # knees bent


def test_feet_sole_plates_and_sensors(description: RobotDescription, mj_model) -> None:
    for foot in description.feet:
        plate = mj_model.body(f"{foot.name}_sole_plate")
        assert mj_model.body(plate.parentid[0]).name == foot.body
        assert plate.jntnum[0] == 0  # rigidly attached
        assert plate.mass[0] == pytest.approx(0.05)
        site = mj_model.site(foot.sole_site)
        assert site.bodyid[0] == plate.id
        sole_geom = mj_model.geom(f"{foot.name}_sole")
        assert sole_geom.type == mujoco.mjtGeom.mjGEOM_BOX
        assert sole_geom.bodyid[0] == plate.id
        np.testing.assert_allclose(
            sole_geom.size[:2], [foot.sole_half_length_m, foot.sole_half_width_m]
        )
        # The site is the centre of the sole's bottom face.
        np.testing.assert_allclose(sole_geom.pos - site.pos, [0.0, 0.0, sole_geom.size[2]])
        for sensor, kind in (
            (foot.force_sensor, mujoco.mjtSensor.mjSENS_FORCE),
            (foot.torque_sensor, mujoco.mjtSensor.mjSENS_TORQUE),
        ):
            assert mj_model.sensor(sensor).type == kind
            assert mj_model.sensor(sensor).objid == site.id
        # Sole centre at most 3 cm ahead of the ankle axis (the foot body origin).
        offset = plate.pos + site.pos
        assert 0.0 <= offset[0] <= 0.03 and offset[1] == 0.0


def _collide(m: mujoco.MjModel, a: int, b: int) -> bool:
    return bool(
        (m.geom_contype[a] & m.geom_conaffinity[b]) or (m.geom_contype[b] & m.geom_conaffinity[a])
    )


def test_collision_filtering(description: RobotDescription, mj_model: mujoco.MjModel) -> None:
    m = mj_model
    floor = m.geom("floor").id
    leg_bodies = {
        foot.name: {
            m.body(f"{foot.name}_{part}").id for part in ("thigh", "shank", "foot", "sole_plate")
        }
        for foot in description.feet
    }
    side = {}
    for g in range(m.ngeom):
        if g == floor:
            continue
        body = int(m.geom_bodyid[g])
        side[g] = next((name for name, bodies in leg_bodies.items() if body in bodies), "rest")
    assert sorted(set(side.values())) == ["left", "rest", "right"]
    foot_boxes = {m.geom(f"{foot.name}_foot").id for foot in description.feet}
    for g in side:
        # The foot boxes sit on the 2 cm sole plates and never touch the floor themselves.
        assert _collide(m, g, floor) == (g not in foot_boxes), m.geom(g).name
        expected_bits = {"left": (2, 1 | 4), "right": (4, 1 | 2), "rest": (8, 1)}[side[g]]
        if g in foot_boxes:
            expected_bits = (expected_bits[0], expected_bits[1] & ~1)
        assert (m.geom_contype[g], m.geom_conaffinity[g]) == expected_bits, m.geom(g).name
        # A thrown box (contype 1, conaffinity 15) hits every robot geom.
        assert (1 & m.geom_conaffinity[g]) or (m.geom_contype[g] & 15)
    for a, b in itertools.combinations(side, 2):
        legs = {side[a], side[b]}
        assert _collide(m, a, b) == (legs == {"left", "right"}), (m.geom(a).name, m.geom(b).name)


def test_standing_configuration_soles_flat_at_ground(
    description: RobotDescription, robot: RobotModel, mj_model, mj_data
) -> None:
    q = robot.standing_configuration()
    np.testing.assert_array_equal(q[3:7], [0.0, 0.0, 0.0, 1.0])
    np.testing.assert_allclose(q[7:], robot.default_joint_positions())
    snapshot = robot.compute(q, np.zeros(robot.nv))
    centres = []
    for foot in description.feet:
        kin = snapshot.feet[foot.name]
        assert kin.position_in_world_m[2] == pytest.approx(0.0, abs=1e-12)
        np.testing.assert_allclose(kin.rotation_in_world, np.eye(3), atol=1e-12)
        centres.append(kin.position_in_world_m)
    np.testing.assert_allclose(np.mean(centres, axis=0)[:2], 0.0, atol=1e-12)
    assert centres[0][1] - centres[1][1] == pytest.approx(0.18, abs=0.01)  # feet ±0.09 m
    assert 0.75 <= snapshot.com_position_in_world_m[2] <= 0.85
    # MuJoCo agrees: soles flat at z = 0, and nothing but the soles touches anything.
    mj_data.qpos[:] = _mujoco_qpos(q)
    mujoco.mj_forward(mj_model, mj_data)
    for foot in description.feet:
        site = mj_model.site(foot.sole_site).id
        np.testing.assert_allclose(
            mj_data.site_xpos[site], snapshot.feet[foot.name].position_in_world_m, atol=1e-12
        )
        np.testing.assert_allclose(mj_data.site_xmat[site].reshape(3, 3), np.eye(3), atol=1e-12)
        low, _ = _geom_z_extent(mj_model, mj_data, mj_model.geom(f"{foot.name}_sole").id)
        assert low == pytest.approx(0.0, abs=1e-12)
    touching = {
        frozenset((mj_model.geom(c.geom[0]).name, mj_model.geom(c.geom[1]).name))
        for c in mj_data.contact[: mj_data.ncon]
    }
    assert touching <= {frozenset(("floor", "left_sole")), frozenset(("floor", "right_sole"))}


def test_unknown_robot_lists_the_allowed_names() -> None:
    with pytest.raises(UnknownNameError) as info:
        load_robot("no_such_robot")
    assert "no_such_robot" in str(info.value)
    assert "paper_humanoid" in str(info.value)
    assert "paper_humanoid" in info.value.allowed


def test_model_rejects_inconsistent_descriptions(description: RobotDescription) -> None:
    shuffled = dataclasses.replace(description, joint_names=description.joint_names[::-1])
    with pytest.raises(RobotDescriptionError, match="order"):
        RobotModel(shuffled)
    tilted = dataclasses.replace(description, default_pose_rad={"left_hip_pitch": -0.3})
    with pytest.raises(RobotDescriptionError, match="tilts the left sole"):
        RobotModel(tilted)
    outside = dataclasses.replace(description, default_pose_rad={"left_knee": -1.0})
    with pytest.raises(RobotDescriptionError, match="outside the joint ranges"):
        RobotModel(outside)
    bad_foot = dataclasses.replace(
        description,
        feet=(dataclasses.replace(description.feet[0], sole_site="nowhere"), description.feet[1]),
    )
    with pytest.raises(RobotDescriptionError, match="nowhere"):
        RobotModel(bad_foot)


def test_joint_indices(robot: RobotModel, mj_model: mujoco.MjModel) -> None:
    for joint in robot.joint_names:
        assert robot.joint_velocity_index(joint) == mj_model.joint(joint).dofadr[0]
    legs = ["left_knee", "right_knee"]
    np.testing.assert_array_equal(
        robot.velocity_indices(legs), [robot.joint_velocity_index(j) for j in legs]
    )
    with pytest.raises(UnknownNameError, match="left_knee"):
        robot.joint_velocity_index("left_kneee")
