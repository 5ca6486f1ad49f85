"""The backend contract (sim/backend.py), checked against every engine: reset, state conventions,
stepping, force sensing, pushes, boxes, falls, contacts and determinism.

The standing controller here is engine-agnostic: joint PD plus Pinocchio's bias forces
(gravity and Coriolis as if the base were held), computed from the measured state.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from reactive_stepping.errors import ControllerError, InvalidInputError, UnknownNameError
from reactive_stepping.model import RobotDescription
from reactive_stepping.model.state import RobotState, quaternion_xyzw_to_rotation, to_pinocchio
from reactive_stepping.sim.backend import SimulationBackend
from reactive_stepping.sim.disturbances import BoxThrow, Push
from reactive_stepping.sim.engines import ENGINES, make_simulation

G = 9.81
Controller = Callable[[RobotState], np.ndarray]


@pytest.fixture(params=ENGINES)
def engine(request: pytest.FixtureRequest) -> str:
    return str(request.param)


def _make(engine: str, robot: RobotDescription, **kwargs: Any) -> Any:
    """A backend of ``engine`` (typed Any: the tests also use each backend's extras, such as
    set_state and the box and sole queries, which both backends have)."""
    return make_simulation(engine, robot, **kwargs)


def pd_hold(sim: SimulationBackend) -> Controller:
    """Hold the default pose: stiff joint PD plus the bias forces at the joints (Pinocchio)."""
    description = sim.description
    model = pin.buildModelFromMJCF(str(description.mjcf_path))
    data = model.createData()
    names = description.joint_names
    q_ref = np.array([description.default_pose_rad.get(n, 0.0) for n in names])
    kp = 5.0 * np.array([description.torque_limits_nm[n] for n in names])
    kd = 0.2 * np.sqrt(kp)
    zero = np.zeros(model.nv)

    def control(state: RobotState) -> np.ndarray:
        q, v = to_pinocchio(state)
        bias = pin.rnea(model, data, q, v, zero)[6:]
        error = q_ref - state.joint_positions_rad
        return np.asarray(kp * error - kd * state.joint_velocities_radps + bias)

    return control


def run(
    sim: SimulationBackend,
    controller: Controller,
    duration_s: float,
    each_step: Callable[[Any], None] | None = None,
) -> RobotState:
    state = sim.read_state()
    for _ in range(round(duration_s / sim.timestep_s)):
        sim.step(controller(state))
        state = sim.read_state()
        if each_step is not None:
            each_step(sim)
    return state


@pytest.fixture
def standing(
    engine: str, robot: RobotDescription
) -> Iterator[tuple[SimulationBackend, RobotState]]:
    """The PD-held robot after 1 s of standing."""
    sim = _make(engine, robot)
    state = run(sim, pd_hold(sim), 1.0)
    yield sim, state


def test_implements_the_backend_interface(engine: str, robot: RobotDescription) -> None:
    sim = _make(engine, robot)
    assert isinstance(sim, SimulationBackend)
    assert sim.timestep_s == 0.001


def test_reset_stands_the_robot_flat_at_the_origin(engine: str, robot: RobotDescription) -> None:
    sim = _make(engine, robot)
    for _ in range(3):
        sim.step(np.zeros(len(robot.joint_names)))
    state = sim.reset()
    assert state.time_s == 0.0 and sim.time_s == 0.0
    soles = sim.sole_positions_in_world_m()
    middle = (soles["left"] + soles["right"]) / 2
    np.testing.assert_allclose(middle[:2], 0.0, atol=1e-9)
    assert soles["left"][1] > 0.05 > -0.05 > soles["right"][1]  # left foot on +y
    for foot in robot.feet:
        rotation = sim.sole_rotations_in_world()[foot.name]
        np.testing.assert_allclose(rotation[:, 2], [0.0, 0.0, 1.0], atol=1e-9)
        corners = sim.sole_corners_in_world_m(foot.name)
        np.testing.assert_allclose(corners[:, 2], corners[0, 2], atol=1e-9)
        assert -1e-3 <= corners[0, 2] <= 0.0  # on the ground, at most 1 mm deep
    np.testing.assert_array_equal(state.base_orientation_xyzw, [0.0, 0.0, 0.0, 1.0])
    assert not np.any(state.base_linear_velocity_in_world_mps)
    assert not np.any(state.base_angular_velocity_in_base_radps)
    assert not np.any(state.joint_velocities_radps)
    for name, angle in zip(robot.joint_names, state.joint_positions_rad, strict=True):
        assert angle == pytest.approx(robot.default_pose_rad.get(name, 0.0), abs=1e-12)
    assert sim.feet_in_contact() == {"left": True, "right": True}
    assert not sim.fallen()
    assert sim.total_mass_kg == pytest.approx(56.0, rel=1e-9)


def test_both_engines_reset_to_the_same_pose(robot: RobotDescription) -> None:
    """Same pose and CoM, up to MuJoCo's initial 0.5 mm sole penetration."""
    from reactive_stepping.sim import bullet_backend, mujoco_backend

    bullet_depth = bullet_backend.INITIAL_SOLE_PENETRATION_M
    mujoco_depth = mujoco_backend.INITIAL_SOLE_PENETRATION_M

    states = {e: _make(e, robot).read_state() for e in ENGINES}
    sims = {e: _make(e, robot) for e in ENGINES}
    shift = np.array([0.0, 0.0, mujoco_depth - bullet_depth])
    mujoco, bullet = states["mujoco"], states["bullet"]
    np.testing.assert_allclose(
        bullet.base_position_in_world_m - mujoco.base_position_in_world_m, shift, atol=1e-12
    )
    np.testing.assert_array_equal(bullet.joint_positions_rad, mujoco.joint_positions_rad)
    np.testing.assert_allclose(
        sims["bullet"].com_position_in_world_m() - sims["mujoco"].com_position_in_world_m(),
        shift,
        atol=1e-12,
    )


