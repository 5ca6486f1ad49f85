"""The robots built from their URDFs (Unitree G1, PAL Talos): generated MJCF, standing pose,
sizes, and Pinocchio against MuJoCo on the same generated file.

Skipped when example-robot-data (the extra ``robots``) is not installed. The generated models
go to the user's cache directory (as in use); the cache tests use a temporary one.

Agreement tolerance: both engines read the same MJCF numbers, so mass, CoM, M, h = A_G v and the
sole Jacobians agree to rounding: relative error below 1e-9 (measured: 1e-16 to 6e-15).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from reactive_stepping.errors import RobotDescriptionError
from reactive_stepping.model import RobotDescription, RobotModel, check_robot, load_robot
from reactive_stepping.model.packages import package_directory
from reactive_stepping.model.urdf import CACHE_DIR_ENV, SOLE_PLATE_MASS_KG, read_urdf_joints
from reactive_stepping.sim.mujoco_backend import MujocoSimulation

try:
    package_directory("example-robot-data")
except RobotDescriptionError:
    pytest.skip("example-robot-data is not installed (extra 'robots')", allow_module_level=True)

ROBOTS = ("g1", "talos")
G1_URDF = "robots/g1_description/urdf/g1_29dof_rev_1_0.urdf"
RELATIVE_TOLERANCE = 1e-9
#: (mass range kg, joints, stance width m, knee bend rad, knees) from the robot files and URDFs
EXPECTED = {
    "g1": ((33.0, 35.0), 29, 0.236, 0.6, ("left_knee_joint", "right_knee_joint")),
    "talos": ((88.0, 92.0), 32, 0.20, 0.86, ("leg_left_4_joint", "leg_right_4_joint")),
}


@pytest.fixture(scope="module", params=ROBOTS)
def name(request: pytest.FixtureRequest) -> str:
    return str(request.param)


@pytest.fixture(scope="module")
def description(name: str) -> RobotDescription:
    return load_robot(name)


@pytest.fixture(scope="module")
def robot(description: RobotDescription) -> RobotModel:
    return RobotModel(description)


@pytest.fixture(scope="module")
def mj_model(description: RobotDescription) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(description.mjcf_path))


def relative_error(actual: np.ndarray, expected: np.ndarray) -> float:
    return float(np.linalg.norm(actual - expected) / max(float(np.linalg.norm(expected)), 1e-300))


def mujoco_data_at(m: mujoco.MjModel, q: np.ndarray, v: np.ndarray) -> mujoco.MjData:
    """MuJoCo data at Pinocchio's (q, v): quaternion (w, x, y, z), base linear velocity in world."""
    d = mujoco.MjData(m)
    d.qpos[:] = q
    d.qpos[3:7] = q[[6, 3, 4, 5]]
    d.qvel[:] = v
    d.qvel[:3] = pin.Quaternion(q[3:7]).toRotationMatrix() @ v[:3]
    mujoco.mj_forward(m, d)
    return d


# ------------------------------------------------------------------------------- loading
def test_loads_by_name_with_two_feet_and_every_joint_motorised(
    name: str, description: RobotDescription, robot: RobotModel, mj_model: mujoco.MjModel
) -> None:
    _, n_joints, _, _, _ = EXPECTED[name]
    assert check_robot(name) == name
    assert description.name == name
    assert description.foot_names == ("left", "right")
    assert description.urdf_path is not None and description.urdf_path.is_file()
    assert len(description.joint_names) == n_joints
    assert (robot.nq, robot.nv) == (7 + n_joints, 6 + n_joints)
    assert (mj_model.nq, mj_model.nv, mj_model.nu) == (7 + n_joints, 6 + n_joints, n_joints)
    assert mj_model.joint("root").type[0] == mujoco.mjtJoint.mjJNT_FREE
    assert mj_model.body(mj_model.joint("root").bodyid[0]).name == description.pelvis_body
    assert mj_model.body(description.trunk_body).id > 0
    for foot in description.feet:
        assert len(foot.leg_joints) == 6
    legs = {j for foot in description.feet for j in foot.leg_joints}
    assert set(description.upper_body_joints) == set(description.joint_names) - legs


