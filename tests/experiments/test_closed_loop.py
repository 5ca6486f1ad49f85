"""The closed loop's per-tick log: the same values as the simulator's per-question methods."""

from __future__ import annotations

import numpy as np

from reactive_stepping.control.controller import ControlRecord
from reactive_stepping.experiments.closed_loop import measured_cops, run_scenario
from reactive_stepping.experiments.metrics import summary
from reactive_stepping.experiments.scenario import Scenario
from reactive_stepping.model.description import load_robot
from reactive_stepping.model.state import FootSensing
from reactive_stepping.sim.disturbances import Push
from reactive_stepping.sim.mujoco_backend import MujocoSimulation


def _array_cops(feet: dict[str, FootSensing], names: tuple[str, ...]) -> np.ndarray:
    """The CoP formula p = (−τ_y, τ_x, 0) / f_z with numpy arrays, NaN below 1 N."""
    out = np.full((len(names), 3), np.nan)
    for i, name in enumerate(names):
        fz = feet[name].normal_force_n
        if fz > 1.0:
            tau = feet[name].torque_at_sole_in_world_nm
            out[i] = np.array([-tau[1] / fz, tau[0] / fz, 0.0])
    return out


def test_measured_cops_formula_and_undefined_feet() -> None:
    feet = {
        "left": FootSensing(np.array([1.0, 2.0, 300.0]), np.array([4.5, -7.25, 0.3])),
        "right": FootSensing(np.array([0.0, 0.0, 0.5]), np.array([1.0, 1.0, 1.0])),
        "air": FootSensing(np.array([0.0, 0.0, -3.0]), np.zeros(3)),
    }
    names = ("left", "right", "air")
    cops = measured_cops(feet, names)
    assert cops.shape == (3, 3)
    assert np.array_equal(cops, _array_cops(feet, names), equal_nan=True)
    assert np.array_equal(cops[0], [7.25 / 300.0, 4.5 / 300.0, 0.0])
    assert np.isnan(cops[1:]).all()
    assert measured_cops(feet, ()).shape == (0, 3)


ARRAY_FIELDS = (
    "measured_cop_m",
    "foot_normal_force_n",
    "feet_in_contact",
    "soles_touching_objects",
    "push_force_n",
)


class _Expected:
    """A hook computing, each tick, what the log should hold, from the per-question methods and
    the formulas written with arrays."""

    def __init__(self, pushes: tuple[Push, ...]) -> None:
        self.pushes = pushes
        self.arrays: dict[str, list[np.ndarray]] = {field: [] for field in ARRAY_FIELDS}
        self.pelvis_height_m: list[float] = []
        self.leg_collisions: list[tuple[float, tuple[str, str]]] = []

    def on_step(self, sim: MujocoSimulation, record: ControlRecord) -> None:
        state = sim.read_state()
        names = sim.description.foot_names
        cops = _array_cops(state.feet, names)
        positions = sim.sole_positions_in_world_m()
        for i, name in enumerate(names):
            cops[i] += positions[name]
            cops[i, 2] = 0.0
        contact, other = sim.feet_in_contact(), sim.soles_touching_other_than_floor()
        push = np.zeros(3)
        for p in self.pushes:
            if p.active(state.time_s):
                push = push + p.force_in_world_n
        row = (
            cops,
            np.array([state.feet[f].normal_force_n for f in names]),
            np.array([contact[f] for f in names]),
            np.array([other[f] for f in names]),
            push,
        )
        for field, value in zip(ARRAY_FIELDS, row, strict=True):
            self.arrays[field].append(value)
        self.pelvis_height_m.append(float(state.base_position_in_world_m[2]))
        self.leg_collisions += [(state.time_s, pair) for pair in sim.leg_collisions()]


def test_run_log_matches_the_simulator_queries_bit_for_bit() -> None:
    pushes = (Push(150.0, 0.2, 90.0, start_s=0.1), Push(40.0, 0.0015, 180.0, start_s=0.2003))
    scenario = Scenario(
        robot="paper_humanoid", controller="stepping", sim_time_s=0.4, pushes=pushes
    )
    expected = _Expected(pushes)
    log = run_scenario(scenario, hooks=[expected]).log
    assert len(log.time_s) == len(expected.pelvis_height_m) == 400
    for field in ARRAY_FIELDS:
        for logged, want in zip(getattr(log, field), expected.arrays[field], strict=True):
            assert logged.dtype == want.dtype and logged.shape == want.shape, field
            assert np.array_equal(logged, want, equal_nan=True), field
    assert log.pelvis_height_m == expected.pelvis_height_m
    assert log.leg_collisions == expected.leg_collisions
    assert any(np.any(f) for f in log.push_force_n)


class _Posture:
    """A hook reading the trunk's and the pelvis' z axes and the joint positions from MuJoCo."""

    def __init__(self) -> None:
        self.trunk_cos: list[float] = []
        self.pelvis_cos: list[float] = []
        self.joints: list[np.ndarray] = []

    def on_step(self, sim: MujocoSimulation, record: ControlRecord) -> None:
        d = sim.description
        for body, out in ((d.trunk_body, self.trunk_cos), (d.pelvis_body, self.pelvis_cos)):
            out.append(float(sim.data.body(body).xmat.reshape(3, 3)[2, 2]))
        self.joints.append(sim.read_state().joint_positions_rad.copy())


def test_posture_traces_agree_with_the_simulator() -> None:
    scenario = Scenario(
        controller="postural", sim_time_s=0.6, pushes=(Push(60.0, 0.3, 45.0, start_s=0.05),)
    )
    posture = _Posture()
    outcome = run_scenario(scenario, hooks=[posture])
    log = outcome.log
    trunk = np.arccos(np.clip(posture.trunk_cos, -1.0, 1.0))
    pelvis = np.arccos(np.clip(posture.pelvis_cos, -1.0, 1.0))
    assert np.degrees(trunk.max()) > 1.0  # the push tilts the trunk: a test of something
    assert np.allclose(log.trunk_tilt_rad, trunk, atol=1e-6)
    assert np.allclose(log.pelvis_tilt_rad, pelvis, atol=1e-6)
    robot = load_robot(outcome.scenario.robot)
    upper = [robot.joint_names.index(j) for j in robot.upper_body_joints]
    default = np.array([robot.default_pose_rad.get(j, 0.0) for j in robot.joint_names])
    error = np.max(np.abs(np.asarray(posture.joints)[:, upper] - default[upper]), axis=1)
    assert np.allclose(log.upper_body_pose_error_rad, error, atol=1e-12)
    # the standing CoM height: the first tick's, within the settling of the contacts (< 1 mm)
    assert abs(log.records[0].com_position_m[2] - log.standing_com_height_m) < 1e-3


def test_standing_still_is_recovered_upright() -> None:
    """Unpushed, 2 s: upright and still over the last 0.5 s, from the start."""
    result = summary(run_scenario(Scenario(controller="postural", sim_time_s=2.0)))
    assert result["recovered"], result["recovery_checks"]
    assert result["survived"]
    assert result["final_trunk_tilt_deg"] < 5.0
    assert result["final_pelvis_tilt_deg"] < 5.0
    assert result["upper_body_pose_error_deg"] < 10.0
    assert abs(result["com_height_error"]) < 0.05
    assert result["settle_time_s"] is not None and 0.0 <= result["settle_time_s"] <= 0.5
    assert result["steps"] == 0 and result["foot_events"] == []