def test_standing_feet_each_carry_half_the_weight(
    standing: tuple[SimulationBackend, RobotState],
) -> None:
    sim, state = standing
    weight = sim.total_mass_kg * G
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
    assert sim.contact_facts().non_sole_on_floor is False
    assert np.linalg.norm(sim.com_velocity_in_world_mps()) < 0.05


def test_force_sensing_carries_the_weight_with_each_cop_in_its_sole(
    standing: tuple[SimulationBackend, RobotState],
) -> None:
    sim, state = standing
    weight = np.array([0.0, 0.0, -sim.total_mass_kg * G])
    force = sum((f.force_in_world_n for f in state.feet.values()), np.zeros(3))
    np.testing.assert_allclose(force + weight, 0.0, atol=0.02 * sim.total_mass_kg * G)
    for name, foot in state.feet.items():  # each CoP inside its sole
        cop_x = -foot.torque_at_sole_in_world_nm[1] / foot.normal_force_n
        cop_y = foot.torque_at_sole_in_world_nm[0] / foot.normal_force_n
        half = sim.description.foot(name)
        assert abs(cop_x) < half.sole_half_length_m and abs(cop_y) < half.sole_half_width_m


def test_both_engines_sense_the_same_ground_reactions(robot: RobotDescription) -> None:
    """The same PD standing for 1 s from the same pose: the feet's wrenches agree (MuJoCo's
    sensing is checked against its contact forces in test_mujoco_backend.py), the CoP to 2 mm.
    """
    readings = {}
    for engine in ENGINES:
        sim = _make(engine, robot)
        readings[engine] = run(sim, pd_hold(sim), 1.0).feet
    weight = robot_weight = 56.0 * G
    for name in robot.foot_names:
        mujoco, bullet = readings["mujoco"][name], readings["bullet"][name]
        np.testing.assert_allclose(
            bullet.force_in_world_n, mujoco.force_in_world_n, atol=0.01 * weight
        )
        cop = [
            np.array([-f.torque_at_sole_in_world_nm[1], f.torque_at_sole_in_world_nm[0]])
            / f.normal_force_n
            for f in (mujoco, bullet)
        ]
        np.testing.assert_allclose(cop[1], cop[0], atol=2e-3)
        assert abs(bullet.torque_at_sole_in_world_nm[2]) < 0.001 * robot_weight


