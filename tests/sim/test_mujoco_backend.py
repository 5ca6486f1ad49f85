"""The MuJoCo backend: reset, state conventions, force sensing, disturbances, falls, determinism."""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Callable

import mujoco
import numpy as np
import pytest

from reactive_stepping.errors import ControllerError, InvalidInputError, UnknownNameError
from reactive_stepping.model import RobotDescription
from reactive_stepping.model.state import RobotState, quaternion_xyzw_to_rotation
from reactive_stepping.sim.backend import SimulationBackend
from reactive_stepping.sim.disturbances import BoxThrow, Push
from reactive_stepping.sim.mujoco_backend import INITIAL_SOLE_PENETRATION_M, MujocoSimulation

G = 9.81
MakeController = Callable[[MujocoSimulation], Callable[[RobotState], np.ndarray]]


@pytest.fixture(scope="module")
def standing(
    robot: RobotDescription, pd_hold: MakeController, closed_loop: Callable[..., RobotState]
) -> tuple[MujocoSimulation, RobotState]:
    """The PD-held robot after 1 s of standing."""
    sim = MujocoSimulation(robot)
    state = closed_loop(sim, pd_hold(sim), 1.0)
    return sim, state


def test_implements_the_backend_interface(robot: RobotDescription) -> None:
    assert isinstance(MujocoSimulation(robot), SimulationBackend)


def test_reset_puts_both_soles_flat_on_the_ground(robot: RobotDescription) -> None:
    sim = MujocoSimulation(robot)
    state = sim.reset()
    assert state.time_s == 0.0
    for foot in robot.feet:
        corners_z = sim.sole_corners_in_world_m(foot.name)[:, 2]
        np.testing.assert_allclose(corners_z, -INITIAL_SOLE_PENETRATION_M, atol=1e-9)
        sole_z_axis = sim.sole_rotations_in_world()[foot.name][:, 2]
        np.testing.assert_allclose(sole_z_axis, [0.0, 0.0, 1.0], atol=1e-9)
    # the lowest point of every sole geom, from MuJoCo's own geometry
    model, data = sim.model, sim.data
    for g in range(model.ngeom):
        if model.body(model.geom_bodyid[g]).name.endswith("sole_plate"):
            half = model.geom_size[g]
            assert data.geom_xpos[g][2] - half[2] == pytest.approx(
                -INITIAL_SOLE_PENETRATION_M, abs=1e-9
            )
    soles = sim.sole_positions_in_world_m()
    middle = (soles["left"] + soles["right"]) / 2
    np.testing.assert_allclose(middle[:2], 0.0, atol=1e-12)
    assert soles["left"][1] > 0.05 > -0.05 > soles["right"][1]  # left foot on +y
    np.testing.assert_array_equal(state.base_orientation_xyzw, [0.0, 0.0, 0.0, 1.0])
    assert not np.any(state.base_linear_velocity_in_world_mps)
    assert not np.any(state.joint_velocities_radps)
    for name, angle in zip(robot.joint_names, state.joint_positions_rad, strict=True):
        assert angle == robot.default_pose_rad.get(name, 0.0)
    assert sim.feet_in_contact() == {"left": True, "right": True}
    assert not sim.fallen()
    assert sim.standing_pelvis_height_m == pytest.approx(state.base_position_in_world_m[2])


def test_standing_feet_each_carry_half_the_weight(
    robot: RobotDescription, standing: tuple[MujocoSimulation, RobotState]
) -> None:
    sim, state = standing
    weight = sim.total_mass_kg * G
    assert sim.total_mass_kg == pytest.approx(56.0, rel=0.01)
    normal = {name: foot.normal_force_n for name, foot in state.feet.items()}
    assert sum(normal.values()) == pytest.approx(weight, rel=0.02)
    for value in normal.values():
        assert value == pytest.approx(weight / 2, rel=0.05)  # upward, on each sole
    for foot in state.feet.values():
        assert abs(foot.force_in_world_n[0]) < 0.02 * weight
        assert abs(foot.force_in_world_n[1]) < 0.02 * weight
    assert not sim.fallen()
    assert sim.feet_in_contact() == {"left": True, "right": True}
    assert sim.foot_contact_bodies() == frozenset({"left_sole_plate", "right_sole_plate"})
    assert sim.leg_collisions() == []
    assert np.linalg.norm(sim.com_velocity_in_world_mps()) < 0.05


