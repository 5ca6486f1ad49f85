"""PyBullet implementation of :class:`~reactive_stepping.sim.backend.SimulationBackend`.

The same robot as MuJoCo's: the description's MJCF is compiled by MuJoCo and written as an exact
URDF (:mod:`.urdf_export`: same masses, inertias, joint axes, limits and collision shapes), which
Bullet loads as one Featherstone multibody with a floating base, in DIRECT mode (no GUI).

Engine set-up (``docs/bullet.md`` says why):

- 1 ms step, no sub-steps, gravity from the MJCF; every joint torque-controlled: the default
  velocity motors are disabled (``VELOCITY_CONTROL`` with force 0) and the torques are applied
  with ``TORQUE_CONTROL`` each step, clipped to the motor limits first; no base damping (Bullet
  adds 0.04 by default), no sleeping, joint damping as in the MJCF (zero for the paper robot).
  MuJoCo's armature (reflected rotor inertia) has no Bullet equivalent and is left out.
- Collisions: each geom keeps MuJoCo's ``contype``/``conaffinity`` as Bullet's collision group
  and mask (PyBullet's filter is MuJoCo's rule: ``group_a & mask_b or group_b & mask_a``); the
  pairs MuJoCo's parent filter excludes are excluded explicitly. Friction: Bullet multiplies the
  two coefficients of a contact; the floor's and the boxes' are 1, the robot's the description's
  ``friction_coefficient``, so that the sole-floor coefficient is the description's. Rigid
  contacts (Bullet's default), no restitution.
- Solver: :class:`BulletSettings` (PyBullet's defaults unless said there).

State: the same :class:`~reactive_stepping.model.state.RobotState` as MuJoCo's backend (DESIGN
§8): the pelvis *frame* origin and orientation (x, y, z, w), its linear velocity in the world
frame and angular velocity in the pelvis frame. Bullet reports the base's *inertial* frame and
both velocities in the world frame; they are converted here.

Foot force/torque sensing, as an ideal 6-axis sensor between foot and sole plate would read it
(static, without the plate's own inertia): the sum of the contact forces the solver applied to
the sole plate's geoms during the step just taken (ground, boxes, the other foot), and their
moment about the sole frame's origin at the start of that step, world axes.

Stepping, so that after :meth:`BulletSimulation.step` every position-dependent query (contacts,
poses, CoM, ``fallen``) describes the new state, as MuJoCo's backend does::

    step(τ): torques <- clip(τ); launch due boxes; pushes as external forces at the body CoMs;
             stepSimulation; foot sensing from the step's contact forces;
             performCollisionDetection (the contact facts of the new state)

Same construction + same torques => bit-identical runs; :meth:`BulletSimulation.reset` builds
the world afresh after a run (Bullet's contact and solver caches survive ``restoreState``).
"""

from __future__ import annotations

import contextlib
import ctypes
import math
import os
import sys
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from ..errors import ControllerError, InvalidInputError, RobotDescriptionError, UnknownNameError
from ..model.description import RobotDescription
from ..model.state import FootSensing, RobotState, to_pinocchio
from .armature import ArmatureCompensation
from .backend import ContactFacts
from .disturbances import BoxThrow, Push, body_or_trunk
from .mismatch import NO_MISMATCH, PlantMismatch
from .urdf_export import UrdfExport, mjcf_to_urdf

#: Standing-height fraction below which the pelvis counts as fallen (DESIGN §1).
FALL_HEIGHT_FRACTION = 0.5
#: Bullet's contacts are rigid: the sole starts exactly on the ground (MuJoCo's soft contacts
#: start 0.5 mm deep, their static penetration).
INITIAL_SOLE_PENETRATION_M = 0.0
#: Parking spot of the first thrown box and spacing between boxes (m), as in MuJoCo's backend.
BOX_PARKING_XY_M = (60.0, 60.0)
BOX_PARKING_SPACING_M = 2.0
#: MuJoCo collision bits of thrown boxes (contype, conaffinity), as in MuJoCo's backend.
BOX_CONTYPE = 1
BOX_CONAFFINITY = 15
#: Half sizes (m) of the floor box, whose top face is the ground z = 0 (it reaches the parked
#: boxes).
FLOOR_HALF_SIZE_M = (200.0, 200.0, 0.5)
#: Friction coefficient of the floor and of the boxes (Bullet multiplies a contact's two).
FLOOR_FRICTION = 1.0
BOX_FRICTION = 1.0


@dataclass(frozen=True)
class BulletSettings:
    """Bullet's solver and contact settings (PyBullet's defaults where not said otherwise).

    Attributes:
        solver_iterations: constraint-solver iterations per step (PyBullet's default 50).
        contact_erp: contact error reduction per step (PyBullet's default 0.08 for multibodies):
            the fraction of a penetration corrected in one step.
        friction_erp: friction anchor error reduction (PyBullet's default 0.2).
        global_cfm: constraint force mixing, a softness (PyBullet's default 0: rigid).
        cone_friction: Bullet's implicit friction cone (PyBullet's default) rather than a
            pyramid of two directions.
        contact_breaking_threshold_m: contacts closer than this are kept in the manifold
            (speculative contacts; Bullet's default 0.02 m).
        armature: give the joints MuJoCo's armature by the torque correction of
            :mod:`.armature` (Bullet has no armature); False simulates the robot without it.
    """

    solver_iterations: int = 50
    contact_erp: float = 0.08
    friction_erp: float = 0.2
    global_cfm: float = 0.0
    cone_friction: bool = True
    contact_breaking_threshold_m: float = 0.02
    armature: bool = True


def _flush_c_stdio() -> None:
    with contextlib.suppress(OSError, AttributeError):  # no C library to ask: nothing to flush
        ctypes.CDLL(None).fflush(None)