def test_torque_and_position_limits_are_the_urdfs(
    description: RobotDescription, robot: RobotModel, mj_model: mujoco.MjModel
) -> None:
    assert description.urdf_path is not None
    urdf = read_urdf_joints(description.urdf_path)
    lower, upper = robot.joint_position_limits_rad
    for k, joint in enumerate(robot.joint_names):
        effort = urdf[joint].effort
        assert effort is not None
        assert description.torque_limits_nm[joint] == effort
        assert robot.torque_limits_nm[k] == effort
        motor = mj_model.actuator(joint)
        np.testing.assert_array_equal(motor.ctrlrange, [-effort, effort])
        assert motor.gear[0] == 1.0
        assert (lower[k], upper[k]) == (urdf[joint].lower, urdf[joint].upper)
        np.testing.assert_array_equal(
            mj_model.joint(joint).range, [urdf[joint].lower, urdf[joint].upper]
        )
        assert mj_model.joint(joint).limited[0]
        assert mj_model.joint(joint).armature[0] == pytest.approx(0.01)
        assert description.joint_velocity_limits_radps[joint] == urdf[joint].velocity
    # The URDF's joint damping and friction are not simulated (joint_damping_and_friction).
    assert np.all(mj_model.dof_damping == 0.0) and np.all(mj_model.dof_frictionloss == 0.0)
    assert description.joint_damping_nms == {} and description.joint_frictionloss_nm == {}


# ------------------------------------------------------------------------------- standing
def test_standing_pose_soles_flat_on_the_ground_com_over_their_midpoint(
    name: str, description: RobotDescription, robot: RobotModel, mj_model: mujoco.MjModel
) -> None:
    _, _, stance_width, knee_bend, knees = EXPECTED[name]
    q = robot.standing_configuration()
    snapshot = robot.compute(q, np.zeros(robot.nv))
    centres = []
    for foot in description.feet:
        kin = snapshot.feet[foot.name]
        tilt = np.linalg.norm(pin.log3(kin.rotation_in_world))
        assert tilt < 1e-9  # flat (and facing +x)
        assert abs(kin.position_in_world_m[2]) < 1e-9
        centres.append(kin.position_in_world_m)
    assert centres[0][1] - centres[1][1] == pytest.approx(stance_width, abs=1e-9)
    assert centres[0][0] == pytest.approx(centres[1][0], abs=1e-9)
    np.testing.assert_allclose(snapshot.com_position_in_world_m[:2], 0.0, atol=1e-9)
    assert np.mean([description.default_pose_rad[j] for j in knees]) == pytest.approx(
        knee_bend, abs=1e-9
    )
    # The CoM's ground projection lies inside the support polygon (with a margin).
    half_width = description.feet[0].sole_half_width_m
    assert abs(snapshot.com_position_in_world_m[1]) < stance_width / 2 + half_width
    # MuJoCo, after the simulator's reset: soles flat at the ground, only the soles touch.
    sim = MujocoSimulation(description)
    d = sim.data
    for foot in description.feet:
        site = sim.model.site(foot.sole_site).id
        rotation = d.site_xmat[site].reshape(3, 3)
        assert np.linalg.norm(pin.log3(rotation)) < 1e-6
        assert abs(d.site_xpos[site, 2]) < 1e-3  # 0.5 mm initial penetration
    touching = {
        frozenset((sim.model.geom(c.geom[0]).name, sim.model.geom(c.geom[1]).name))
        for c in d.contact[: d.ncon]
    }
    assert touching == {frozenset(("floor", "left_sole")), frozenset(("floor", "right_sole"))}
    del mj_model