def test_force_sensing_is_the_ground_reaction_about_the_sole(
    robot: RobotDescription, standing: tuple[MujocoSimulation, RobotState]
) -> None:
    """Sign convention, checked against MuJoCo's contact forces on the same (settled) state.

    The raw ``force`` sensor reads the force the foot exerts on the sole plate, in the site
    frame: about -(m g / 2 - m_plate g) along the sole's z for a robot standing still.
    """
    sim, state = standing
    model = sim.model
    probe = copy.copy(sim.data)
    mujoco.mj_forward(model, probe)
    weight = sim.total_mass_kg * G
    for foot in robot.feet:
        raw = probe.sensordata[model.sensor(foot.force_sensor).adr[0] :][:3]
        plate = model.site_bodyid[model.site(foot.sole_site).id]
        plate_weight = model.body_subtreemass[plate] * G
        assert raw[2] == pytest.approx(-(weight / 2 - plate_weight), rel=0.05)

        site = model.site(foot.sole_site).id
        force = np.zeros(3)
        moment = np.zeros(3)
        for i in range(probe.ncon):
            contact = probe.contact[i]
            bodies = model.geom_bodyid[contact.geom]
            if plate not in bodies:
                continue
            wrench = np.zeros(6)
            mujoco.mj_contactForce(model, probe, i, wrench)
            on_geom2 = contact.frame.reshape(3, 3).T @ wrench[:3]  # contact frame -> world
            on_plate = on_geom2 if bodies[1] == plate else -on_geom2
            force += on_plate
            moment += np.cross(contact.pos - probe.site_xpos[site], on_plate)
        sensed = state.feet[foot.name]
        np.testing.assert_allclose(sensed.force_in_world_n, force, atol=0.01 * weight)
        np.testing.assert_allclose(sensed.torque_at_sole_in_world_nm, moment, atol=0.5)


def test_base_velocity_frames_and_quaternion_order(robot: RobotDescription) -> None:
    """Linear velocity in the world frame, angular in the base frame, quaternion (x, y, z, w)."""
    sim = MujocoSimulation(robot)
    state = sim.reset()
    yaw = np.pi / 2
    quat_xyzw = np.array([0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)])
    airborne = RobotState(
        time_s=0.0,
        base_position_in_world_m=np.array([0.0, 0.0, 3.0]),
        base_orientation_xyzw=quat_xyzw,
        base_linear_velocity_in_world_mps=np.array([1.0, 0.0, 0.0]),
        base_angular_velocity_in_base_radps=np.array([0.5, 0.0, 0.0]),
        joint_positions_rad=state.joint_positions_rad,
        joint_velocities_radps=np.zeros_like(state.joint_velocities_radps),
        feet=state.feet,
    )
    sim.set_state(airborne)
    pelvis = sim.model.body(robot.pelvis_body).id
    np.testing.assert_allclose(sim.data.xquat[pelvis], [quat_xyzw[3], *quat_xyzw[:3]])
    read = sim.read_state()
    np.testing.assert_allclose(read.base_orientation_xyzw, quat_xyzw)
    rotation_before = quaternion_xyzw_to_rotation(read.base_orientation_xyzw)

    dt = sim.timestep_s
    sim.step(np.zeros(len(robot.joint_names)))
    after = sim.read_state()
    displacement = after.base_position_in_world_m - read.base_position_in_world_m
    assert displacement[0] == pytest.approx(1.0 * dt, rel=0.05)  # world x, not the base's x
    assert abs(displacement[1]) < 0.05 * dt
    # ω in the base frame: base x is world y after the yaw, so the base turns about world y
    rotation_after = quaternion_xyzw_to_rotation(after.base_orientation_xyzw)
    delta = rotation_after @ rotation_before.T
    omega_world = np.array([delta[2, 1] - delta[1, 2], delta[0, 2] - delta[2, 0], 0.0]) / (2 * dt)
    omega_world[2] = (delta[1, 0] - delta[0, 1]) / (2 * dt)
    np.testing.assert_allclose(omega_world, [0.0, 0.5, 0.0], atol=0.02)


