"""The closed loop: simulator state -> controller -> torques -> simulator, at 1 kHz.

Disturbances are the simulator's business (given at construction); observers such as a video
recorder are hooks called after every physics step, so the loop itself never changes.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import pinocchio as pin

from ..config import apply_overrides
from ..control.config import ControllerConfig
from ..control.controller import BalanceController, ControlRecord
from ..errors import SimulationDivergedError
from ..model.description import load_robot
from ..model.dynamics import RobotModel
from ..model.state import FootSensing
from ..sim.engines import make_simulation
from ..sim.mismatch import ActuationDelay, SensorNoise
from .scenario import Scenario


class StepHook(Protocol):
    """Called after every physics step (e.g. a video recorder grabbing frames); ``sim`` is the
    scenario engine's backend (a ``MujocoSimulation`` or a ``BulletSimulation``)."""

    def on_step(self, sim: Any, record: ControlRecord) -> None: ...


@dataclass
class RunLog:
    """Per-tick traces of one run (arrays stacked over ticks)."""

    foot_names: tuple[str, ...]
    time_s: list[float] = field(default_factory=list)
    records: list[ControlRecord] = field(default_factory=list)
    torques_nm: list[np.ndarray] = field(default_factory=list)
    measured_cop_m: list[np.ndarray] = field(default_factory=list)  # (n_feet, 3), NaN off contact
    foot_normal_force_n: list[np.ndarray] = field(default_factory=list)
    feet_in_contact: list[np.ndarray] = field(default_factory=list)  # ground truth, (n_feet,)
    #: per foot, a sole touches something other than the floor (its F/T reads that too)
    soles_touching_objects: list[np.ndarray] = field(default_factory=list)
    push_force_n: list[np.ndarray] = field(default_factory=list)
    pelvis_height_m: list[float] = field(default_factory=list)
    leg_collisions: list[tuple[float, tuple[str, str]]] = field(default_factory=list)
    #: the measured state's pelvis orientation (x, y, z, w) and joint positions, per tick
    base_orientation_xyzw: list[np.ndarray] = field(default_factory=list)
    joint_positions_rad: list[np.ndarray] = field(default_factory=list)
    #: posture traces, computed from the two above after the run (:func:`posture_traces`)
    trunk_tilt_rad: np.ndarray = field(default_factory=lambda: np.zeros(0))
    pelvis_tilt_rad: np.ndarray = field(default_factory=lambda: np.zeros(0))
    upper_body_pose_error_rad: np.ndarray = field(default_factory=lambda: np.zeros(0))
    #: CoM height of the robot's standing pose (soles flat on the ground), m
    standing_com_height_m: float = math.nan

    def array(self, name: str) -> np.ndarray:
        return np.asarray(getattr(self, name))

    def record_array(self, attr: str) -> np.ndarray:
        """Stack a record field over ticks (None -> NaN)."""
        values = [getattr(r, attr) for r in self.records]
        shape = next((np.shape(v) for v in values if v is not None), (3,))
        return np.array([np.full(shape, np.nan) if v is None else v for v in values], dtype=float)


@dataclass
class RunOutcome:
    """What a run produced: the log, plus facts taken at the end."""

    scenario: Scenario
    log: RunLog
    fell: bool
    fall_time_s: float | None
    fall_reason: str | None
    total_mass_kg: float
    torque_limits_nm: np.ndarray
    sole_half_sizes_m: dict[str, tuple[float, float]]
    wall_time_s: float
    controller_config: ControllerConfig


def tilt_from_quaternions_rad(quaternions_xyzw: np.ndarray) -> np.ndarray:
    """Per row (x, y, z, w): the angle between the body's z axis and the world's (rad).

    The body z axis' world z component is R₂₂ = 1 − 2 (x² + y²) for a unit quaternion.
    """
    q = np.asarray(quaternions_xyzw, dtype=float).reshape(-1, 4)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    cos_tilt = 1.0 - 2.0 * (q[:, 0] ** 2 + q[:, 1] ** 2)
    return np.arccos(np.clip(cos_tilt, -1.0, 1.0))