@contextmanager
def _silenced(stream: Any) -> Iterator[None]:
    """The file descriptor of ``stream`` (stdout or stderr) to /dev/null meanwhile. PyBullet
    prints its build banner on stderr when imported and load messages on stdout, which would
    mix into ``--json`` output and progress bars."""
    stream.flush()
    try:
        fd = stream.fileno()
    except (AttributeError, OSError, ValueError):  # replaced stream (tests): nothing to do
        yield
        return
    saved = os.dup(fd)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, fd)
        yield
    finally:
        _flush_c_stdio()  # what C's stdio buffered goes to /dev/null too
        os.dup2(saved, fd)
        os.close(saved)
        os.close(devnull)


with _silenced(sys.stderr):
    import pybullet as pb


def _rotation_of(quat_xyzw: Sequence[float]) -> np.ndarray:
    """Rotation matrix of a unit (x, y, z, w) quaternion (plain arithmetic, no Bullet call)."""
    x, y, z, w = quat_xyzw
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _quat_multiply(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, float, float]:
    """Hamilton product a ⊗ b of (x, y, z, w) quaternions."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def _quat_conjugate(q: Sequence[float]) -> tuple[float, float, float, float]:
    x, y, z, w = q
    return (-x, -y, -z, w)


@dataclass(frozen=True)
class _Box:
    throw: BoxThrow
    body_id: int
    target_link: int
    parking_position_m: tuple[float, float, float]


class BulletSimulation:
    """One robot on flat ground in PyBullet, with scheduled pushes and thrown boxes.

    Args:
        description: the robot (its MJCF is converted to URDF, see the module docstring).
        pushes: forces applied at body CoMs at their scheduled times.
        boxes: cubes thrown at the robot at their scheduled times.
        timestep_s: physics step (s).
        settings: Bullet's solver and contact settings.

    The simulation is reset on construction. Call :meth:`close` (or use it as a context manager)
    to free the physics server; it is also freed when the object is collected.
    """

    def __init__(
        self,
        description: RobotDescription,
        pushes: Sequence[Push] = (),
        boxes: Sequence[BoxThrow] = (),
        timestep_s: float = 0.001,
        settings: BulletSettings | None = None,
        mismatch: PlantMismatch = NO_MISMATCH,
    ) -> None:
        self._client = -1
        timestep_s = float(timestep_s)
        if not np.isfinite(timestep_s) or timestep_s <= 0.0 or timestep_s > 0.05:
            raise InvalidInputError(f"timestep_s must be in (0, 0.05] s, got {timestep_s!r}")
        self._description = description
        self._settings = settings or BulletSettings()
        self._timestep = timestep_s
        self._pushes = tuple(pushes)
        for push in self._pushes:
            if not isinstance(push, Push):
                raise InvalidInputError(f"pushes must be Push values, got {push!r}")
        box_throws = tuple(boxes)
        for box in box_throws:
            if not isinstance(box, BoxThrow):
                raise InvalidInputError(f"boxes must be BoxThrow values, got {box!r}")

        # --- the robot as MuJoCo compiles it, and its URDF --------------------------------
        model = mujoco.MjModel.from_xml_path(str(description.mjcf_path))
        self._mj_model = model
        body_names = [model.body(b).name for b in range(1, model.nbody)]
        self._push_bodies = tuple(body_or_trunk(p.body, description) for p in self._pushes)
        self._box_bodies = tuple(body_or_trunk(b.target_body, description) for b in box_throws)
        for body in (*self._push_bodies, *self._box_bodies):
            if body not in body_names:
                raise UnknownNameError("body", body, body_names)
        sites = tuple(f.sole_site for f in description.feet)
        export = mjcf_to_urdf(model, description.pelvis_body, sites, description.name)
        self._export = export

        # --- the physics server -----------------------------------------------------------
        with _silenced(sys.stdout):
            self._client = pb.connect(pb.DIRECT)
        self._box_throws = box_throws
        self._mismatch = mismatch
        self._build_world()
        self._initial = self._compute_initial_state(model)
        self._place_initial()
        self._stepped = False
        self.reset()

    def _build_world(self) -> None:
        """Create the Bullet world afresh (floor, robot, boxes, settings), at the reset state.

        Done at construction and by :meth:`reset` after a run: Bullet keeps contact manifolds,
        warm-start impulses and broadphase pairs that ``restoreState`` does not clear, so only a
        fresh world replays a run bit for bit.
        """
        mismatch = self._mismatch
        cid = self._client
        pb.resetSimulation(physicsClientId=cid)
        model, description, export = self._mj_model, self._description, self._export
        timestep_s, box_throws = self._timestep, self._box_throws
        gravity = model.opt.gravity.tolist()
        pb.setGravity(*gravity, physicsClientId=cid)
        self._gravity = np.array(gravity)
        s = self._settings
        pb.setPhysicsEngineParameter(
            fixedTimeStep=timestep_s,
            numSubSteps=0,
            numSolverIterations=int(s.solver_iterations),
            contactERP=float(s.contact_erp),
            frictionERP=float(s.friction_erp),
            globalCFM=float(s.global_cfm),
            enableConeFriction=int(s.cone_friction),
            contactBreakingThreshold=float(s.contact_breaking_threshold_m),
            deterministicOverlappingPairs=1,
            physicsClientId=cid,
        )
        # the floor is a thick box, not a plane: Bullet's box-box contact gives a sole its four
        # corners at once, where plane-box contact adds one point per step (at most three)
        floor_half = FLOOR_HALF_SIZE_M
        floor_shape = pb.createCollisionShape(
            pb.GEOM_BOX, halfExtents=list(floor_half), physicsClientId=cid
        )
        self._floor = pb.createMultiBody(
            0.0, floor_shape, basePosition=[0.0, 0.0, -floor_half[2]], physicsClientId=cid
        )
        floor_geom = int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor"))
        floor_bits = (
            (int(model.geom_contype[floor_geom]), int(model.geom_conaffinity[floor_geom]))
            if floor_geom >= 0
            else (1, 1)
        )
        pb.changeDynamics(
            self._floor, -1, lateralFriction=FLOOR_FRICTION, restitution=0.0, physicsClientId=cid
        )
        pb.setCollisionFilterGroupMask(self._floor, -1, *floor_bits, physicsClientId=cid)

        with tempfile.TemporaryDirectory(prefix="reactive-stepping-urdf-") as tmp:
            urdf = export.write(Path(tmp), description.name)
            flags = (
                pb.URDF_USE_INERTIA_FROM_FILE
                | pb.URDF_USE_SELF_COLLISION
                | pb.URDF_MAINTAIN_LINK_ORDER
            )
            with _silenced(sys.stdout):
                self._robot = pb.loadURDF(
                    str(urdf), [0.0, 0.0, 1.0], flags=flags, physicsClientId=cid
                )
        robot = self._robot

        # --- names -> Bullet indices ------------------------------------------------------
        self._link_index: dict[str, int] = {export.root_link: -1}
        joint_index: dict[str, int] = {}
        movable: list[int] = []
        for j in range(pb.getNumJoints(robot, physicsClientId=cid)):
            info = pb.getJointInfo(robot, j, physicsClientId=cid)
            self._link_index[info[12].decode()] = j
            if info[2] != pb.JOINT_FIXED:
                joint_index[info[1].decode()] = j
                movable.append(j)
        names = description.joint_names
        missing = [n for n in names if n not in joint_index]
        if missing:
            raise RobotDescriptionError(f"{description.name}: joints not in the URDF: {missing}")
        if len(movable) != len(names):
            extra = sorted(set(joint_index) - set(names))
            raise RobotDescriptionError(f"{description.name}: joints without a motor: {extra}")
        self._joints = [joint_index[n] for n in names]
        self.joint_index = dict(zip(names, self._joints, strict=True))
        self._n_joints = len(names)
        limits = description.torque_limits_nm
        self._torque_limit = np.array([limits[n] for n in names])

        # --- dynamics: no default motors, no damping, no sleeping, friction ----------------
        pb.setJointMotorControlArray(
            robot,
            self._joints,
            pb.VELOCITY_CONTROL,
            targetVelocities=[0.0] * self._n_joints,
            forces=[0.0] * self._n_joints,
            physicsClientId=cid,
        )
        pb.changeDynamics(
            robot,
            -1,
            linearDamping=0.0,
            angularDamping=0.0,
            activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING,
            physicsClientId=cid,
        )
        for link in range(-1, pb.getNumJoints(robot, physicsClientId=cid)):
            pb.changeDynamics(
                robot,
                link,
                lateralFriction=float(
                    description.friction_coefficient
                    if mismatch.friction is None
                    else mismatch.friction
                ),
                spinningFriction=0.0,
                rollingFriction=0.0,
                restitution=0.0,
                physicsClientId=cid,
            )
        # (a changeDynamics call that also sets maxJointVelocity ignores lateralFriction)
        for name, j in zip(names, self._joints, strict=True):
            dof = int(model.jnt_dofadr[model.joint(name).id])
            pb.changeDynamics(
                robot, j, jointDamping=float(model.dof_damping[dof]), physicsClientId=cid
            )
            pb.changeDynamics(robot, j, maxJointVelocity=1e4, physicsClientId=cid)

        # --- geoms: collision bits, MuJoCo's parent filter ---------------------------------
        self._geom_of_link: dict[int, int] = {}
        for g in export.geom_links:
            link = self._link_index[g.link]
            self._geom_of_link[link] = g.geom_id
            pb.setCollisionFilterGroupMask(
                robot, link, g.contype, g.conaffinity, physicsClientId=cid
            )
        self._exclude_parent_pairs(model, export)
        self._geom_names = {
            g.geom_id: g.geom_name for g in export.geom_links
        }  # MuJoCo geom id -> name
        self._robot_geoms = frozenset(self._geom_names)

        # --- feet, pelvis, legs -----------------------------------------------------------
        self._pelvis_link = -1
        self._site_links = [self._link_index[f.sole_site] for f in description.feet]
        self._foot_names = description.foot_names
        sole_geoms: list[frozenset[int]] = []
        sole_links: list[frozenset[int]] = []
        for foot in description.feet:
            site = model.site(foot.sole_site).id
            plate = int(model.site_bodyid[site])
            geoms = frozenset(
                g.geom_id for g in export.geom_links if model.geom_bodyid[g.geom_id] == plate
            )
            if not geoms:
                raise RobotDescriptionError(
                    f"{description.name}: the body of site {foot.sole_site!r} carries no geom"
                )
            sole_geoms.append(geoms)
            sole_links.append(
                frozenset(self._link_index[g.link] for g in export.geom_links if g.geom_id in geoms)
            )
        self._sole_geoms = tuple(sole_geoms)
        self._sole_links = tuple(sole_links)
        self._all_sole_geoms = frozenset().union(*sole_geoms)
        self._link_to_foot = {link: i for i, links in enumerate(sole_links) for link in links}
        self._leg_geoms = [self._leg_geom_set(model, f.leg_joints) for f in description.feet]
        self._mass_links = [
            link
            for link in range(-1, pb.getNumJoints(robot, physicsClientId=cid))
            if pb.getDynamicsInfo(robot, link, physicsClientId=cid)[0] > 0.0
        ]
        if mismatch.mass_scale != 1.0:  # the plant heavier or lighter than described
            for link in self._mass_links:
                info = pb.getDynamicsInfo(robot, link, physicsClientId=cid)
                pb.changeDynamics(
                    robot,
                    link,
                    mass=info[0] * mismatch.mass_scale,
                    localInertiaDiagonal=[i * mismatch.mass_scale for i in info[2]],
                    physicsClientId=cid,
                )
        self._link_masses = np.array(
            [pb.getDynamicsInfo(robot, link, physicsClientId=cid)[0] for link in self._mass_links]
        )
        self._total_mass = float(self._link_masses.sum())
        self._child_links = [link for link in self._mass_links if link >= 0]
        base_info = pb.getDynamicsInfo(robot, -1, physicsClientId=cid)
        self._base_inertial_pos = np.array(base_info[3])
        self._base_inertial_quat = tuple(base_info[4])
        self._base_inertial_identity = (
            not self._base_inertial_pos.any() and self._base_inertial_quat == (0.0, 0.0, 0.0, 1.0)
        )

        # --- disturbances -----------------------------------------------------------------
        self._push_links = tuple(self._link_index[export.body_links[b]] for b in self._push_bodies)
        box_list: list[_Box] = []
        for i, box in enumerate(box_throws):
            park = self._parking_position(i, box)
            edge = box.size_m / 2.0
            shape = pb.createCollisionShape(
                pb.GEOM_BOX, halfExtents=[edge, edge, edge], physicsClientId=cid
            )
            body = pb.createMultiBody(
                box.mass_kg, shape, basePosition=list(park), physicsClientId=cid
            )
            pb.changeDynamics(
                body,
                -1,
                lateralFriction=BOX_FRICTION,
                restitution=0.0,
                linearDamping=0.0,
                angularDamping=0.0,
                activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING,
                physicsClientId=cid,
            )
            pb.setCollisionFilterGroupMask(
                body, -1, BOX_CONTYPE, BOX_CONAFFINITY, physicsClientId=cid
            )
            target = self._link_index[export.body_links[self._box_bodies[i]]]
            box_list.append(_Box(box, body, target, park))
        self._boxes = tuple(box_list)
        self._box_body_ids = {b.body_id: i for i, b in enumerate(self._boxes)}

        # --- armature (:mod:`.armature`) ---------------------------------------------------
        armature = np.array(
            [model.dof_armature[model.jnt_dofadr[model.joint(n).id]] for n in names]
        )
        self._armature: ArmatureCompensation | None = None
        self._sole_frame_of_link: dict[int, int] = {}
        if self._settings.armature and armature.any():
            self._armature = ArmatureCompensation(
                description.mjcf_path, names, armature, mismatch.mass_scale
            )
            for links in self._sole_links:
                for link in links:
                    body = self._mj_model.body(
                        int(self._mj_model.geom_bodyid[self._geom_of_link[link]])
                    ).name
                    self._sole_frame_of_link[link] = self._armature.frame_id(body)

        if hasattr(self, "_initial"):
            self._place_initial()

    # ------------------------------------------------------------------ lifetime
    def close(self) -> None:
        """Disconnect from the physics server (idempotent)."""
        if self._client >= 0:
            with contextlib.suppress(pb.error):  # already gone
                pb.disconnect(physicsClientId=self._client)
            self._client = -1

    def __enter__(self) -> BulletSimulation:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        try:  # noqa: SIM105 - at interpreter shutdown even contextlib may be gone
            self.close()
        except Exception:
            pass

    # ------------------------------------------------------------------ properties
    @property
    def description(self) -> RobotDescription:
        return self._description

    @property
    def engine(self) -> str:
        return "bullet"

    @property
    def client_id(self) -> int:
        """The PyBullet physics client (read it; changing physics breaks determinism)."""
        return self._client

    @property
    def robot_id(self) -> int:
        return self._robot

    @property
    def floor_id(self) -> int:
        return self._floor

    @property
    def urdf(self) -> UrdfExport:
        """The URDF the robot was loaded from."""
        return self._export

    @property
    def settings(self) -> BulletSettings:
        return self._settings

    @property
    def link_index(self) -> dict[str, int]:
        """URDF link name -> Bullet link index (-1: the base)."""
        return dict(self._link_index)

    @property
    def timestep_s(self) -> float:
        return self._timestep

    @property
    def time_s(self) -> float:
        return self._time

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
    def _compute_initial_state(self, model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
        """(base position, joint positions) of the reset pose, from MuJoCo's kinematics: the
        lowest sole-geom point at ``z = -INITIAL_SOLE_PENETRATION_M``, the midpoint of the sole
        sites at x = y = 0 (the same pose as MuJoCo's backend, up to its penetration)."""
        data = mujoco.MjData(model)
        description = self._description
        for name in description.joint_names:
            joint = model.joint(name)
            data.qpos[model.jnt_qposadr[joint.id]] = description.default_pose_rad.get(name, 0.0)
        root = next(
            j
            for j in range(model.njnt)
            if model.jnt_bodyid[j] == model.body(description.pelvis_body).id
            and model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE
        )
        adr = int(model.jnt_qposadr[root])
        data.qpos[adr : adr + 7] = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
        mujoco.mj_kinematics(model, data)
        lowest = math.inf
        for geoms in self._sole_geoms:
            for g in geoms:
                if model.geom_type[g] != mujoco.mjtGeom.mjGEOM_BOX:
                    raise RobotDescriptionError(
                        f"{description.name}: sole geoms must be boxes for the Bullet backend"
                    )
                signs = np.array(
                    [[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
                )
                corners = (
                    data.geom_xpos[g]
                    + (signs * model.geom_size[g]) @ data.geom_xmat[g].reshape(3, 3).T
                )
                lowest = min(lowest, float(corners[:, 2].min()))
        middle = np.mean(
            [data.site_xpos[model.site(f.sole_site).id] for f in description.feet], axis=0
        )
        base = np.array([-middle[0], -middle[1], -lowest - INITIAL_SOLE_PENETRATION_M])
        joints = np.array(
            [description.default_pose_rad.get(n, 0.0) for n in description.joint_names]
        )
        return base, joints

    def _place_initial(self) -> None:
        """Put every body at its reset state (robot standing, boxes parked), at rest."""
        base, joints = self._initial
        self._set_robot(
            base, (0.0, 0.0, 0.0, 1.0), np.zeros(3), np.zeros(3), joints, np.zeros_like(joints)
        )
        for box in self._boxes:
            pb.resetBasePositionAndOrientation(
                box.body_id,
                box.parking_position_m,
                (0.0, 0.0, 0.0, 1.0),
                physicsClientId=self._client,
            )
            pb.resetBaseVelocity(box.body_id, [0.0] * 3, [0.0] * 3, physicsClientId=self._client)

    def reset(self) -> RobotState:
        """Default pose, identity base orientation, soles flat on the ground, at rest, t = 0.

        After a run the world is built afresh (:meth:`_build_world`), so that a run after
        ``reset`` replays bit for bit.
        """
        if self._stepped:
            self._build_world()
            self._stepped = False
        self._time = 0.0
        self._box_launched = [False] * len(self._boxes)
        self._after_teleport()
        self._standing_pelvis_height_m = float(self._base_frame()[0][2])
        self._fall_height_m = FALL_HEIGHT_FRACTION * self._standing_pelvis_height_m
        return self.read_state()

    def set_state(self, state: RobotState) -> None:
        """Put the robot in ``state`` (pose, velocities, time); boxes and pushes keep schedule.

        The foot sensing reads zero until the next step (see :meth:`_after_teleport`).
        """
        if not state.is_finite():
            raise InvalidInputError("set_state: the state has non-finite values")
        n = self._n_joints
        if state.joint_positions_rad.shape != (n,) or state.joint_velocities_radps.shape != (n,):
            raise InvalidInputError(f"set_state: joint arrays must have shape ({n},)")
        self._stepped = True  # the world is no longer the fresh one
        quat = np.asarray(state.base_orientation_xyzw, dtype=float)
        rotation = _rotation_of(quat / np.linalg.norm(quat))
        self._set_robot(
            np.asarray(state.base_position_in_world_m, dtype=float),
            tuple((quat / np.linalg.norm(quat)).tolist()),
            np.asarray(state.base_linear_velocity_in_world_mps, dtype=float),
            rotation @ np.asarray(state.base_angular_velocity_in_base_radps, dtype=float),
            np.asarray(state.joint_positions_rad, dtype=float),
            np.asarray(state.joint_velocities_radps, dtype=float),
        )
        self._time = float(state.time_s)
        self._after_teleport()

    def _set_robot(
        self,
        position: np.ndarray,
        quat_xyzw: tuple[float, ...] | Sequence[float],
        linear_velocity_world: np.ndarray,
        angular_velocity_world: np.ndarray,
        joint_positions: np.ndarray,
        joint_velocities: np.ndarray,
    ) -> None:
        """Base frame pose and twist (world frame) and joints -> Bullet's inertial base frame."""
        cid, robot = self._client, self._robot
        rotation = _rotation_of(quat_xyzw)
        com = position + rotation @ self._base_inertial_pos
        com_quat = _quat_multiply(tuple(quat_xyzw), self._base_inertial_quat)
        pb.resetBasePositionAndOrientation(robot, com.tolist(), com_quat, physicsClientId=cid)
        com_velocity = linear_velocity_world + np.cross(angular_velocity_world, com - position)
        pb.resetBaseVelocity(
            robot, com_velocity.tolist(), angular_velocity_world.tolist(), physicsClientId=cid
        )
        for j, q, qd in zip(
            self._joints, joint_positions.tolist(), joint_velocities.tolist(), strict=True
        ):
            pb.resetJointState(robot, j, q, qd, physicsClientId=cid)

    def _after_teleport(self) -> None:
        """After reset or set_state: contacts at the new state, fresh caches. The foot sensing
        reads zero until the first step: Bullet's contact forces come out of a step's solve,
        and a contact that has just been made gets its first force one step later (MuJoCo's
        backend instead reports the forces its solver finds at the new instant)."""
        self._foot_sensing = {
            name: FootSensing(force_in_world_n=np.zeros(3), torque_at_sole_in_world_nm=np.zeros(3))
            for name in self._foot_names
        }
        self._applied_torques = np.zeros(self._n_joints)
        self._engine_torques = np.zeros(self._n_joints)
        self._new_state()

    def _new_state(self) -> None:
        """After every step, reset or set_state: the contacts of the new state (collision
        detection at it), the sole frames, the measured state; cached until the next change."""
        cid = self._client
        pb.performCollisionDetection(physicsClientId=cid)
        self._contacts = pb.getContactPoints(bodyA=self._robot, physicsClientId=cid)
        self._refresh_site_poses()
        self._contact_cache: ContactFacts | None = None
        self._state = self._measure()

    def _base_frame(self) -> tuple[np.ndarray, tuple[float, float, float, float]]:
        """The pelvis frame origin (world) and orientation (x, y, z, w)."""
        com, com_quat = pb.getBasePositionAndOrientation(self._robot, physicsClientId=self._client)
        quat = _quat_multiply(com_quat, _quat_conjugate(self._base_inertial_quat))
        position = np.array(com) - _rotation_of(quat) @ self._base_inertial_pos
        return position, quat

    def read_state(self) -> RobotState:
        """What the robot measures now (see the module docstring for frames and foot sensing).

        The state is read from Bullet once per step (it also serves the armature correction);
        every call returns the same value until the next step.
        """
        return self._state

    def _measure(self) -> RobotState:
        """The state from Bullet (:meth:`read_state`)."""
        cid, robot = self._client, self._robot
        com, com_quat = pb.getBasePositionAndOrientation(robot, physicsClientId=cid)
        com_velocity, omega = pb.getBaseVelocity(robot, physicsClientId=cid)
        joints = pb.getJointStates(robot, self._joints, physicsClientId=cid)
        if self._base_inertial_identity:
            quat, position, velocity = com_quat, com, com_velocity
        else:  # the pelvis frame from the inertial frame: p = c - R·o, v = v_c - ω × R·o
            quat = _quat_multiply(com_quat, _quat_conjugate(self._base_inertial_quat))
            ox, oy, oz = (_rotation_of(quat) @ self._base_inertial_pos).tolist()
            wx, wy, wz = omega
            position = (com[0] - ox, com[1] - oy, com[2] - oz)
            velocity = (
                com_velocity[0] - (wy * oz - wz * oy),
                com_velocity[1] - (wz * ox - wx * oz),
                com_velocity[2] - (wx * oy - wy * ox),
            )
        # ω in the pelvis frame, Rᵀ ω for the unit quaternion (x, y, z, w), in plain floats:
        # Rᵀ ω = ω + 2 w (ω × u) + 2 u × (u × ω), u = (x, y, z)
        x, y, z, w = quat
        wx, wy, wz = omega
        cx, cy, cz = y * wz - z * wy, z * wx - x * wz, x * wy - y * wx  # u × ω
        local = (
            wx - 2.0 * w * cx + 2.0 * (y * cz - z * cy),
            wy - 2.0 * w * cy + 2.0 * (z * cx - x * cz),
            wz - 2.0 * w * cz + 2.0 * (x * cy - y * cx),
        )
        return RobotState(
            time_s=self._time,
            base_position_in_world_m=np.array(position),
            base_orientation_xyzw=np.array(quat),
            base_linear_velocity_in_world_mps=np.array(velocity),
            base_angular_velocity_in_base_radps=np.array(local),
            joint_positions_rad=np.array([j[0] for j in joints]),
            joint_velocities_radps=np.array([j[1] for j in joints]),
            feet=dict(self._foot_sensing),
        )

    # ------------------------------------------------------------------ stepping
    def step(self, joint_torques_nm: np.ndarray) -> None:
        """One physics step with these joint torques (``description.joint_names`` order).

        Raises:
            InvalidInputError: the torques do not have one value per joint.
            ControllerError: a torque is NaN or infinite.
        """
        tau = np.asarray(joint_torques_nm, dtype=float)
        n = self._n_joints
        if tau.shape != (n,):
            raise InvalidInputError(
                f"joint_torques_nm must have shape ({n},) in description.joint_names order, "
                f"got shape {tau.shape}"
            )
        if not np.isfinite(tau).all():
            bad = np.flatnonzero(~np.isfinite(tau))
            named = {self._description.joint_names[i]: float(tau[i]) for i in bad}
            raise ControllerError(
                f"non-finite joint torques for {list(named)}: got {named} (N·m); every torque "
                "must be a finite number"
            )
        cid, robot = self._client, self._robot
        self._applied_torques = tau.clip(-self._torque_limit, self._torque_limit)
        self._engine_torques = self._with_armature(self._applied_torques)
        pb.setJointMotorControlArray(
            robot,
            self._joints,
            pb.TORQUE_CONTROL,
            forces=self._engine_torques.tolist(),
            physicsClientId=cid,
        )
        t0 = self._time
        if self._boxes:
            self._launch_due_boxes(t0)
        t1 = t0 + self._timestep
        for push, link in zip(self._pushes, self._push_links, strict=True):
            fraction = push.fraction_active_over(t0, t1)
            if fraction > 0.0:
                force = (fraction * push.force_in_world_n).tolist()
                pb.applyExternalForce(
                    robot,
                    link,
                    force,
                    self._link_com(link).tolist(),
                    pb.WORLD_FRAME,
                    physicsClientId=cid,
                )
        pb.stepSimulation(physicsClientId=cid)
        self._stepped = True
        self._time = t1
        self._read_foot_sensors()
        self._new_state()

    @property
    def applied_torques_nm(self) -> np.ndarray:
        """The motor torques of the last step, after clipping to the motor limits."""
        return self._applied_torques.copy()

    @property
    def engine_torques_nm(self) -> np.ndarray:
        """The torques Bullet was given in the last step: the motor torques with the armature
        correction (:mod:`.armature`); equal to :attr:`applied_torques_nm` without armature."""
        return self._engine_torques.copy()

    def _with_armature(self, motor_torques: np.ndarray) -> np.ndarray:
        """The motor torques corrected for the joints' armature (:mod:`.armature`), with the
        soles' touching floor contact points of the current state held still (a robot lying on
        the floor, its other contacts are not held: its run is over, and many contact points on
        a chain of bodies make the held-contact problem inconsistent)."""
        compensation = self._armature
        if compensation is None:
            return motor_torques
        q, v = to_pinocchio(self._state)
        robot, floor, frames = self._robot, self._floor, self._sole_frame_of_link
        held = []
        for cp in self._contacts:
            if cp[8] > 0.0:
                continue
            if cp[1] == robot and cp[2] == floor and cp[3] in frames:
                held.append((frames[cp[3]], np.array(cp[5])))
            elif cp[2] == robot and cp[1] == floor and cp[4] in frames:
                held.append((frames[cp[4]], np.array(cp[6])))
        return compensation.corrected_torques(q, v, motor_torques, held)

    def _launch_due_boxes(self, t_s: float) -> None:
        cid = self._client
        for i, box in enumerate(self._boxes):
            if self._box_launched[i] or not box.throw.launched(t_s):
                continue
            start = box.throw.launch_position_in_world_m(self._link_com(box.target_link))
            pb.resetBasePositionAndOrientation(
                box.body_id, start.tolist(), (0.0, 0.0, 0.0, 1.0), physicsClientId=cid
            )
            pb.resetBaseVelocity(
                box.body_id,
                box.throw.velocity_in_world_mps.tolist(),
                [0.0, 0.0, 0.0],
                physicsClientId=cid,
            )
            self._box_launched[i] = True

    def _link_com(self, link: int) -> np.ndarray:
        """A robot link's centre of mass, world frame (kinematics recomputed first)."""
        if link < 0:
            return np.array(
                pb.getBasePositionAndOrientation(self._robot, physicsClientId=self._client)[0]
            )
        state = pb.getLinkState(
            self._robot, link, computeForwardKinematics=1, physicsClientId=self._client
        )
        return np.array(state[0])

    def _refresh_site_poses(self) -> None:
        states = pb.getLinkStates(
            self._robot, self._site_links, computeForwardKinematics=1, physicsClientId=self._client
        )
        self._site_origins = [s[4] for s in states]
        self._site_positions = [np.array(s[4]) for s in states]
        self._site_rotations = [_rotation_of(s[5]) for s in states]

    def _read_foot_sensors(self) -> None:
        """The contact wrench on each sole plate during the step just taken (module docstring),
        about the sole origin at the start of the step (``_site_positions`` still hold it).

        Plain floats: a dozen contact points per step, where numpy's per-call cost would
        dominate. Bullet's force on body A of a contact point is ``f_n n + f_1 d_1 + f_2 d_2``
        (normal on B, pointing toward A, and the two friction directions).
        """
        n_feet = len(self._foot_names)
        wrench = [[0.0] * 6 for _ in range(n_feet)]
        robot, to_foot = self._robot, self._link_to_foot
        origins = self._site_origins
        for cp in pb.getContactPoints(bodyA=robot, physicsClientId=self._client):
            foot_a = to_foot.get(cp[3]) if cp[1] == robot else None
            foot_b = to_foot.get(cp[4]) if cp[2] == robot else None
            if foot_a is None and foot_b is None:
                continue
            fn, (nx, ny, nz) = cp[9], cp[7]
            f1, (ax, ay, az) = cp[10], cp[11]
            f2, (bx, by, bz) = cp[12], cp[13]
            fx = fn * nx + f1 * ax + f2 * bx
            fy = fn * ny + f1 * ay + f2 * by
            fz = fn * nz + f1 * az + f2 * bz
            (pax, pay, paz), (pbx, pby, pbz) = cp[5], cp[6]
            px, py, pz = 0.5 * (pax + pbx), 0.5 * (pay + pby), 0.5 * (paz + pbz)
            for foot, sign in ((foot_a, 1.0), (foot_b, -1.0)):
                if foot is None:
                    continue
                ox, oy, oz = origins[foot]
                rx, ry, rz = px - ox, py - oy, pz - oz
                gx, gy, gz = sign * fx, sign * fy, sign * fz
                w = wrench[foot]
                w[0] += gx
                w[1] += gy
                w[2] += gz
                w[3] += ry * gz - rz * gy
                w[4] += rz * gx - rx * gz
                w[5] += rx * gy - ry * gx
        self._foot_sensing = {
            name: FootSensing(
                force_in_world_n=np.array(w[:3]), torque_at_sole_in_world_nm=np.array(w[3:])
            )
            for name, w in zip(self._foot_names, wrench, strict=True)
        }

    # ------------------------------------------------------------------ contacts
    def _touching(self) -> list[tuple[int, int, int, int]]:
        """(body A, link A, body B, link B) of every robot contact point touching now
        (distance <= 0), in Bullet's order."""
        return [(cp[1], cp[3], cp[2], cp[4]) for cp in self._contacts if cp[8] <= 0.0]

    def contact_facts(self) -> ContactFacts:
        """Every contact fact of the current state, from one pass over Bullet's contacts
        (geoms are MuJoCo geom ids, as in MuJoCo's backend)."""
        facts = self._contact_cache
        if facts is not None:
            return facts
        robot, floor = self._robot, self._floor
        geom_of = self._geom_of_link
        on_floor: set[int] = set()
        touching_other: set[int] = set()
        legs: list[tuple[str, str]] = []
        first_leg, second_leg = self._leg_geoms if len(self._leg_geoms) >= 2 else (set(), set())
        for body_a, link_a, body_b, link_b in self._touching():
            geom_a = geom_of.get(link_a) if body_a == robot else None
            geom_b = geom_of.get(link_b) if body_b == robot else None
            for geom, other_body in ((geom_a, body_b), (geom_b, body_a)):
                if geom is None:
                    continue
                if other_body == floor:
                    on_floor.add(geom)
                else:
                    touching_other.add(geom)
            if geom_a is not None and geom_b is not None:
                if geom_a in first_leg and geom_b in second_leg:
                    legs.append((self._geom_names[geom_a], self._geom_names[geom_b]))
                elif geom_b in first_leg and geom_a in second_leg:
                    legs.append((self._geom_names[geom_b], self._geom_names[geom_a]))
        facts = ContactFacts(
            feet_in_contact=tuple(not on_floor.isdisjoint(s) for s in self._sole_geoms),
            soles_touching_other_than_floor=tuple(
                not touching_other.isdisjoint(s) for s in self._sole_geoms
            ),
            leg_collisions=tuple(legs),
            robot_floor_geoms=frozenset(on_floor),
            non_sole_on_floor=not on_floor <= self._all_sole_geoms,
        )
        self._contact_cache = facts
        return facts

    def foot_contact_bodies(self) -> frozenset[str]:
        """Names of the robot bodies touching the floor (normally only the sole bodies)."""
        model = self._mj_model
        return frozenset(
            model.body(int(model.geom_bodyid[g])).name
            for g in self.contact_facts().robot_floor_geoms
        )

    def feet_in_contact(self) -> dict[str, bool]:
        """Per foot name: whether one of its sole geoms touches the floor."""
        return dict(zip(self._foot_names, self.contact_facts().feet_in_contact, strict=True))

    def soles_touching_other_than_floor(self) -> dict[str, bool]:
        """Per foot name: whether a sole geom touches anything but the floor."""
        flags = self.contact_facts().soles_touching_other_than_floor
        return dict(zip(self._foot_names, flags, strict=True))

    def non_sole_floor_contacts(self) -> list[str]:
        """Names of the robot geoms other than soles that touch the floor."""
        geoms = self.contact_facts().robot_floor_geoms - self._all_sole_geoms
        return [self._geom_names[g] for g in sorted(geoms)]

    def pelvis_height_m(self) -> float:
        return float(self._base_frame()[0][2])

    def fallen(self) -> bool:
        """Pelvis below 50 % of its standing height, or a non-sole robot geom on the floor."""
        if self.pelvis_height_m() < self._fall_height_m:
            return True
        return self.contact_facts().non_sole_on_floor

    def leg_collisions(self) -> list[tuple[str, str]]:
        """Active contacts between a geom of the first foot's leg and one of the second's,
        as (geom of ``feet[0]``'s leg, geom of ``feet[1]``'s leg) name pairs."""
        return list(self.contact_facts().leg_collisions)

    # ------------------------------------------------------------------ poses
    def sole_positions_in_world_m(self) -> dict[str, np.ndarray]:
        """Per foot name: the sole frame origin, world frame."""
        return {n: p.copy() for n, p in zip(self._foot_names, self._site_positions, strict=True)}

    def sole_rotations_in_world(self) -> dict[str, np.ndarray]:
        """Per foot name: the sole frame's rotation (3, 3), sole -> world."""
        return {n: r.copy() for n, r in zip(self._foot_names, self._site_rotations, strict=True)}

    def sole_corners_in_world_m(self, foot_name: str) -> np.ndarray:
        """The four corners (4, 3) of a sole rectangle (from the description), world frame."""
        if foot_name not in self._foot_names:
            raise UnknownNameError("foot", foot_name, list(self._foot_names))
        i = self._foot_names.index(foot_name)
        corners = self._description.foot(foot_name).sole_corners_in_sole
        return self._site_positions[i] + corners @ self._site_rotations[i].T

    def _mass_link_states(self) -> tuple[np.ndarray, np.ndarray]:
        """CoM positions and velocities (n_mass_links, 3) of the links with mass."""
        cid, robot = self._client, self._robot
        base_pos = pb.getBasePositionAndOrientation(robot, physicsClientId=cid)[0]
        base_vel = pb.getBaseVelocity(robot, physicsClientId=cid)[0]
        states = pb.getLinkStates(
            robot,
            self._child_links,
            computeLinkVelocity=1,
            computeForwardKinematics=1,
            physicsClientId=cid,
        )
        positions = [base_pos] + [s[0] for s in states]
        velocities = [base_vel] + [s[6] for s in states]
        if self._mass_links[0] != -1:  # a massless base
            positions, velocities = positions[1:], velocities[1:]
        return np.array(positions), np.array(velocities)

    def com_position_in_world_m(self) -> np.ndarray:
        """The robot's centre of mass (thrown boxes excluded), world frame."""
        positions, _ = self._mass_link_states()
        return self._link_masses @ positions / self._total_mass

    def com_velocity_in_world_mps(self) -> np.ndarray:
        """The robot's centre-of-mass velocity, world frame."""
        _, velocities = self._mass_link_states()
        return self._link_masses @ velocities / self._total_mass

    def body_com_in_world_m(self, body: str) -> np.ndarray:
        """A body's centre of mass, world frame."""
        if body not in self._export.body_links:
            raise UnknownNameError("body", body, sorted(self._export.body_links))
        return self._link_com(self._link_index[self._export.body_links[body]])

    def box_positions_in_world_m(self) -> list[np.ndarray]:
        """Centre of each thrown box, in construction order."""
        return [
            np.array(pb.getBasePositionAndOrientation(b.body_id, physicsClientId=self._client)[0])
            for b in self._boxes
        ]

    def box_velocities_in_world_mps(self) -> list[np.ndarray]:
        """Linear velocity of each thrown box, in construction order."""
        return [
            np.array(pb.getBaseVelocity(b.body_id, physicsClientId=self._client)[0])
            for b in self._boxes
        ]

    def box_robot_contacts(self) -> list[tuple[int, str]]:
        """(box index, robot body name) of every box touching the robot now."""
        model = self._mj_model
        found: list[tuple[int, str]] = []
        for body_a, link_a, body_b, _link_b in self._touching():
            if body_a == self._robot and body_b in self._box_body_ids:
                geom = self._geom_of_link.get(link_a)
                if geom is not None:
                    body = model.body(int(model.geom_bodyid[geom])).name
                    found.append((self._box_body_ids[body_b], body))
        return found

    def active_pushes(self) -> list[tuple[Push, np.ndarray]]:
        """Pushes acting now, each with its point of application (body CoM, world frame)."""
        t = self.time_s
        return [
            (push, self._link_com(link))
            for push, link in zip(self._pushes, self._push_links, strict=True)
            if push.active(t)
        ]

    # ------------------------------------------------------------------ helpers
    def _exclude_parent_pairs(self, model: mujoco.MjModel, export: UrdfExport) -> None:
        """Disable the geom pairs MuJoCo never collides although their bits would: geoms of one
        welded body, or of a body and its parent (``filterparent``), and ``<exclude>`` pairs."""
        filter_parent = not (model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_FILTERPARENT)
        excluded = {
            (int(sig) >> 16, int(sig) & 0xFFFF) for sig in model.exclude_signature[: model.nexclude]
        }
        geoms = export.geom_links
        for i, a in enumerate(geoms):
            for b in geoms[i + 1 :]:
                bits = (a.contype & b.conaffinity) or (b.contype & a.conaffinity)
                if not bits:
                    continue
                body_a = int(model.geom_bodyid[a.geom_id])
                body_b = int(model.geom_bodyid[b.geom_id])
                weld_a, weld_b = int(model.body_weldid[body_a]), int(model.body_weldid[body_b])
                parent_a = int(model.body_weldid[model.body_parentid[weld_a]])
                parent_b = int(model.body_weldid[model.body_parentid[weld_b]])
                skip = weld_a == weld_b
                if filter_parent and weld_a and weld_b:
                    skip = skip or weld_a == parent_b or weld_b == parent_a
                skip = skip or (body_a, body_b) in excluded or (body_b, body_a) in excluded
                if skip:
                    pb.setCollisionFilterPair(
                        self._robot,
                        self._robot,
                        self._link_index[a.link],
                        self._link_index[b.link],
                        0,
                        physicsClientId=self._client,
                    )

    @staticmethod
    def _leg_geom_set(model: mujoco.MjModel, leg_joints: tuple[str, ...]) -> set[int]:
        """MuJoCo geoms on the bodies moved by these joints (the leg's subtree)."""
        roots = {int(model.jnt_bodyid[model.joint(j).id]) for j in leg_joints}
        in_leg = np.zeros(model.nbody, dtype=bool)
        for body in range(model.nbody):
            in_leg[body] = body in roots or (body > 0 and in_leg[model.body_parentid[body]])
        return {g for g in range(model.ngeom) if in_leg[model.geom_bodyid[g]]}

    @staticmethod
    def _parking_position(index: int, box: BoxThrow) -> tuple[float, float, float]:
        x, y = BOX_PARKING_XY_M
        return (x + BOX_PARKING_SPACING_M * index, y, box.size_m / 2.0)


def describe_engine() -> dict[str, Any]:
    """PyBullet's version facts, for reports."""
    return {"pybullet_api": int(pb.getAPIVersion())}