def test_base_velocity_frames_and_quaternion_order(engine: str, robot: RobotDescription) -> None:
    """Linear velocity in the world frame, angular in the base frame, quaternion (x, y, z, w)."""
    sim = _make(engine, robot)
    state = sim.reset()
    yaw = np.pi / 2
    quat_xyzw = np.array([0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)])
    airborne = dataclasses.replace(
        state,
        base_position_in_world_m=np.array([0.0, 0.0, 3.0]),
        base_orientation_xyzw=quat_xyzw,
        base_linear_velocity_in_world_mps=np.array([1.0, 0.0, 0.0]),
        base_angular_velocity_in_base_radps=np.array([0.5, 0.0, 0.0]),
        joint_velocities_radps=np.zeros_like(state.joint_velocities_radps),
    )
    sim.set_state(airborne)
    read = sim.read_state()
    np.testing.assert_allclose(read.base_orientation_xyzw, quat_xyzw, atol=1e-12)
    np.testing.assert_allclose(read.base_linear_velocity_in_world_mps, [1.0, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(read.base_angular_velocity_in_base_radps, [0.5, 0.0, 0.0], atol=1e-9)
    rotation_before = quaternion_xyzw_to_rotation(read.base_orientation_xyzw)
    dt = sim.timestep_s
    sim.step(np.zeros(len(robot.joint_names)))
    after = sim.read_state()
    displacement = after.base_position_in_world_m - read.base_position_in_world_m
    assert displacement[0] == pytest.approx(1.0 * dt, rel=0.05)  # world x, not the base's x
    assert abs(displacement[1]) < 0.05 * dt
    rotation_after = quaternion_xyzw_to_rotation(after.base_orientation_xyzw)
    delta = rotation_after @ rotation_before.T
    omega_world = np.array(
        [delta[2, 1] - delta[1, 2], delta[0, 2] - delta[2, 0], delta[1, 0] - delta[0, 1]]
    ) / (2 * dt)
    np.testing.assert_allclose(omega_world, [0.0, 0.5, 0.0], atol=0.02)  # base x = world y


def test_step_validates_torques(engine: str, robot: RobotDescription) -> None:
    sim = _make(engine, robot)
    n = len(robot.joint_names)
    with pytest.raises(InvalidInputError, match=rf"shape \({n},\)"):
        sim.step(np.zeros(n - 1))
    bad = np.zeros(n)
    bad[3] = np.nan
    with pytest.raises(ControllerError, match=robot.joint_names[3]):
        sim.step(bad)
    bad[3] = 0.0
    bad[5] = -np.inf
    with pytest.raises(ControllerError, match=robot.joint_names[5]):
        sim.step(bad)
    assert sim.time_s == 0.0  # nothing was simulated
    sim.step(np.full(n, 1e200))  # huge but finite: clipped to the motor limits
    assert sim.time_s == pytest.approx(sim.timestep_s)
    assert sim.read_state().is_finite()


def test_unknown_names_list_the_allowed_ones(engine: str, robot: RobotDescription) -> None:
    with pytest.raises(UnknownNameError, match=r"unknown body 'chest'.*trunk"):
        _make(engine, robot, pushes=[Push(10.0, 0.1, 0.0, body="chest")])
    with pytest.raises(UnknownNameError, match="unknown body 'nose'"):
        _make(engine, robot, boxes=[BoxThrow(target_body="nose")])


def test_push_at_90_degrees_accelerates_the_com_to_the_left(
    engine: str, robot: RobotDescription
) -> None:
    push = Push(force_n=100.0, duration_s=0.1, direction_deg=90.0, start_s=0.2, body="trunk")
    sim = _make(engine, robot, pushes=[push])
    controller = pd_hold(sim)
    active: list[bool] = []
    run(sim, controller, 0.2, lambda s: active.append(bool(s.active_pushes())))
    assert not any(active[:-1]) and active[-1]  # acting from t = 0.2 s on
    com_before = sim.com_position_in_world_m()
    run(sim, controller, 0.1)
    velocity = sim.com_velocity_in_world_mps()
    assert velocity[1] > 0.05  # toward +y
    assert abs(velocity[0]) < 0.3 * velocity[1]
    assert velocity[1] < push.delta_v_mps(sim.total_mass_kg) * 1.05
    assert sim.com_position_in_world_m()[1] > com_before[1]


def test_box_from_the_front_hits_the_trunk_and_pushes_backward(
    engine: str, robot: RobotDescription
) -> None:
    box = BoxThrow(mass_kg=3.0, size_m=0.2, speed_mps=6.0, direction_deg=0.0, start_s=0.1)
    sim = _make(engine, robot, boxes=[box])
    parked = sim.box_positions_in_world_m()[0]
    assert np.linalg.norm(parked[:2]) > 20.0
    assert parked[2] == pytest.approx(0.1, abs=0.01)  # resting on the floor
    hits: set[str] = set()
    velocities: list[float] = []

    def record(s: Any) -> None:
        hits.update(body for _, body in s.box_robot_contacts())
        velocities.append(float(s.box_velocities_in_world_mps()[0][0]))

    controller = pd_hold(sim)
    run(sim, controller, 0.1, record)
    assert np.linalg.norm(sim.box_positions_in_world_m()[0] - parked) < 0.01
    run(sim, controller, 0.25, record)
    launched = velocities[100:]
    assert launched[0] == pytest.approx(-6.0, abs=0.05)  # toward -x
    assert "trunk" in hits
    assert max(launched) > -3.0  # the impact slowed it down
    assert sim.com_velocity_in_world_mps()[0] < -0.05  # the robot is pushed backward


def test_falls_without_torques(engine: str, robot: RobotDescription) -> None:
    """Limp for 3 s: the robot falls within 1 s and lies on the floor (DESIGN §1's test)."""
    sim = _make(engine, robot)
    zero = np.zeros(len(robot.joint_names))
    fallen = []
    for _ in range(3000):
        sim.step(zero)
        fallen.append(sim.fallen())
    assert not any(fallen[:100])
    first = fallen.index(True)
    assert first < 1000
    assert all(fallen[first:])
    standing_height = sim.standing_pelvis_height_m
    assert sim.pelvis_height_m() < 0.5 * standing_height
    lying = sim.non_sole_floor_contacts()
    assert "trunk" in lying or "pelvis" in lying
    assert sim.foot_contact_bodies() & {"trunk", "pelvis"}


def test_leg_collisions_are_reported_left_leg_first(engine: str, robot: RobotDescription) -> None:
    sim = _make(engine, robot)
    state = sim.reset()
    assert sim.leg_collisions() == []
    crossed = state.joint_positions_rad.copy()
    names = list(robot.joint_names)
    crossed[names.index("left_hip_roll")] = -0.2  # both legs swing inward
    crossed[names.index("right_hip_roll")] = 0.2
    lifted = dataclasses.replace(
        state,
        base_position_in_world_m=state.base_position_in_world_m + np.array([0.0, 0.0, 0.3]),
        joint_positions_rad=crossed,
    )
    sim.set_state(lifted)
    collisions = sim.leg_collisions()
    assert collisions
    for left, right in collisions:
        assert left.startswith("left") and right.startswith("right")
    assert sim.contact_facts().feet_in_contact == (False, False)


def test_contact_facts_follow_step_reset_and_set_state(
    engine: str, robot: RobotDescription
) -> None:
    sim = _make(engine, robot)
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


def _disturbed(engine: str, robot: RobotDescription) -> SimulationBackend:
    return _make(
        engine,
        robot,
        pushes=[Push(80.0, 0.1, 45.0, start_s=0.05)],
        boxes=[BoxThrow(direction_deg=180.0, start_s=0.1, speed_mps=4.0)],
    )


def _trace(sim: SimulationBackend, ticks: int = 300) -> np.ndarray:
    controller = pd_hold(sim)
    state = sim.read_state()
    rows = []
    for _ in range(ticks):
        sim.step(controller(state))
        state = sim.read_state()
        rows.append(
            np.concatenate(
                [
                    state.base_position_in_world_m,
                    state.base_orientation_xyzw,
                    state.joint_positions_rad,
                    state.joint_velocities_radps,
                    *(f.force_in_world_n for f in state.feet.values()),
                ]
            )
        )
    return np.array(rows)


def test_identical_runs_and_resets_are_bit_identical(engine: str, robot: RobotDescription) -> None:
    first_sim = _disturbed(engine, robot)
    first = _trace(first_sim)
    second = _trace(_disturbed(engine, robot))
    assert np.array_equal(first, second)
    assert np.any(first[-1] != first[0])
    first_sim.reset()
    assert np.array_equal(_trace(first_sim), first)