def test_step_validates_and_clips_torques(robot: RobotDescription) -> None:
    sim = MujocoSimulation(robot)
    n = len(robot.joint_names)
    with pytest.raises(InvalidInputError, match=rf"shape \({n},\)"):
        sim.step(np.zeros(n - 1))
    bad = np.zeros(n)
    bad[3] = np.nan
    with pytest.raises(ControllerError, match=robot.joint_names[3]):
        sim.step(bad)
    sim.step(np.full(n, 1e6))
    for k, name in enumerate(robot.joint_names):
        actuator = sim.actuator_of_joint[name]
        assert sim.data.ctrl[actuator] == pytest.approx(robot.torque_limits_nm[name])
        assert sim.data.actuator_force[actuator] == pytest.approx(robot.torque_limits_nm[name])
        assert k == list(robot.joint_names).index(name)


def test_unknown_body_names_list_the_allowed_ones(robot: RobotDescription) -> None:
    with pytest.raises(UnknownNameError, match=r"unknown body 'chest'.*trunk"):
        MujocoSimulation(robot, pushes=[Push(10.0, 0.1, 0.0, body="chest")])
    with pytest.raises(UnknownNameError, match="unknown body 'nose'"):
        MujocoSimulation(robot, boxes=[BoxThrow(target_body="nose")])
    with pytest.raises(InvalidInputError, match="timestep_s"):
        MujocoSimulation(robot, timestep_s=0.0)


def test_push_at_90_degrees_accelerates_the_com_to_the_left(
    robot: RobotDescription, pd_hold: MakeController, closed_loop: Callable[..., RobotState]
) -> None:
    push = Push(force_n=100.0, duration_s=0.1, direction_deg=90.0, start_s=0.2, body="trunk")
    sim = MujocoSimulation(robot, pushes=[push])
    trunk = sim.model.body("trunk").id
    applied = np.zeros(3)

    def record(s: MujocoSimulation) -> None:
        nonlocal applied
        applied = applied + s.data.xfrc_applied[trunk, :3] * s.timestep_s
        if not push.active(s.time_s - s.timestep_s):
            assert not np.any(s.data.xfrc_applied[trunk])

    controller = pd_hold(sim)
    closed_loop(sim, controller, 0.2, record)
    com_before = sim.com_position_in_world_m()
    closed_loop(sim, controller, 0.1, record)
    velocity = sim.com_velocity_in_world_mps()
    np.testing.assert_allclose(applied, [0.0, push.impulse_ns, 0.0], atol=1e-9)
    assert velocity[1] > 0.05  # toward +y
    assert abs(velocity[0]) < 0.3 * velocity[1]
    assert velocity[1] < push.delta_v_mps(sim.total_mass_kg) * 1.05
    assert sim.com_position_in_world_m()[1] > com_before[1]


def test_box_from_the_front_hits_the_trunk_and_pushes_backward(
    robot: RobotDescription, pd_hold: MakeController, closed_loop: Callable[..., RobotState]
) -> None:
    box = BoxThrow(mass_kg=3.0, size_m=0.2, speed_mps=6.0, direction_deg=0.0, start_s=0.1)
    sim = MujocoSimulation(robot, boxes=[box])
    parked = sim.box_positions_in_world_m()[0]
    assert np.linalg.norm(parked[:2]) > 20.0
    assert parked[2] == pytest.approx(0.1, abs=0.01)  # resting on the floor
    hits: set[str] = set()
    velocities: list[float] = []

    def record(s: MujocoSimulation) -> None:
        hits.update(body for _, body in s.box_robot_contacts())
        velocities.append(float(s.box_velocities_in_world_mps()[0][0]))

    closed_loop(sim, pd_hold(sim), 0.1, record)
    assert np.linalg.norm(sim.box_positions_in_world_m()[0] - parked) < 0.01  # still parked
    closed_loop(sim, pd_hold(sim), 0.25, record)
    launched = velocities[100:]
    assert launched[0] == pytest.approx(-6.0, abs=0.05)  # toward -x
    assert "trunk" in hits
    assert max(launched) > -3.0  # the impact slowed it down
    assert sim.com_velocity_in_world_mps()[0] < -0.05  # the robot is pushed backward