def test_robot_sizes(name: str, description: RobotDescription, robot: RobotModel) -> None:
    (low, high), _, stance_width, _, _ = EXPECTED[name]
    sizes = robot.sizes
    assert low <= sizes.mass_kg <= high
    assert sizes.mass_kg == pytest.approx(robot.mass_kg)
    # Every URDF link's mass is in the model (fixed links merged, none lost), plus the plates.
    assert description.urdf_path is not None
    urdf_mass = sum(
        float(mass.get("value", "0"))
        for mass in ET.parse(description.urdf_path).getroot().findall("link/inertial/mass")
    )
    assert sizes.mass_kg == pytest.approx(urdf_mass + 2 * SOLE_PLATE_MASS_KG, rel=1e-12)
    assert sizes.stance_width_m == pytest.approx(stance_width, abs=1e-9)
    assert 0.5 < sizes.com_height_m < 1.0
    assert 0.5 < sizes.leg_length_m < sizes.com_height_m + 0.1
    assert 0.15 < sizes.sole_length_m < 0.25 and 0.05 < sizes.sole_width_m < 0.15
    assert sizes.natural_frequency_radps == pytest.approx(math.sqrt(9.81 / sizes.com_height_m))
    assert sizes.weight_n == pytest.approx(9.81 * sizes.mass_kg)


def test_paper_humanoid_sizes() -> None:
    sizes = RobotModel(load_robot("paper_humanoid")).sizes
    assert sizes.mass_kg == pytest.approx(56.0)
    assert sizes.stance_width_m == pytest.approx(0.18)
    assert (sizes.sole_length_m, sizes.sole_width_m) == pytest.approx((0.22, 0.11))
    # hip (thigh origin) to sole: thigh and shank 0.36 m at ±0.45 rad, then the sole 0.075 m
    # under the ankle and 0.025 m ahead of it
    leg = math.hypot(2 * 0.36 * math.cos(0.45) + 0.075, 0.025)
    assert sizes.leg_length_m == pytest.approx(leg, abs=1e-12)
    assert 0.75 < sizes.com_height_m < 0.85


# --------------------------------------------------------------------- Pinocchio vs MuJoCo
def test_pinocchio_and_mujoco_agree(
    description: RobotDescription, robot: RobotModel, mj_model: mujoco.MjModel
) -> None:
    """Mass, CoM, M, h and sole Jacobians, standing and in three random states."""
    rng = np.random.default_rng(3)
    lower, upper = robot.joint_position_limits_rad
    states = [(robot.standing_configuration(), np.zeros(robot.nv))]
    for _ in range(3):
        q = np.concatenate([rng.normal(size=3), rng.normal(size=4), rng.uniform(lower, upper)])
        q[3:7] /= np.linalg.norm(q[3:7])
        states.append((q, rng.normal(size=robot.nv)))
    assert robot.mass_kg == pytest.approx(float(mj_model.body_subtreemass[1]), rel=1e-12)
    for q, v in states:
        d = mujoco_data_at(mj_model, q, v)
        snapshot = robot.compute(q, v)
        T = np.eye(robot.nv)
        T[:3, :3] = snapshot.base_rotation_in_world
        assert relative_error(snapshot.com_position_in_world_m, d.subtree_com[0]) < 1e-12
        M = np.zeros((mj_model.nv, mj_model.nv))
        mujoco.mj_fullM(mj_model, d, M)
        assert relative_error(snapshot.mass_matrix, T.T @ M @ T) < RELATIVE_TOLERANCE
        # linear momentum: m times the CoM velocity MuJoCo reports
        mujoco.mj_subtreeVel(mj_model, d)
        linear = robot.mass_kg * d.subtree_linvel[1]
        assert relative_error(snapshot.centroidal_momentum[:3], linear) < RELATIVE_TOLERANCE
        angular = d.subtree_angmom[1]
        assert relative_error(snapshot.centroidal_momentum[3:], angular) < RELATIVE_TOLERANCE
        for foot in description.feet:
            site = mj_model.site(foot.sole_site).id
            jacp = np.zeros((3, mj_model.nv))
            jacr = np.zeros((3, mj_model.nv))
            mujoco.mj_jacSite(mj_model, d, jacp, jacr, site)
            kin = snapshot.feet[foot.name]
            np.testing.assert_allclose(kin.position_in_world_m, d.site_xpos[site], atol=1e-12)
            expected = np.vstack([jacp, jacr]) @ T
            assert relative_error(kin.jacobian, expected) < RELATIVE_TOLERANCE