def posture_traces(log: RunLog, model: RobotModel) -> None:
    """Fill ``log``'s posture traces from its per-tick pelvis orientations and joint positions.

    Trunk tilt: the trunk body's z axis against the world's, by forward kinematics of the
    logged state (the base position does not change an orientation); pelvis tilt from the base
    quaternion; upper-body error: per tick, the largest |θ − θ_default| over the description's
    upper-body joints; the standing CoM height: that of the default pose with the soles flat at
    z = 0. Done once after the run, so the loop only appends two arrays per tick.
    """
    description = model.description
    pin_model = model.pinocchio_model
    data = pin_model.createData()
    standing_q = model.standing_configuration()
    log.standing_com_height_m = float(pin.centerOfMass(pin_model, data, standing_q)[2])
    n = len(log.joint_positions_rad)
    if n == 0:
        log.trunk_tilt_rad = log.pelvis_tilt_rad = log.upper_body_pose_error_rad = np.zeros(0)
        return
    quaternions = np.asarray(log.base_orientation_xyzw, dtype=float)
    joints = np.asarray(log.joint_positions_rad, dtype=float)
    log.pelvis_tilt_rad = tilt_from_quaternions_rad(quaternions)
    upper = [model.joint_velocity_index(j) - 6 for j in description.upper_body_joints]
    default = model.default_joint_positions()
    if upper:
        log.upper_body_pose_error_rad = np.max(np.abs(joints[:, upper] - default[upper]), axis=1)
    else:
        log.upper_body_pose_error_rad = np.zeros(n)
    if not pin_model.existFrame(description.trunk_body):  # the trunk is the floating base
        log.trunk_tilt_rad = log.pelvis_tilt_rad.copy()
        return
    frame = pin_model.getFrameId(description.trunk_body)
    q = np.zeros(pin_model.nq)
    cos_tilt = np.empty(n)
    for i in range(n):
        q[3:7] = quaternions[i]
        q[7:] = joints[i]
        pin.forwardKinematics(pin_model, data, q)
        cos_tilt[i] = pin.updateFramePlacement(pin_model, data, frame).rotation[2, 2]
    log.trunk_tilt_rad = np.arccos(np.clip(cos_tilt, -1.0, 1.0))


#: Normal force (N) below which a foot's CoP is not defined (NaN).
MIN_COP_FORCE_N = 1.0


def measured_cops(
    state_feet: dict[str, FootSensing],
    foot_names: Sequence[str],
    min_force_n: float = MIN_COP_FORCE_N,
) -> np.ndarray:
    """Per foot, the CoP from its F/T reading: p = o + (−τ_y, τ_x, 0) / f_z (flat ground)."""
    rows = [_cop_in_sole(state_feet[name], min_force_n) for name in foot_names]
    return np.array(rows, dtype=float).reshape(len(foot_names), 3)


def _cop_in_sole(sensing: FootSensing, min_force_n: float) -> tuple[float, float, float]:
    """One foot's CoP relative to its sole origin (NaN below ``min_force_n``), plain floats:
    a few numbers per tick, where numpy's per-call cost would dominate."""
    fz = sensing.normal_force_n
    if fz > min_force_n:
        tau_x, tau_y, _ = sensing.torque_at_sole_in_world_nm.tolist()
        return (-tau_y / fz, tau_x / fz, 0.0)
    return (math.nan, math.nan, math.nan)


def _cops_in_world(
    state_feet: dict[str, FootSensing],
    foot_names: Sequence[str],
    sole_positions: dict[str, np.ndarray],
) -> np.ndarray:
    """:func:`measured_cops` moved from the sole origins to the world frame, z = 0 (n_feet, 3)."""
    rows = []
    for name in foot_names:
        x, y, _ = _cop_in_sole(state_feet[name], MIN_COP_FORCE_N)
        sole_x, sole_y, _ = sole_positions[name].tolist()
        rows.append((x + sole_x, y + sole_y, 0.0))
    return np.array(rows, dtype=float).reshape(len(foot_names), 3)


#: Beyond these the simulation has diverged (a humanoid on the ground at 1 kHz never gets
#: there): the pelvis' speed (m/s) or angular speed (rad/s), a joint's speed (rad/s), the
#: pelvis farther than this from where it started (m), or the pelvis above this height (m).
DIVERGED_BASE_SPEED_MPS = 30.0
DIVERGED_BASE_ANGULAR_SPEED_RADPS = 100.0
DIVERGED_JOINT_SPEED_RADPS = 500.0
DIVERGED_DISTANCE_M = 50.0
DIVERGED_HEIGHT_M = 20.0


def check_diverged(state: Any, previous_time_s: float, start_xy: np.ndarray) -> None:
    """Raise :class:`SimulationDivergedError` if ``state`` is not a state a robot can be in:
    non-finite values, time gone back (the engine reset itself), or speeds and distances past
    the limits above."""
    t = float(state.time_s)
    base = state.base_position_in_world_m
    problem = None
    if not state.is_finite():
        problem = "non-finite state"
    elif t <= previous_time_s:
        problem = f"time went back from {previous_time_s:.4f} s (the engine reset itself)"
    elif float(np.linalg.norm(state.base_linear_velocity_in_world_mps)) > DIVERGED_BASE_SPEED_MPS:
        speed = float(np.linalg.norm(state.base_linear_velocity_in_world_mps))
        problem = f"pelvis speed {speed:.3g} m/s (> {DIVERGED_BASE_SPEED_MPS:g})"
    elif (
        float(np.linalg.norm(state.base_angular_velocity_in_base_radps))
        > DIVERGED_BASE_ANGULAR_SPEED_RADPS
    ):
        problem = f"pelvis angular speed > {DIVERGED_BASE_ANGULAR_SPEED_RADPS:g} rad/s"
    elif float(np.max(np.abs(state.joint_velocities_radps), initial=0.0)) > (
        DIVERGED_JOINT_SPEED_RADPS
    ):
        problem = f"a joint speed > {DIVERGED_JOINT_SPEED_RADPS:g} rad/s"
    elif (
        float(np.linalg.norm(base[:2] - start_xy)) > DIVERGED_DISTANCE_M
        or abs(float(base[2])) > DIVERGED_HEIGHT_M
    ):
        problem = f"pelvis at {np.round(base, 2).tolist()} m"
    if problem is not None:
        raise SimulationDivergedError(
            f"the simulation diverged at t = {t:.3f} s ({problem}); no result is reported"
        )