def test_falls_without_torques(robot: RobotDescription) -> None:
    """Limp for 3 s: the pelvis drops below half its height, then the body lies on the floor."""
    sim = MujocoSimulation(robot)
    zero = np.zeros(len(robot.joint_names))
    fallen = []
    for _ in range(3000):
        sim.step(zero)
        fallen.append(sim.fallen())
    assert not any(fallen[:100])
    first = fallen.index(True)
    assert first < 1000
    assert all(fallen[first:])
    assert sim.pelvis_height_m() < 0.5 * sim.standing_pelvis_height_m
    lying = sim.non_sole_floor_contacts()
    assert "trunk" in lying and "pelvis" in lying
    assert {"trunk", "pelvis"} <= sim.foot_contact_bodies()


def test_leg_collisions_are_reported_left_leg_first(robot: RobotDescription) -> None:
    sim = MujocoSimulation(robot)
    state = sim.reset()
    assert sim.leg_collisions() == []
    assert sim.soles_touching_other_than_floor() == {"left": False, "right": False}
    crossed = state.joint_positions_rad.copy()
    names = list(robot.joint_names)
    crossed[names.index("left_hip_roll")] = -0.2  # both legs swing inward
    crossed[names.index("right_hip_roll")] = 0.2
    lifted = state.base_position_in_world_m + np.array([0.0, 0.0, 0.3])
    sim.set_state(
        RobotState(
            time_s=0.0,
            base_position_in_world_m=lifted,
            base_orientation_xyzw=state.base_orientation_xyzw,
            base_linear_velocity_in_world_mps=np.zeros(3),
            base_angular_velocity_in_base_radps=np.zeros(3),
            joint_positions_rad=crossed,
            joint_velocities_radps=np.zeros_like(crossed),
            feet=state.feet,
        )
    )
    collisions = sim.leg_collisions()
    assert collisions
    for left, right in collisions:
        assert left.startswith("left") and right.startswith("right")


def _disturbed_sim(robot: RobotDescription) -> MujocoSimulation:
    return MujocoSimulation(
        robot,
        pushes=[Push(80.0, 0.1, 45.0, start_s=0.05)],
        boxes=[BoxThrow(direction_deg=180.0, start_s=0.1, speed_mps=4.0)],
    )


def _run_disturbed(
    robot: RobotDescription, make: MakeController, sim: MujocoSimulation | None = None
) -> np.ndarray:
    if sim is None:
        sim = _disturbed_sim(robot)
    else:
        sim.reset()
    controller = make(sim)
    trace = []
    state = sim.read_state()
    for _ in range(300):
        sim.step(controller(state))
        state = sim.read_state()
        trace.append(sim.data.qpos.copy())
    return np.array(trace)


def test_identical_runs_are_bit_identical(robot: RobotDescription, pd_hold: MakeController) -> None:
    first = _run_disturbed(robot, pd_hold)
    second = _run_disturbed(robot, pd_hold)
    assert np.array_equal(first, second)
    assert np.any(first[-1] != first[0])


def test_reset_replays_bit_identically(robot: RobotDescription, pd_hold: MakeController) -> None:
    sim = _disturbed_sim(robot)
    first = _run_disturbed(robot, pd_hold, sim)
    second = _run_disturbed(robot, pd_hold, sim)
    assert np.array_equal(first, second)