# --------------------------------------------------------------------------- MJCF contents
def test_sole_plates_sensors_and_collision_bits(
    description: RobotDescription, mj_model: mujoco.MjModel
) -> None:
    m = mj_model
    floor = m.geom("floor").id
    for side, foot in enumerate(description.feet):
        plate = m.body(f"{foot.name}_sole_plate")
        assert m.body(plate.parentid[0]).name == foot.body
        assert plate.jntnum[0] == 0
        site = m.site(foot.sole_site)
        assert site.bodyid[0] == plate.id
        np.testing.assert_array_equal(site.pos, 0.0)
        sole = m.geom(f"{foot.name}_sole")
        np.testing.assert_allclose(sole.size[:2], [foot.sole_half_length_m, foot.sole_half_width_m])
        np.testing.assert_allclose(sole.pos, [0.0, 0.0, sole.size[2]])  # bottom face at the site
        assert m.sensor(foot.force_sensor).objid[0] == site.id
        assert m.sensor(foot.torque_sensor).objid[0] == site.id
        leg_bit, other_bit = (2, 4) if side == 0 else (4, 2)
        assert (sole.contype[0], sole.conaffinity[0]) == (leg_bit, 1 | other_bit)
        # The foot link's own shapes: the other leg, not the floor.
        for geom in np.flatnonzero(m.geom_bodyid == m.body(foot.body).id):
            assert (m.geom_contype[geom], m.geom_conaffinity[geom]) == (leg_bit, other_bit)
    for g in range(m.ngeom):
        if g != floor:  # every robot geom meets a thrown box (contype 1, conaffinity 15)
            assert (m.geom_conaffinity[g] & 1) or (m.geom_contype[g] & 15)


# ------------------------------------------------------------------ user files and the cache
def _user_toml(directory: Path, extra: str = "") -> Path:
    path = directory / "my_g1.toml"
    shipped = (Path(load_robot("g1").toml_path or "")).read_text()
    path.write_text(shipped.replace('name = "g1"', 'name = "my_g1"') + extra)
    return path


