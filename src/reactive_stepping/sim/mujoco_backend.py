"""MuJoCo implementation of :class:`~reactive_stepping.sim.backend.SimulationBackend`.

The model is the robot's MJCF, loaded with :class:`mujoco.MjSpec`, plus one free cube per
:class:`~reactive_stepping.sim.disturbances.BoxThrow` (parked far away, resting on the floor,
until its launch). Everything is addressed by name (joint -> qpos/qvel address, joint -> motor,
sensor -> sensordata address), never by position in the MJCF.

Stepping uses MuJoCo's two-phase split so that, after :meth:`MujocoSimulation.step`, every
position- and velocity-dependent quantity (body poses, CoM, contacts) describes the *new* state,
while the force/torque readings are those computed during the step just taken (what a real
sensor sampled at the end of the step reports; the forces at the new instant depend on the
torques not yet chosen):

    step1 has run at the current state (invariant)
    step(τ): ctrl <- τ; launch due boxes (then step1 again); xfrc_applied <- pushes;
             mj_step2 (forces, sensors, integration); read foot sensors; mj_step1 (new state)

``mj_step1`` + ``mj_step2`` is exactly ``mj_step`` for the single-step integrators (Euler,
implicit, implicitfast).

Foot force/torque sensing: MuJoCo's ``force``/``torque`` sensors report, in the site frame, the
interaction wrench between the sole plate (the site's body) and its parent, about the site. The
sign convention, measured in ``tests/sim/test_mujoco_backend.py``: for a robot standing still
the force sensor's z reads ``-(W/2 - m_plate·g)`` in the sole frame, i.e. the sensor gives the
force the *parent exerts on the plate*. The ground reaction on the sole therefore is
``F_grf = -R·f_sensor - m_plate·g`` and its moment about the sole site
``τ_grf = -R·τ_sensor - (c_plate - p_site) × m_plate·g`` (static compensation of the plate's
weight; the plate's inertial forces are neglected, as a real F/T sensor's would be).

Per-tick cost: the bookkeeping around ``mj_step`` (torque check and clip, foot sensing, the
contact facts) is one compiled call each (:mod:`.kernels`), the same arithmetic as this module's
NumPy / Python code, which runs instead with ``REACTIVE_STEPPING_JIT=0`` (and is what the
kernels are tested against, bit for bit). The foot sensing is then computed right after
``mj_step2``, not when first read; a state's arrays are slices of fresh gathers, never views of
MuJoCo's buffers.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from ..errors import ControllerError, InvalidInputError, RobotDescriptionError, UnknownNameError
from ..frozen import frozen_from_fields
from ..model.description import RobotDescription
from ..model.state import FootSensing, RobotState
from . import kernels
from .backend import ContactFacts
from .disturbances import TIME_TOLERANCE_S, BoxThrow, Push, body_or_trunk
from .mismatch import NO_MISMATCH, PlantMismatch

#: Standing-height fraction below which the pelvis counts as fallen (DESIGN §1).
FALL_HEIGHT_FRACTION = 0.5
#: Penetration of the lowest sole point at reset (m); 0 puts it exactly on the ground. A hair
#: of penetration, close to the static one under the robot's weight (about 0.6 mm for the
#: paper humanoid with MuJoCo's default contact softness), makes the sole contacts exist from
#: the first step and lets the robot settle with less bounce.
INITIAL_SOLE_PENETRATION_M = 5e-4
#: Parking spot of the first thrown box and spacing between boxes (m), far from the robot.
BOX_PARKING_XY_M = (60.0, 60.0)
BOX_PARKING_SPACING_M = 2.0
#: Collision bits of thrown boxes: they collide with the floor and every robot group.
BOX_CONTYPE = 1
BOX_CONAFFINITY = 15
BOX_RGBA = (0.85, 0.55, 0.2, 1.0)

#: Whether the per-tick bookkeeping runs the kernels of :mod:`.kernels`
#: (``REACTIVE_STEPPING_JIT=0``: the NumPy / Python code of this module, their reference).
_USE_KERNELS = True
_FLOAT = np.dtype(float)

#: Most floor-geom sets :meth:`MujocoSimulation.contact_facts` keeps for reuse.
_MAX_FLOOR_SETS = 4096
#: Leg-collision pairs the contact kernel's scratch holds at first (it grows when needed).
_LEG_PAIRS_ROOM = 64

_STEP_INTEGRATORS = (
    mujoco.mjtIntegrator.mjINT_EULER,
    mujoco.mjtIntegrator.mjINT_IMPLICIT,
    mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
)


@dataclass(frozen=True)
class _FootIndex:
    """MuJoCo indices of one foot."""

    name: str
    site_id: int
    plate_body_id: int
    force_adr: int
    torque_adr: int
    sole_geom_ids: tuple[int, ...]


@dataclass(frozen=True)
class _BoxIndex:
    throw: BoxThrow
    body_id: int
    geom_id: int
    qpos_adr: int
    qvel_adr: int
    target_body_id: int
    parking_position_m: tuple[float, float, float]


class MujocoSimulation:
    """One robot on flat ground in MuJoCo, with scheduled pushes and thrown boxes.

    Args:
        description: the robot (its MJCF is ``description.mjcf_path``).
        pushes: forces applied at body CoMs at their scheduled times.
        boxes: cubes thrown at the robot at their scheduled times.
        timestep_s: physics step (s), overrides the MJCF's.

    The simulation is reset on construction.
    """

    def __init__(
        self,
        description: RobotDescription,
        pushes: Sequence[Push] = (),
        boxes: Sequence[BoxThrow] = (),
        timestep_s: float = 0.001,
        mismatch: PlantMismatch = NO_MISMATCH,
    ) -> None:
        timestep_s = float(timestep_s)
        if not np.isfinite(timestep_s) or timestep_s <= 0.0 or timestep_s > 0.05:
            raise InvalidInputError(f"timestep_s must be in (0, 0.05] s, got {timestep_s!r}")
        self._description = description
        self._pushes = tuple(pushes)
        for push in self._pushes:
            if not isinstance(push, Push):
                raise InvalidInputError(f"pushes must be Push values, got {push!r}")
        box_throws = tuple(boxes)
        for box in box_throws:
            if not isinstance(box, BoxThrow):
                raise InvalidInputError(f"boxes must be BoxThrow values, got {box!r}")

        spec = mujoco.MjSpec.from_file(str(description.mjcf_path))
        spec.option.timestep = timestep_s
        parking = [self._parking_position(i, b) for i, b in enumerate(box_throws)]
        for i, (box, park) in enumerate(zip(box_throws, parking, strict=True)):
            half = box.size_m / 2.0
            body = spec.worldbody.add_body(name=f"thrown_box_{i}", pos=list(park))
            # explicit inertia (solid cube) and the same mass on the geom, so the box is right
            # whatever the robot MJCF's compiler/inertiafromgeom says
            body.explicitinertial = True
            body.mass = box.mass_kg
            body.inertia = [box.mass_kg * box.size_m**2 / 6.0] * 3
            # MjSpec quirk: an unset ipos is [nan, 0, 0] and then compiles to the body's pos,
            # which would put the box's CoM metres away from its geometry
            body.ipos = [0.0, 0.0, 0.0]
            body.iquat = [1.0, 0.0, 0.0, 0.0]
            body.add_freejoint(name=f"thrown_box_{i}_free")
            body.add_geom(
                name=f"thrown_box_{i}_geom",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[half, half, half],
                mass=box.mass_kg,
                contype=BOX_CONTYPE,
                conaffinity=BOX_CONAFFINITY,
                rgba=list(BOX_RGBA),
            )
        try:
            self._model = spec.compile()
        except ValueError as exc:  # pragma: no cover - the shipped models compile
            raise RobotDescriptionError(f"{description.mjcf_path.name}: {exc}") from exc
        self._spec = spec
        self._data = mujoco.MjData(self._model)
        model = self._model
        if model.opt.integrator not in _STEP_INTEGRATORS:
            raise RobotDescriptionError(
                f"{description.mjcf_path.name}: integrator must be Euler, implicit or "
                "implicitfast (RK4 cannot be split into mj_step1/mj_step2)"
            )

        # --- robot root, joints, motors -------------------------------------------------
        self._pelvis_id = self._body_id(description.pelvis_body)
        root_joints = [
            j
            for j in range(model.njnt)
            if model.jnt_bodyid[j] == self._pelvis_id
            and model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE
        ]
        if len(root_joints) != 1:
            raise RobotDescriptionError(
                f"{description.name}: body {description.pelvis_body!r} must carry one free joint"
            )
        self._root_qpos = int(model.jnt_qposadr[root_joints[0]])
        self._root_dof = int(model.jnt_dofadr[root_joints[0]])

        names = description.joint_names
        joint_ids = [self._named_id(mujoco.mjtObj.mjOBJ_JOINT, n, "joint") for n in names]
        self._joint_ids = np.array(joint_ids, dtype=int)
        self._joint_qpos = np.array([model.jnt_qposadr[j] for j in joint_ids], dtype=int)
        self._joint_dof = np.array([model.jnt_dofadr[j] for j in joint_ids], dtype=int)
        self.joint_qpos_address = dict(zip(names, self._joint_qpos.tolist(), strict=True))
        self.joint_dof_address = dict(zip(names, self._joint_dof.tolist(), strict=True))

        actuator_of_joint: dict[int, int] = {}
        for a in range(model.nu):
            if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT:
                actuator_of_joint[int(model.actuator_trnid[a, 0])] = a
        missing = [n for n, j in zip(names, joint_ids, strict=True) if j not in actuator_of_joint]
        if missing:
            raise RobotDescriptionError(f"{description.name}: joints without a motor: {missing}")
        self._actuator_ids = np.array([actuator_of_joint[j] for j in joint_ids], dtype=int)
        self._gear = model.actuator_gear[self._actuator_ids, 0].copy()
        self._ctrl_low = model.actuator_ctrlrange[self._actuator_ids, 0].copy()
        self._ctrl_high = model.actuator_ctrlrange[self._actuator_ids, 1].copy()
        self.actuator_of_joint = dict(zip(names, self._actuator_ids.tolist(), strict=True))

        self._default_qpos = model.qpos0.copy()
        for joint, angle in description.default_pose_rad.items():
            self._default_qpos[self.joint_qpos_address[joint]] = angle

        # --- bodies, geoms ------------------------------------------------------------
        self._robot_body_mask = model.body_rootid == self._pelvis_id
        self._robot_geom_mask = self._robot_body_mask[model.geom_bodyid]
        self._floor_geom_mask = self._find_floor(model)
        self._apply_mismatch(mismatch)
        self._total_mass = float(model.body_subtreemass[self._pelvis_id])

        feet: list[_FootIndex] = []
        for foot in description.feet:
            site_id = self._named_id(mujoco.mjtObj.mjOBJ_SITE, foot.sole_site, "site")
            plate = int(model.site_bodyid[site_id])
            sole_geoms = tuple(int(g) for g in np.flatnonzero(model.geom_bodyid == plate))
            if not sole_geoms:
                raise RobotDescriptionError(
                    f"{description.name}: the body of site {foot.sole_site!r} carries no geom"
                )
            feet.append(
                _FootIndex(
                    name=foot.name,
                    site_id=site_id,
                    plate_body_id=plate,
                    force_adr=self._sensor_adr(foot.force_sensor, mujoco.mjtSensor.mjSENS_FORCE),
                    torque_adr=self._sensor_adr(foot.torque_sensor, mujoco.mjtSensor.mjSENS_TORQUE),
                    sole_geom_ids=sole_geoms,
                )
            )
        self._feet = tuple(feet)
        self._leg_geom_masks = [self._leg_geom_mask(foot.leg_joints) for foot in description.feet]

        # --- disturbances -----------------------------------------------------------
        self._push_body_ids = tuple(
            self._body_id(body_or_trunk(p.body, description)) for p in self._pushes
        )
        self._push_rows = np.array(sorted(set(self._push_body_ids)), dtype=int)
        box_index: list[_BoxIndex] = []
        for i, (box, park) in enumerate(zip(box_throws, parking, strict=True)):
            body_id = model.body(f"thrown_box_{i}").id
            joint_id = model.joint(f"thrown_box_{i}_free").id
            box_index.append(
                _BoxIndex(
                    throw=box,
                    body_id=int(body_id),
                    geom_id=int(model.geom(f"thrown_box_{i}_geom").id),
                    qpos_adr=int(model.jnt_qposadr[joint_id]),
                    qvel_adr=int(model.jnt_dofadr[joint_id]),
                    target_body_id=self._body_id(body_or_trunk(box.target_body, description)),
                    parking_position_m=park,
                )
            )
        self._boxes = tuple(box_index)
        self._box_launched = [False] * len(self._boxes)

        self._foot_site_ids = np.array([f.site_id for f in self._feet], dtype=int)
        self._foot_plate_ids = np.array([f.plate_body_id for f in self._feet], dtype=int)
        # sensordata addresses (2, n_feet, 3): forces, then torques; one gather reads them all
        self._foot_wrench_adr = np.array(
            [
                [f.force_adr + np.arange(3) for f in self._feet],
                [f.torque_adr + np.arange(3) for f in self._feet],
            ]
        )
        # m_plate * g per foot, as floats: the foot sensing is plain-float arithmetic
        self._plate_weights: list[list[float]] = np.outer(
            model.body_subtreemass[self._foot_plate_ids], model.opt.gravity
        ).tolist()
        self._sensor_snapshot: tuple[np.ndarray, ...] = ()
        self._foot_sensing_cache: dict[str, FootSensing] = {}
        self._foot_sensing_valid = False
        self._contact_cache: ContactFacts | None = None

        # --- per-tick fast paths (see step, read_state, contact_facts) ---------------
        self._timestep = float(model.opt.timestep)  # = timestep_s, read once
        self._unit_gear = bool(np.all(self._gear == 1.0))
        r, d = self._root_qpos, self._root_dof
        self._quat_xyzw_adr = np.array([r + 4, r + 5, r + 6, r + 3])
        # one gather each reads the state: [position, quaternion (x, y, z, w), joints] and
        # [linear velocity, angular velocity, joints]
        self._state_qpos_adr = np.concatenate(
            [np.arange(r, r + 3), self._quat_xyzw_adr, self._joint_qpos]
        )
        self._state_qvel_adr = np.concatenate([np.arange(d, d + 6), self._joint_dof])
        self._n_joints = int(self._joint_ids.size)
        # a push can only act over a step that meets [start - tol, end + tol] (the early exit
        # of Push.fraction_active_over); ten times the tolerance is a margin, not a need
        margin = 10.0 * TIME_TOLERANCE_S
        self._push_terms = tuple(
            (push, body_id, push.force_in_world_n, push.start_s - margin, push.end_s + margin)
            for push, body_id in zip(self._pushes, self._push_body_ids, strict=True)
        )
        self._push_row_list: list[int] = self._push_rows.tolist()
        # MjData hands out the same array objects for its buffers every time: kept, they save
        # an attribute lookup each (their memory never moves during the simulation's life)
        data = self._data
        self._ctrl = data.ctrl
        self._xfrc_applied = data.xfrc_applied
        self._qpos, self._qvel = data.qpos, data.qvel
        self._xpos = data.xpos
        self._sensordata, self._site_xmat = data.sensordata, data.site_xmat
        self._site_xpos, self._subtree_com = data.site_xpos, data.subtree_com
        # the kernels' constants (sim/kernels.py)
        self._gear_low_high = np.array([self._gear, self._ctrl_low, self._ctrl_high])
        self._foot_addresses = np.array(
            [[f.site_id, f.plate_body_id, f.force_adr, f.torque_adr] for f in self._feet],
            dtype=np.int64,
        ).reshape(-1, 4)
        self._plate_weights_n = np.array(self._plate_weights, dtype=float).reshape(-1, 3)
        # R·f by the kernel only where it gives np.matmul's bits (see sim/kernels.py)
        self._kernel_rotation = _USE_KERNELS and kernels.rotation_matches_numpy()
        self._geom_flags = self._contact_geom_flags()
        self._contact_scratch = np.zeros(model.ngeom + 2 * _LEG_PAIRS_ROOM, dtype=np.int64)
        self._floor_sets: dict[int, frozenset[int]] = {}
        self._facts_of_code: dict[int, tuple[tuple[bool, ...], tuple[bool, ...], bool]] = {}
        self._foot_names = tuple(f.name for f in self._feet)
        self._ground_reactions = np.zeros((len(self._feet), 2, 3))
        self._fall_height_m = float("nan")
        # geom id -> flag lists: indexing a Python list is far cheaper than a numpy scalar
        self._is_floor: list[bool] = self._floor_geom_mask.tolist()
        self._is_robot: list[bool] = self._robot_geom_mask.tolist()
        self._sole_geom_sets = tuple(frozenset(f.sole_geom_ids) for f in self._feet)
        self._all_sole_geoms = frozenset(g for f in self._feet for g in f.sole_geom_ids)
        self._leg_flags: list[list[bool]] = [mask.tolist() for mask in self._leg_geom_masks]
        self._geom_names = [self._geom_name(g) for g in range(model.ngeom)]

        self._standing_pelvis_height_m = float("nan")
        self.reset()
        if _USE_KERNELS:  # load the compiled kernels now rather than in the first control tick
            kernels.k_torques_to_ctrl(
                np.empty(0), self._ctrl, self._actuator_ids, self._gear_low_high
            )
            self._kernel_contact_facts()

    # ------------------------------------------------------------------ properties
    @property
    def description(self) -> RobotDescription:
        return self._description

    @property
    def model(self) -> mujoco.MjModel:
        """The compiled MuJoCo model (read it; changing physics fields breaks determinism)."""
        return self._model

    @property
    def data(self) -> mujoco.MjData:
        """The MuJoCo data (read it; write only through this class)."""
        return self._data

    @property
    def timestep_s(self) -> float:
        return float(self._model.opt.timestep)

    @property
    def time_s(self) -> float:
        return float(self._data.time)

    @property
    def total_mass_kg(self) -> float:
        return self._total_mass

    @property
    def pushes(self) -> tuple[Push, ...]:
        return self._pushes

    @property
    def boxes(self) -> tuple[BoxThrow, ...]:
        return tuple(b.throw for b in self._boxes)

    @property
    def standing_pelvis_height_m(self) -> float:
        """Pelvis origin height right after :meth:`reset`."""
        return self._standing_pelvis_height_m

    # ------------------------------------------------------------------ reset / state
    def reset(self) -> RobotState:
        """Default pose, identity base orientation, soles flat on the ground, at rest, t = 0.

        The base position comes from MuJoCo's own kinematics: the lowest sole-geom point is put
        at ``z = -INITIAL_SOLE_PENETRATION_M`` and the midpoint of the sole sites at x = y = 0.
        """
        model, data = self._model, self._data
        mujoco.mj_resetData(model, data)
        qpos = self._default_qpos.copy()
        qpos[self._root_qpos : self._root_qpos + 3] = 0.0
        qpos[self._root_qpos + 3 : self._root_qpos + 7] = (1.0, 0.0, 0.0, 0.0)
        for box in self._boxes:
            qpos[box.qpos_adr : box.qpos_adr + 3] = box.parking_position_m
            qpos[box.qpos_adr + 3 : box.qpos_adr + 7] = (1.0, 0.0, 0.0, 0.0)
        data.qpos[:] = qpos
        mujoco.mj_kinematics(model, data)
        lowest = min(self._lowest_point_z(g) for f in self._feet for g in f.sole_geom_ids)
        middle = np.mean([data.site_xpos[f.site_id] for f in self._feet], axis=0)
        data.qpos[self._root_qpos : self._root_qpos + 3] = (
            -middle[0],
            -middle[1],
            -lowest - INITIAL_SOLE_PENETRATION_M,
        )
        data.qvel[:] = 0.0
        data.ctrl[:] = 0.0
        data.xfrc_applied[:] = 0.0
        self._box_launched = [False] * len(self._boxes)
        mujoco.mj_forward(model, data)
        self._standing_pelvis_height_m = float(data.xpos[self._pelvis_id, 2])
        self._fall_height_m = FALL_HEIGHT_FRACTION * self._standing_pelvis_height_m
        self._read_foot_sensors()
        self._contact_cache = None
        return self.read_state()

    def read_state(self) -> RobotState:
        """What the robot measures now (see the module docstring for the foot sensing)."""
        # One gather per buffer makes fresh arrays (the state never aliases MuJoCo's buffers);
        # the fields are disjoint slices of them.
        q = self._qpos[self._state_qpos_adr]  # position, quaternion (x, y, z, w), joints
        v = self._qvel[self._state_qvel_adr]  # linear, angular velocity, joints
        return frozen_from_fields(  # RobotState(...) without its per-field __init__ (speed)
            RobotState,
            {
                "time_s": float(self._data.time),
                "base_position_in_world_m": q[:3],
                "base_orientation_xyzw": q[3:7],
                "base_linear_velocity_in_world_mps": v[:3],
                "base_angular_velocity_in_base_radps": v[3:6],
                "joint_positions_rad": q[7:],
                "joint_velocities_radps": v[6:],
                "feet": dict(self._foot_sensing()),
            },
        )

    def set_state(self, state: RobotState) -> None:
        """Put the robot in ``state`` (pose, velocities, time); boxes and pushes keep schedule.

        The foot sensing is recomputed at the new state with zero joint torques.
        """
        if not state.is_finite():
            raise InvalidInputError("set_state: the state has non-finite values")
        n = len(self._description.joint_names)
        if state.joint_positions_rad.shape != (n,) or state.joint_velocities_radps.shape != (n,):
            raise InvalidInputError(f"set_state: joint arrays must have shape ({n},)")
        data = self._data
        r, d = self._root_qpos, self._root_dof
        x, y, z, w = np.asarray(state.base_orientation_xyzw, dtype=float)
        quat = np.array([w, x, y, z])
        data.qpos[r : r + 3] = state.base_position_in_world_m
        data.qpos[r + 3 : r + 7] = quat / np.linalg.norm(quat)
        data.qvel[d : d + 3] = state.base_linear_velocity_in_world_mps
        data.qvel[d + 3 : d + 6] = state.base_angular_velocity_in_base_radps
        data.qpos[self._joint_qpos] = state.joint_positions_rad
        data.qvel[self._joint_dof] = state.joint_velocities_radps
        data.time = float(state.time_s)
        data.ctrl[:] = 0.0
        data.xfrc_applied[:] = 0.0
        mujoco.mj_forward(self._model, data)
        self._read_foot_sensors()
        self._contact_cache = None

    # ------------------------------------------------------------------ stepping
    def step(self, joint_torques_nm: np.ndarray) -> None:
        """One physics step with these joint torques (``description.joint_names`` order).

        Raises:
            InvalidInputError: the torques do not have one value per joint.
            ControllerError: a torque is NaN or infinite.
        """
        tau = joint_torques_nm
        if (
            _USE_KERNELS
            and type(tau) is np.ndarray
            and tau.dtype == _FLOAT  # not `is`: numba's arrays carry an equal, distinct dtype
            and tau.ndim == 1
            # check, gear division, clip and scatter into data.ctrl in one call
            and kernels.k_torques_to_ctrl(tau, self._ctrl, self._actuator_ids, self._gear_low_high)
            == kernels.TORQUES_SET
        ):
            pass
        else:  # the NumPy path; it also raises the errors the kernel only detects
            self._torques_to_ctrl(tau)
        model, data = self._model, self._data
        t0 = data.time
        if self._boxes and self._launch_due_boxes(t0):
            mujoco.mj_step1(model, data)  # the boxes moved: redo the position/velocity stages
        if self._pushes:
            xfrc = self._xfrc_applied
            for row in self._push_row_list:
                xfrc[row] = 0.0
            t1 = t0 + self._timestep
            for push, body_id, force, earliest, latest in self._push_terms:
                # = push.mean_force_over(t0, t1); a push not acting would add zeros: skipped
                if t1 >= earliest and t0 <= latest:
                    fraction = push.fraction_active_over(t0, t1)
                    if fraction > 0.0:
                        xfrc[body_id, :3] += fraction * force
        mujoco.mj_step2(model, data)
        self._read_foot_sensors()
        mujoco.mj_step1(model, data)
        self._contact_cache = None

    def _torques_to_ctrl(self, joint_torques_nm: np.ndarray) -> None:
        """Check the torques and write them as controls: ``clip(τ / gear, ctrl range)``."""
        tau = np.asarray(joint_torques_nm, dtype=float)
        n = self._n_joints
        if tau.shape != (n,):
            raise InvalidInputError(
                f"joint_torques_nm must have shape ({n},) in description.joint_names order, "
                f"got shape {tau.shape}"
            )
        if not np.isfinite(tau).all():  # the method: half the cost of np.all(...)
            bad = np.flatnonzero(~np.isfinite(tau))
            named = {self._description.joint_names[i]: float(tau[i]) for i in bad}
            raise ControllerError(
                f"non-finite joint torques for {list(named)}: got {named} (N·m); every torque "
                "must be a finite number"
            )
        ctrl = tau if self._unit_gear else tau / self._gear  # x / 1.0 is x exactly
        self._ctrl[self._actuator_ids] = ctrl.clip(self._ctrl_low, self._ctrl_high)

    def _launch_due_boxes(self, t_s: float) -> bool:
        launched_any = False
        data = self._data
        for i, box in enumerate(self._boxes):
            if self._box_launched[i] or not box.throw.launched(t_s):
                continue
            target = data.xipos[box.target_body_id]
            data.qpos[box.qpos_adr : box.qpos_adr + 3] = box.throw.launch_position_in_world_m(
                target
            )
            data.qpos[box.qpos_adr + 3 : box.qpos_adr + 7] = (1.0, 0.0, 0.0, 0.0)
            data.qvel[box.qvel_adr : box.qvel_adr + 3] = box.throw.velocity_in_world_mps
            data.qvel[box.qvel_adr + 3 : box.qvel_adr + 6] = 0.0
            self._box_launched[i] = True
            launched_any = True
        return launched_any

    def _read_foot_sensors(self) -> None:
        """Keep what the foot sensing needs from the instant just computed (after ``mj_step2``,
        reset or set_state); :meth:`read_state` turns it into :class:`FootSensing` values.

        Kernel path: the ground reactions themselves, (n_feet, 2, 3) [force, moment], one
        :func:`~.kernels.k_ground_reactions` call. NumPy path: a snapshot of the readings and
        poses (gathers return copies, so it survives the next ``mj_step1``; ``take`` is the
        cheaper gather of whole rows), evaluated lazily by :meth:`_foot_sensing`.
        """
        if _USE_KERNELS and self._kernel_rotation:
            self._ground_reactions = kernels.k_ground_reactions(
                self._sensordata,
                self._site_xmat,
                self._site_xpos,
                self._subtree_com,
                self._foot_addresses,
                self._plate_weights_n,
            )
            self._sensor_snapshot = ()
        else:
            sites = self._foot_site_ids
            self._sensor_snapshot = (
                self._sensordata[self._foot_wrench_adr],  # (2, n_feet, 3) forces, torques
                self._site_xmat.take(sites, axis=0),
                self._site_xpos.take(sites, axis=0),
                self._subtree_com.take(self._foot_plate_ids, axis=0),
            )
        self._foot_sensing_valid = False

    def _foot_sensing(self) -> dict[str, FootSensing]:
        """Ground reaction on each sole, from its F/T sensor, in world axes (see module doc)."""
        if self._foot_sensing_valid:
            return self._foot_sensing_cache
        if not self._sensor_snapshot:  # the kernel's ground reactions (a fresh array)
            reactions = self._ground_reactions
            sensing = {
                name: frozen_from_fields(  # FootSensing(...) without its __init__ (speed)
                    FootSensing,
                    {
                        "force_in_world_n": reactions[i, 0],
                        "torque_at_sole_in_world_nm": reactions[i, 1],
                    },
                )
                for i, name in enumerate(self._foot_names)
            }
        else:
            sensing = self._snapshot_foot_sensing()
        self._foot_sensing_cache = sensing
        self._foot_sensing_valid = True
        return sensing

    def _snapshot_foot_sensing(self) -> dict[str, FootSensing]:
        """:meth:`_foot_sensing` from the NumPy path's snapshot of the readings."""
        wrench_site, xmat, site_pos, plate_com = self._sensor_snapshot
        # R·f and R·τ of every foot in one broadcast matmul: each product is the same BLAS
        # matrix-vector call as a foot-by-foot matmul, so the bits are the same
        forces, torques = np.matmul(xmat.reshape(-1, 3, 3), wrench_site[..., None]).tolist()
        levers = (plate_com - site_pos).tolist()
        # The rest in plain floats (a dozen numbers: numpy's per-call cost would dominate), the
        # same IEEE operations as the array formulas F = -R·f - m·g, τ = -R·τ_s - lever × m·g.
        sensing = {}
        for foot, ((fx,), (fy,), (fz,)), ((tx,), (ty,), (tz,)), (lx, ly, lz), (wx, wy, wz) in zip(
            self._feet, forces, torques, levers, self._plate_weights, strict=True
        ):
            sensing[foot.name] = frozen_from_fields(
                FootSensing,
                {
                    "force_in_world_n": np.array((-fx - wx, -fy - wy, -fz - wz)),
                    "torque_at_sole_in_world_nm": np.array(
                        (
                            -tx - (ly * wz - lz * wy),
                            -ty - (lz * wx - lx * wz),
                            -tz - (lx * wy - ly * wx),
                        )
                    ),
                },
            )
        return sensing

    # ------------------------------------------------------------------ queries
    def contact_facts(self) -> ContactFacts:
        """Every contact fact of the current state, from one pass over MuJoCo's contacts.

        Computed on first use after a step, reset or set_state and kept until the next one, so
        the per-tick questions (feet in contact, soles touching objects, leg collisions, fallen)
        share one pass (:func:`~.kernels.k_contact_facts`, or :meth:`_scan_contacts` on the
        NumPy path).
        """
        facts = self._contact_cache
        if facts is None:
            facts = self._kernel_contact_facts() if _USE_KERNELS else self._scan_contacts()
            self._contact_cache = facts
        return facts

    def _kernel_contact_facts(self) -> ContactFacts:
        """:meth:`_scan_contacts` by :func:`~.kernels.k_contact_facts`: one compiled pass; the
        per-code tuples and the floor-geom sets are built once and looked up after."""
        contact = self._data.contact
        geoms, dist = contact.geom, contact.dist
        n_feet = len(self._feet)
        scratch = self._contact_scratch
        code, floor_key, n_floor, n_legs = kernels.k_contact_facts(
            geoms, dist, self._geom_flags, n_feet, scratch
        )
        n_geom = self._geom_flags.shape[0]
        if n_geom + 2 * n_legs > scratch.shape[0]:  # more leg collisions than room: again
            scratch = self._contact_scratch = np.zeros(n_geom + 4 * n_legs, dtype=np.int64)
            code, floor_key, n_floor, n_legs = kernels.k_contact_facts(
                geoms, dist, self._geom_flags, n_feet, scratch
            )
        robot_floor_geoms = self._floor_sets.get(floor_key) if floor_key >= 0 else None
        if robot_floor_geoms is None:
            robot_floor_geoms = frozenset(scratch[:n_floor].tolist())
            if floor_key >= 0 and len(self._floor_sets) < _MAX_FLOOR_SETS:
                self._floor_sets[floor_key] = robot_floor_geoms
        per_code = self._facts_of_code.get(code)
        if per_code is None:
            per_code = self._facts_of_code[code] = (
                tuple([bool(code >> i & 1) for i in range(n_feet)]),
                tuple([bool(code >> (n_feet + i) & 1) for i in range(n_feet)]),
                bool(code >> (2 * n_feet) & 1),
            )
        if n_legs:
            names = self._geom_names
            pairs = scratch[n_geom : n_geom + 2 * n_legs].tolist()
            legs = tuple(
                [(names[a], names[b]) for a, b in zip(pairs[::2], pairs[1::2], strict=True)]
            )
        else:
            legs = ()
        return frozen_from_fields(  # ContactFacts(...) without its per-field __init__ (speed)
            ContactFacts,
            {
                "feet_in_contact": per_code[0],
                "soles_touching_other_than_floor": per_code[1],
                "leg_collisions": legs,
                "robot_floor_geoms": robot_floor_geoms,
                "non_sole_on_floor": per_code[2],
            },
        )

    def _contact_geom_flags(self) -> np.ndarray:
        """Per geom, the ``GEOM_*`` bits of :func:`~.kernels.k_contact_facts`."""
        flags = np.where(self._floor_geom_mask, kernels.GEOM_FLOOR, 0)
        flags |= np.where(self._robot_geom_mask, kernels.GEOM_ROBOT, 0)
        if len(self._leg_geom_masks) >= 2:
            flags |= np.where(self._leg_geom_masks[0], kernels.GEOM_LEG_0, 0)
            flags |= np.where(self._leg_geom_masks[1], kernels.GEOM_LEG_1, 0)
        for i, foot in enumerate(self._feet):
            flags[list(foot.sole_geom_ids)] |= 1 << (kernels.GEOM_SOLE_SHIFT + i)
        return flags.astype(np.int64)

    def _touching_pairs(self) -> list[list[int]]:
        """Geom pairs [g1, g2] of the current contacts that touch (distance <= 0), in order."""
        data = self._data
        if data.ncon == 0:
            return []
        contact = data.contact
        return [
            pair
            for pair, dist in zip(contact.geom.tolist(), contact.dist.tolist(), strict=True)
            if dist <= 0.0
        ]

    def _scan_contacts(self) -> ContactFacts:
        # One plain-Python pass with geom-id -> flag lists: a dozen contacts, so numpy's
        # per-call cost would dominate.
        floor, robot = self._is_floor, self._is_robot
        on_floor: set[int] = set()
        touching_other: set[int] = set()
        legs: list[tuple[int, int]] = []
        first_leg, second_leg = self._leg_flags if len(self._leg_flags) >= 2 else ([], [])
        previous: list[int] = []
        leg: tuple[int, int] | None = None
        for pair in self._touching_pairs():
            # MuJoCo lists the contact points of one geom pair one after the other: a repeat
            # adds nothing but its leg collision again
            if pair != previous:
                previous = pair
                g1, g2 = pair
                floor1, floor2 = floor[g1], floor[g2]
                if floor2:
                    if robot[g1]:
                        on_floor.add(g1)
                else:
                    touching_other.add(g1)
                if floor1:
                    if robot[g2]:
                        on_floor.add(g2)
                else:
                    touching_other.add(g2)
                leg = None
                if first_leg:
                    if first_leg[g1] and second_leg[g2]:
                        leg = (g1, g2)
                    elif first_leg[g2] and second_leg[g1]:
                        leg = (g2, g1)
            if leg is not None:
                legs.append(leg)
        names = self._geom_names
        soles = self._sole_geom_sets
        return ContactFacts(
            feet_in_contact=tuple([not on_floor.isdisjoint(sole) for sole in soles]),
            soles_touching_other_than_floor=tuple(
                [not touching_other.isdisjoint(sole) for sole in soles]
            ),
            leg_collisions=tuple([(names[g1], names[g2]) for g1, g2 in legs]),
            robot_floor_geoms=frozenset(on_floor),
            non_sole_on_floor=not on_floor <= self._all_sole_geoms,
        )

    def foot_contact_bodies(self) -> frozenset[str]:
        """Names of the robot bodies touching the floor (normally only the sole bodies)."""
        model = self._model
        bodies = {int(model.geom_bodyid[g]) for g in self.contact_facts().robot_floor_geoms}
        return frozenset(model.body(b).name for b in bodies)

    def feet_in_contact(self) -> dict[str, bool]:
        """Per foot name: whether one of its sole geoms touches the floor."""
        flags = self.contact_facts().feet_in_contact
        return {f.name: flag for f, flag in zip(self._feet, flags, strict=True)}

    def soles_touching_other_than_floor(self) -> dict[str, bool]:
        """Per foot name: whether one of its sole geoms touches anything but the floor (a thrown
        box lying on the ground, the other foot). The sole's F/T reading then includes that
        force, and the CoP computed from it is not the ground's CoP."""
        flags = self.contact_facts().soles_touching_other_than_floor
        return {f.name: flag for f, flag in zip(self._feet, flags, strict=True)}

    def non_sole_floor_contacts(self) -> list[str]:
        """Names of the robot geoms other than soles that touch the floor."""
        geoms = self.contact_facts().robot_floor_geoms - self._all_sole_geoms
        return [self._geom_names[g] for g in sorted(geoms)]

    def joints_at_limit(self) -> list[str]:
        """Joints held at a position stop now: MuJoCo's active joint-limit constraint rows."""
        data = self._data
        rows = data.efc_type[: data.nefc] == mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT
        if not rows.any():
            return []
        ids = sorted(set(data.efc_id[: data.nefc][rows].tolist()))
        return [mujoco.mj_id2name(self._model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in ids]

    def actuator_torques_nm(self) -> np.ndarray:
        """The joint torques the motors applied in the last step (MuJoCo's actuator forces times
        their gears), in ``description.joint_names`` order."""
        return self._data.actuator_force[self._actuator_ids] * self._gear

    def pelvis_height_m(self) -> float:
        return float(self._xpos[self._pelvis_id, 2])

    def fallen(self) -> bool:
        """Pelvis below 50 % of its standing height, or a non-sole robot geom on the floor."""
        if self._xpos[self._pelvis_id, 2] < self._fall_height_m:  # FALL_HEIGHT_FRACTION of it
            return True
        facts = self._contact_cache
        if facts is not None:
            return facts.non_sole_on_floor
        if _USE_KERNELS:  # only this fact: no need for all of them (speed)
            contact = self._data.contact
            return bool(kernels.k_non_sole_on_floor(contact.geom, contact.dist, self._geom_flags))
        return self.contact_facts().non_sole_on_floor

    def leg_collisions(self) -> list[tuple[str, str]]:
        """Active contacts between a geom of the first foot's leg and one of the second's.

        Each pair is (geom of ``feet[0]``'s leg, geom of ``feet[1]``'s leg). Empty if the
        robot's collision bits exclude leg-leg contacts.
        """
        return list(self.contact_facts().leg_collisions)

    def sole_positions_in_world_m(self) -> dict[str, np.ndarray]:
        """Per foot name: the sole site (centre of the sole's bottom face), world frame."""
        # one gather (a fresh array, not a view of MuJoCo's); its rows go out (zip stops at the
        # names: a strict zip would pay for asking the array for one more row)
        rows = self._site_xpos.take(self._foot_site_ids, axis=0)
        return dict(zip(self._foot_names, rows, strict=False))

    def sole_rotations_in_world(self) -> dict[str, np.ndarray]:
        """Per foot name: the sole frame's rotation (3, 3), sole -> world."""
        return {f.name: self._data.site_xmat[f.site_id].reshape(3, 3).copy() for f in self._feet}

    def sole_corners_in_world_m(self, foot_name: str) -> np.ndarray:
        """The four corners (4, 3) of a sole rectangle (from the description), world frame."""
        foot = self._foot_index(foot_name)
        corners = self._description.foot(foot_name).sole_corners_in_sole
        rotation = self._data.site_xmat[foot.site_id].reshape(3, 3)
        return self._data.site_xpos[foot.site_id] + corners @ rotation.T

    def com_position_in_world_m(self) -> np.ndarray:
        """The robot's centre of mass (thrown boxes excluded), world frame."""
        return self._data.subtree_com[self._pelvis_id].copy()

    def com_velocity_in_world_mps(self) -> np.ndarray:
        """The robot's centre-of-mass velocity, world frame."""
        mujoco.mj_subtreeVel(self._model, self._data)
        return self._data.subtree_linvel[self._pelvis_id].copy()

    def body_com_in_world_m(self, body: str) -> np.ndarray:
        """A body's centre of mass, world frame."""
        return self._data.xipos[self._body_id(body)].copy()

    def box_positions_in_world_m(self) -> list[np.ndarray]:
        """Centre of each thrown box, in construction order."""
        return [self._data.xpos[b.body_id].copy() for b in self._boxes]

    def box_velocities_in_world_mps(self) -> list[np.ndarray]:
        """Linear velocity of each thrown box, in construction order."""
        return [self._data.qvel[b.qvel_adr : b.qvel_adr + 3].copy() for b in self._boxes]

    def box_robot_contacts(self) -> list[tuple[int, str]]:
        """(box index, robot body name) of every box touching the robot now."""
        model = self._model
        geom_to_box = {b.geom_id: i for i, b in enumerate(self._boxes)}
        found: list[tuple[int, str]] = []
        for g1, g2 in self._touching_pairs():
            for box_geom, other in ((g1, g2), (g2, g1)):
                if box_geom in geom_to_box and self._robot_geom_mask[other]:
                    body = model.body(int(model.geom_bodyid[other])).name
                    found.append((geom_to_box[box_geom], body))
        return found

    def active_pushes(self) -> list[tuple[Push, np.ndarray]]:
        """Pushes acting now, each with its point of application (body CoM, world frame)."""
        t = self.time_s
        return [
            (push, self._data.xipos[body_id].copy())
            for push, body_id in zip(self._pushes, self._push_body_ids, strict=True)
            if push.active(t)
        ]

    # ------------------------------------------------------------------ helpers
    def _named_id(self, kind: mujoco.mjtObj, name: str, label: str) -> int:
        index = int(mujoco.mj_name2id(self._model, kind, name))
        if index < 0:
            raise UnknownNameError(label, name, self._names(kind))
        return index

    def _names(self, kind: mujoco.mjtObj) -> list[str]:
        counts = {
            mujoco.mjtObj.mjOBJ_BODY: self._model.nbody,
            mujoco.mjtObj.mjOBJ_JOINT: self._model.njnt,
            mujoco.mjtObj.mjOBJ_SITE: self._model.nsite,
            mujoco.mjtObj.mjOBJ_SENSOR: self._model.nsensor,
            mujoco.mjtObj.mjOBJ_GEOM: self._model.ngeom,
        }
        found = (mujoco.mj_id2name(self._model, kind, i) for i in range(counts[kind]))
        return [n for n in found if n]

    def _body_id(self, name: str) -> int:
        return self._named_id(mujoco.mjtObj.mjOBJ_BODY, name, "body")

    def _sensor_adr(self, name: str, kind: mujoco.mjtSensor) -> int:
        sensor = self._named_id(mujoco.mjtObj.mjOBJ_SENSOR, name, "sensor")
        if self._model.sensor_type[sensor] != kind or self._model.sensor_dim[sensor] != 3:
            raise RobotDescriptionError(
                f"{self._description.name}: sensor {name!r} must be a 3-axis {kind.name}"
            )
        return int(self._model.sensor_adr[sensor])

    def _geom_name(self, geom_id: int) -> str:
        name = mujoco.mj_id2name(self._model, mujoco.mjtObj.mjOBJ_GEOM, geom_id)
        if name:
            return str(name)
        body = self._model.body(int(self._model.geom_bodyid[geom_id])).name
        return f"{body}/geom{geom_id}"

    def _foot_index(self, name: str) -> _FootIndex:
        for foot in self._feet:
            if foot.name == name:
                return foot
        raise UnknownNameError("foot", name, [f.name for f in self._feet])

    def _find_floor(self, model: mujoco.MjModel) -> np.ndarray:
        mask = np.zeros(model.ngeom, dtype=bool)
        floor = int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor"))
        if floor >= 0:
            mask[floor] = True
        else:
            ground_types = (mujoco.mjtGeom.mjGEOM_PLANE, mujoco.mjtGeom.mjGEOM_HFIELD)
            mask[:] = (model.geom_bodyid == 0) & np.isin(model.geom_type, ground_types)
        if not mask.any():
            raise RobotDescriptionError(
                f"{self._description.name}: no floor (a geom named 'floor' or a world plane)"
            )
        return mask

    def _leg_geom_mask(self, leg_joints: tuple[str, ...]) -> np.ndarray:
        """Geoms on the bodies moved by these joints (the leg's subtree)."""
        model = self._model
        roots = {int(model.jnt_bodyid[model.joint(j).id]) for j in leg_joints}
        in_leg = np.zeros(model.nbody, dtype=bool)
        for body in range(model.nbody):  # parents come before children in MuJoCo
            in_leg[body] = body in roots or (body > 0 and in_leg[model.body_parentid[body]])
        return in_leg[model.geom_bodyid]

    def _lowest_point_z(self, geom_id: int) -> float:
        """Lowest world z of a geom (box, sphere, capsule, cylinder, ellipsoid)."""
        model, data = self._model, self._data
        kind = model.geom_type[geom_id]
        size = model.geom_size[geom_id]
        centre = data.geom_xpos[geom_id]
        rotation = data.geom_xmat[geom_id].reshape(3, 3)
        if kind == mujoco.mjtGeom.mjGEOM_BOX:
            signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
            corners = centre + (signs * size) @ rotation.T
            return float(corners[:, 2].min())
        if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
            return float(centre[2] - size[0])
        if kind in (mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_CYLINDER):
            axis_z = abs(rotation[2, 2]) * size[1]
            radial = size[0] * (
                1.0 if kind == mujoco.mjtGeom.mjGEOM_CAPSULE else np.hypot(*rotation[2, :2])
            )
            return float(centre[2] - axis_z - radial)
        if kind == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
            return float(centre[2] - np.linalg.norm(rotation[2, :] * size))
        raise RobotDescriptionError(
            f"{self._description.name}: unsupported sole geom type {mujoco.mjtGeom(kind).name}"
        )

    def _apply_mismatch(self, mismatch: PlantMismatch) -> None:
        """The plant's departures from the description (:mod:`.mismatch`): the robot's link
        masses and inertias scaled, the sole-floor friction set on the floor and the robot's
        geoms (MuJoCo takes the larger of a contact's two coefficients)."""
        model = self._model
        if mismatch.mass_scale != 1.0:
            bodies = np.flatnonzero(self._robot_body_mask)
            model.body_mass[bodies] *= mismatch.mass_scale
            model.body_inertia[bodies] *= mismatch.mass_scale
            mujoco.mj_setConst(model, self._data)
        if mismatch.friction is not None:
            geoms = np.flatnonzero(self._robot_geom_mask | self._floor_geom_mask)
            model.geom_friction[geoms, 0] = mismatch.friction

    @staticmethod
    def _parking_position(index: int, box: BoxThrow) -> tuple[float, float, float]:
        x, y = BOX_PARKING_XY_M
        return (x + BOX_PARKING_SPACING_M * index, y, box.size_m / 2.0)