def test_step_names_infinite_torques_and_takes_huge_finite_ones(robot: RobotDescription) -> None:
    sim = MujocoSimulation(robot)
    n = len(robot.joint_names)
    bad = np.zeros(n)
    bad[5] = -np.inf
    with pytest.raises(ControllerError, match=robot.joint_names[5]):
        sim.step(bad)
    sim.step(np.full(n, 1e200))  # τ·τ overflows, yet every torque is finite: clipped
    assert np.all(np.isfinite(sim.data.ctrl))


def test_state_snapshots_own_their_arrays(robot: RobotDescription) -> None:
    """A state read stays as it was while the simulation goes on (no view of MuJoCo's data)."""
    sim = MujocoSimulation(robot)
    zero = np.zeros(len(robot.joint_names))
    sim.step(zero)
    state = sim.read_state()
    arrays = [
        state.base_position_in_world_m,
        state.base_orientation_xyzw,
        state.base_linear_velocity_in_world_mps,
        state.base_angular_velocity_in_base_radps,
        state.joint_positions_rad,
        state.joint_velocities_radps,
    ] + [a for f in state.feet.values() for a in (f.force_in_world_n, f.torque_at_sole_in_world_nm)]
    kept = [a.copy() for a in arrays]
    data = sim.data
    buffers = (data.qpos, data.qvel, data.sensordata, data.site_xmat, data.site_xpos)
    assert not any(np.shares_memory(a, b) for a in arrays for b in buffers)
    for _ in range(5):
        sim.step(zero)
        sim.read_state()
    assert all(np.array_equal(a, k) for a, k in zip(arrays, kept, strict=True))


def _array_foot_sensing(sim: MujocoSimulation) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The foot sensing by the module docstring's array formulas, from the current data."""
    model, data = sim.model, sim.data
    out = {}
    for foot in sim.description.feet:
        site = model.site(foot.sole_site).id
        plate = int(model.site_bodyid[site])
        force = data.sensordata[model.sensor_adr[model.sensor(foot.force_sensor).id] + np.arange(3)]
        torque = data.sensordata[
            model.sensor_adr[model.sensor(foot.torque_sensor).id] + np.arange(3)
        ]
        rotation = data.site_xmat[site].reshape(1, 3, 3)
        weight = model.body_subtreemass[plate] * model.opt.gravity
        lever = data.subtree_com[plate] - data.site_xpos[site]
        out[foot.name] = (
            -np.matmul(rotation, force[None, :, None])[0, :, 0] - weight,
            -np.matmul(rotation, torque[None, :, None])[0, :, 0] - np.cross(lever, weight),
        )
    return out


def test_foot_sensing_is_bit_identical_to_the_array_formulas(robot: RobotDescription) -> None:
    """Plain-float arithmetic must give the bits of the documented formula (checked where the
    data still holds the sensed instant: after reset and set_state)."""
    sim = MujocoSimulation(robot)
    for _ in range(2):
        state = sim.read_state()
        expected = _array_foot_sensing(sim)
        for name, (force, torque) in expected.items():
            assert np.array_equal(state.feet[name].force_in_world_n, force)
            assert np.array_equal(state.feet[name].torque_at_sole_in_world_nm, torque)
        tilted = state.joint_positions_rad.copy()
        tilted[list(robot.joint_names).index("left_ankle_roll")] = 0.1
        sim.set_state(
            RobotState(
                time_s=0.0,
                base_position_in_world_m=state.base_position_in_world_m
                + np.array([0.01, 0.0, -0.001]),
                base_orientation_xyzw=np.array([0.02, 0.03, 0.1, 1.0]),
                base_linear_velocity_in_world_mps=np.zeros(3),
                base_angular_velocity_in_base_radps=np.zeros(3),
                joint_positions_rad=tilted,
                joint_velocities_radps=np.zeros_like(tilted),
                feet=state.feet,
            )
        )