def build_controller(
    scenario: Scenario, config: ControllerConfig | None = None
) -> BalanceController:
    """The scenario's controller on its robot (config: defaults + the scenario's overrides).

    Kind "capture-point" is the trajectory-based baseline; its own parameters are overridden
    with ``capture_point.<key>`` entries (see ``CapturePointConfig``).
    """
    from ..control.behaviors.capture_point import CapturePointController, split_overrides

    base = config or ControllerConfig()
    overrides, cp_overrides = split_overrides(scenario.config_overrides)
    cfg = apply_overrides(base, overrides)
    model = RobotModel(load_robot(scenario.robot))
    if scenario.controller == "capture-point":
        return CapturePointController(model, cfg, cp_overrides)
    return BalanceController(model, cfg, kind=scenario.controller)


def run_scenario(
    scenario: Scenario,
    config: ControllerConfig | None = None,
    hooks: Sequence[StepHook] = (),
    controller: BalanceController | None = None,
) -> RunOutcome:
    """Simulate ``scenario`` in its engine (MuJoCo or Bullet) under the balance controller.

    With a plant mismatch (``scenario.mismatch``), the engine simulates the departed robot, the
    controller reads the noisy sensors and its torques reach the motors late; the log keeps
    the true state."""
    description = load_robot(scenario.robot)
    ctrl = controller or build_controller(scenario, config)
    mismatch = scenario.mismatch
    sim = make_simulation(
        scenario.engine,
        description,
        pushes=scenario.pushes,
        boxes=scenario.boxes,
        mismatch=mismatch,
    )
    sensors = SensorNoise(mismatch) if mismatch.noisy else None
    motors = ActuationDelay(mismatch.delay_steps(sim.timestep_s))
    state = sim.reset()
    ctrl.reset()
    start_xy = np.array(state.base_position_in_world_m[:2], dtype=float)
    previous_time = -math.inf
    feet = description.foot_names
    log = RunLog(foot_names=feet)
    n_steps = round(scenario.sim_time_s / sim.timestep_s)
    fall_time: float | None = None
    fall_reason: str | None = None
    push_forces = [(push, push.force_in_world_n) for push in scenario.pushes]
    wall0 = time.perf_counter()
    for _ in range(n_steps):
        out = ctrl.step(state if sensors is None else sensors.measure(state))
        sim.step(motors.apply(out.torques_nm))
        state = sim.read_state()
        try:
            check_diverged(state, previous_time, start_xy)
        except SimulationDivergedError:
            if fall_time is None:
                raise
            # Fallen already, on valid states: the fall is the result. What the engine does
            # with a robot flailing on the floor afterwards (Bullet can blow up there) is not
            # simulated on; the run ends at the last valid tick.
            break
        previous_time = float(state.time_s)
        log.time_s.append(state.time_s)
        log.records.append(out.record)
        log.torques_nm.append(out.torques_nm)
        log.measured_cop_m.append(_cops_in_world(state.feet, feet, sim.sole_positions_in_world_m()))
        log.foot_normal_force_n.append(np.array([state.feet[f].normal_force_n for f in feet]))
        contacts = sim.contact_facts()  # one pass over the contacts for all of this tick's facts
        log.feet_in_contact.append(np.array(contacts.feet_in_contact))
        log.soles_touching_objects.append(np.array(contacts.soles_touching_other_than_floor))
        log.push_force_n.append(
            sum((force for push, force in push_forces if push.active(state.time_s)), np.zeros(3))
        )
        log.pelvis_height_m.append(float(state.base_position_in_world_m[2]))
        log.base_orientation_xyzw.append(state.base_orientation_xyzw)  # fresh arrays per read
        log.joint_positions_rad.append(state.joint_positions_rad)
        for pair in contacts.leg_collisions:
            log.leg_collisions.append((state.time_s, pair))
        for hook in hooks:
            hook.on_step(sim, out.record)
        if fall_time is None and sim.fallen():
            fall_time = state.time_s
            fall_reason = f"pelvis at {sim.pelvis_height_m():.3f} m; on the ground: " + (
                ", ".join(sim.non_sole_floor_contacts()) or "soles only"
            )
        if fall_time is not None and state.time_s - fall_time >= scenario.stop_on_fall_s:
            break
    wall = time.perf_counter() - wall0
    posture_traces(log, ctrl.model)
    return RunOutcome(
        scenario=scenario,
        log=log,
        fell=fall_time is not None,
        fall_time_s=fall_time,
        fall_reason=fall_reason,
        total_mass_kg=sim.total_mass_kg,
        torque_limits_nm=ctrl.model.torque_limits_nm,
        sole_half_sizes_m={
            f.name: (f.sole_half_length_m, f.sole_half_width_m) for f in description.feet
        },
        wall_time_s=wall,
        controller_config=ctrl.config,
    )