def test_a_user_toml_outside_the_package_loads_by_path(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(CACHE_DIR_ENV, str(tmp_path / "cache"))
    path = _user_toml(tmp_path)
    assert check_robot(str(path)) == str(path)
    description = load_robot(str(path))
    assert description.name == "my_g1"
    assert description.toml_path == path.resolve()
    assert description.mjcf_path.parent == tmp_path / "cache" / "robots"
    assert load_robot(path) is description  # cached per file
    shipped = load_robot("g1")
    assert description.default_pose_rad == pytest.approx(shipped.default_pose_rad)
    assert description.mjcf_path.read_text().replace("my_g1", "g1") == (
        shipped.mjcf_path.read_text()
    )


def test_cache_is_keyed_by_content_and_written_atomically(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from reactive_stepping.model.description import load_robot_file

    monkeypatch.setenv(CACHE_DIR_ENV, str(tmp_path / "cache"))
    first = load_robot_file(_user_toml(tmp_path))
    mtime = first.mjcf_path.stat().st_mtime_ns
    again = load_robot_file(_user_toml(tmp_path))
    assert again.mjcf_path == first.mjcf_path
    assert again.mjcf_path.stat().st_mtime_ns == mtime  # reused, not rewritten
    path = _user_toml(tmp_path)
    path.write_text(path.read_text().replace("armature_kgm2 = 0.01", "armature_kgm2 = 0.02"))
    heavier = load_robot_file(path)
    assert heavier.mjcf_path != first.mjcf_path
    m = mujoco.MjModel.from_xml_path(str(heavier.mjcf_path))
    assert np.all(m.dof_armature[6:] == 0.02)
    leftovers = [p.name for p in (tmp_path / "cache" / "robots").iterdir() if p.suffix != ".xml"]
    assert leftovers == []


def test_urdf_damping_and_friction_simulated_on_request(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from reactive_stepping.model.description import load_robot_file

    monkeypatch.setenv(CACHE_DIR_ENV, str(tmp_path / "cache"))
    talos = load_robot("talos")
    path = tmp_path / "talos_friction.toml"
    text = (talos.toml_path or Path()).read_text()
    path.write_text(text.replace('= "ignore"', '= "simulate"'))
    description = load_robot_file(path)
    assert description.urdf_path is not None
    urdf = read_urdf_joints(description.urdf_path)
    m = mujoco.MjModel.from_xml_path(str(description.mjcf_path))
    for joint in description.joint_names:
        assert m.joint(joint).damping[0] == urdf[joint].damping
        assert m.joint(joint).frictionloss[0] == urdf[joint].friction
    assert description.joint_damping_nms["torso_1_joint"] == 1.0
    assert len(description.joint_frictionloss_nm) == 20


def test_missing_package_and_bad_files_say_what_to_do(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from reactive_stepping.model.description import load_robot_file

    monkeypatch.setenv(CACHE_DIR_ENV, str(tmp_path / "cache"))
    path = _user_toml(tmp_path)
    text = path.read_text()
    path.write_text(text.replace('package = "example-robot-data"', 'package = "no-such-pkg"'))
    with pytest.raises(RobotDescriptionError, match="pip install no-such-pkg"):
        load_robot_file(path)
    path.write_text(text.replace('pelvis_body = "pelvis"', 'pelvis_body = "torso_link"'))
    with pytest.raises(RobotDescriptionError, match="root link"):
        load_robot_file(path)
    path.write_text(text.replace("stance_width_m = 0.236", "stance_width_m = 1.5"))
    with pytest.raises(RobotDescriptionError, match="stance width"):
        load_robot_file(path)


def test_unreadable_collision_mesh_becomes_the_bodys_inertia_box(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A URDF given by path (not in a package) whose torso collision mesh is a COLLADA file."""
    from reactive_stepping.model.description import load_robot_file

    monkeypatch.setenv(CACHE_DIR_ENV, str(tmp_path / "cache"))
    g1 = load_robot("g1")
    assert g1.urdf_path is not None
    urdf = ET.parse(g1.urdf_path)
    torso = urdf.getroot().find("link[@name='torso_link']")
    assert torso is not None
    for mesh in torso.findall("collision/geometry/mesh"):
        mesh.set("filename", "meshes/torso_link.dae")  # relative to the URDF; need not exist
    urdf.write(tmp_path / "g1_dae.urdf")
    path = _user_toml(tmp_path)
    text = path.read_text().replace('package = "example-robot-data"\n', "")
    path.write_text(text.replace(f'path = "{G1_URDF}"', 'path = "g1_dae.urdf"'))
    description = load_robot_file(path)
    assert description.urdf_path == tmp_path / "g1_dae.urdf"
    m = mujoco.MjModel.from_xml_path(str(description.mjcf_path))
    torso = m.body("torso_link").id
    geoms = np.flatnonzero(m.geom_bodyid == torso)
    boxes = [g for g in geoms if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX]
    assert len(boxes) == 1
    np.testing.assert_allclose(m.geom_pos[boxes[0]], m.body_ipos[torso])
    meshes = [m.mesh(m.geom_dataid[g]).name for g in geoms if g not in boxes]
    assert meshes and not any("torso" in mesh for mesh in meshes)  # the fused head and logo
    assert "torso_link.dae" in description.mjcf_path.read_text()  # the header's notes name it
    shipped = mujoco.MjModel.from_xml_path(str(g1.mjcf_path))
    assert m.body_subtreemass[1] == pytest.approx(shipped.body_subtreemass[1], rel=1e-12)


def test_the_g1_knee_range_stops_at_straight() -> None:
    """The G1's knee stops allow 5° of hyperextension (−0.087 rad); the QP's range ends at 0."""
    from reactive_stepping.control.momentum.context import knee_ranges

    model = RobotModel(load_robot("g1"))
    k = model.joint_velocity_index("left_knee_joint") - 6
    assert model.joint_position_limits_rad[0][k] < 0.0
    assert knee_ranges(model)[0][k] == 0.0


def test_a_push_without_a_body_acts_on_the_robots_trunk() -> None:
    """Push(body=None) and BoxThrow(target_body=None) mean the description's trunk_body (the
    G1's torso_link), in the simulator and in the summary."""
    from reactive_stepping.sim.disturbances import BoxThrow, Push, body_or_trunk

    description = load_robot("g1")
    assert body_or_trunk(None, description) == "torso_link"
    assert body_or_trunk("pelvis", description) == "pelvis"
    sim = MujocoSimulation(description, pushes=(Push(10.0, 0.1, 0.0),), boxes=(BoxThrow(),))
    sim.reset()