def _reference_contact_facts(sim: MujocoSimulation) -> tuple:
    """The contact facts straight from MuJoCo's contact list, by geom and body names."""
    model, data = sim.model, sim.data
    floor = model.geom("floor").id
    pelvis = model.body(sim.description.pelvis_body).id
    robot_geoms = {
        g for g in range(model.ngeom) if model.body_rootid[model.geom_bodyid[g]] == pelvis
    }
    soles = {
        f.name: {
            g
            for g in range(model.ngeom)
            if model.geom_bodyid[g] == model.site_bodyid[model.site(f.sole_site).id]
        }
        for f in sim.description.feet
    }
    name = {g: model.geom(g).name for g in range(model.ngeom)}
    left_leg = {"left_thigh", "left_shank", "left_foot", "left_sole"}
    right_leg = {"right_thigh", "right_shank", "right_foot", "right_sole"}
    pairs = [
        (int(data.contact.geom[i][0]), int(data.contact.geom[i][1]))
        for i in range(data.ncon)
        if data.contact.dist[i] <= 0.0
    ]
    both_ways = pairs + [(b, a) for a, b in pairs]
    on_floor = {a for a, b in both_ways if b == floor and a in robot_geoms}
    on_other = {a for a, b in both_ways if b != floor}
    legs = []
    for a, b in pairs:
        if name[a] in left_leg and name[b] in right_leg:
            legs.append((name[a], name[b]))
        elif name[b] in left_leg and name[a] in right_leg:
            legs.append((name[b], name[a]))
    return (
        tuple(bool(soles[f] & on_floor) for f in soles),
        tuple(bool(soles[f] & on_other) for f in soles),
        tuple(legs),
        frozenset(on_floor),
        bool(on_floor - set().union(*soles.values())),
    )


def test_contact_facts_match_the_contact_list(
    robot: RobotDescription, crossed_legs: Callable[[MujocoSimulation, float], RobotState]
) -> None:
    """Limp under a thrown box, then dropped with crossed legs: the one-pass facts agree with a
    direct reading of the contacts at every step, and so do the per-question methods."""
    sim = MujocoSimulation(robot, boxes=[BoxThrow(direction_deg=90.0, start_s=0.05, height_m=0.3)])
    zero = np.zeros(len(robot.joint_names))
    feet = robot.foot_names
    seen = np.zeros(5, dtype=bool)
    for tick in range(3000):
        if tick == 2000:
            sim.set_state(crossed_legs(sim, 0.3))
        else:
            sim.step(zero)
        facts = sim.contact_facts()
        assert (
            facts.feet_in_contact,
            facts.soles_touching_other_than_floor,
            facts.leg_collisions,
            facts.robot_floor_geoms,
            facts.non_sole_on_floor,
        ) == _reference_contact_facts(sim)
        assert sim.feet_in_contact() == dict(zip(feet, facts.feet_in_contact, strict=True))
        assert sim.soles_touching_other_than_floor() == dict(
            zip(feet, facts.soles_touching_other_than_floor, strict=True)
        )
        assert sim.leg_collisions() == list(facts.leg_collisions)
        assert sim.fallen() == (
            sim.pelvis_height_m() < 0.5 * sim.standing_pelvis_height_m or facts.non_sole_on_floor
        )
        seen |= [
            any(facts.feet_in_contact),
            any(facts.soles_touching_other_than_floor),
            bool(facts.leg_collisions),
            facts.non_sole_on_floor,
            not all(facts.feet_in_contact),
        ]
    assert seen.all(), seen


def test_contact_facts_follow_step_reset_and_set_state(robot: RobotDescription) -> None:
    sim = MujocoSimulation(robot)
    state = sim.read_state()
    assert sim.contact_facts().feet_in_contact == (True, True)
    lifted = dataclasses.replace(
        state, base_position_in_world_m=state.base_position_in_world_m + np.array([0.0, 0.0, 0.2])
    )
    sim.set_state(lifted)
    assert sim.contact_facts().feet_in_contact == (False, False)
    sim.reset()
    assert sim.contact_facts().feet_in_contact == (True, True)
    sim.set_state(lifted)
    for _ in range(400):  # falls back onto the ground
        sim.step(np.zeros(len(robot.joint_names)))
    assert any(sim.contact_facts().feet_in_contact)
