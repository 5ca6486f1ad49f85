"""Rigid-body dynamics of a described robot, computed with Pinocchio.

:class:`RobotModel` loads the MJCF of a :class:`~.description.RobotDescription` with
``pinocchio.buildModelFromMJCF`` and, once per control tick, :meth:`RobotModel.compute` returns a
:class:`DynamicsSnapshot`: everything the momentum controller needs at one state.

Layout (Pinocchio's): ``q = [p_base_in_world, quat_xyzw, θ]`` (nq = 7 + n) and
``v = [v_base_local, ω_base_local, θ̇]`` (nv = 6 + n), with ``θ`` in
``RobotDescription.joint_names`` order (the MJCF's document order). :func:`.state.to_pinocchio`
builds ``(q, v)`` from a measured :class:`~.state.RobotState`.

Quantities (world frame unless said otherwise):

- centroidal momentum ``h = [l; k] = A_G(q) v``, about the CoM, world axes; its rate is
  ``ḣ = A_G v̇ + Ȧ_G v``, and ``centroidal_bias`` is ``Ȧ_G v`` (the rate at ``v̇ = 0``);
- joint-space dynamics ``M(q) v̇ + b(q, v) = Sᵀ τ + Σ J_iᵀ F_i`` with ``b = C(q, v) v + g(q)``;
  ``M`` includes the joints' armature (reflected rotor inertia), as MuJoCo's does;
- per foot, the sole frame (an MJCF site, x forward, z up) and, in ``LOCAL_WORLD_ALIGNED``
  (origin at the sole, world axes): its twist ``J v``, Jacobian ``J`` and classical acceleration at
  ``v̇ = 0``, ``J̇ v``, so that the sole's classical acceleration is ``J v̇ + J̇ v``.

MJCF bodies carrying several hinges (a 3-DoF hip, a 2-DoF ankle) become one
``JointModelComposite`` in Pinocchio named ``"Composite_<first hinge>"``; the constructor checks
the joint layout against the MJCF body by body, so ``v[6 + k]`` is ``joint_names[k]``.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import InvalidInputError, RobotDescriptionError, UnknownNameError
from ..frozen import frozen_from_fields
from .description import RobotDescription
from .sizes import RobotSizes
from .standing import widest_stance_m

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_COMPOSITE_PREFIX = "Composite_"
# Soles closer than this to flat/level count as lying flat on the ground.
_FLAT_TOLERANCE = 1e-9
#: RobotModel._widest_stance_m's results, by model file, standing pose and feet.
_WIDEST_STANCE_M: dict[tuple[object, ...], float] = {}
BASE_NQ = 7
#: g (m/s²), the one gravity constant of the package (world z up; Pinocchio's and MuJoCo's).
STANDARD_GRAVITY = 9.81
BASE_NV = 6


@dataclass(frozen=True)
class FootKinematics:
    """One foot's sole frame at one state.

    Attributes:
        position_in_world_m: (3,) sole-frame origin (centre of the sole's bottom face).
        rotation_in_world: (3, 3) sole frame -> world.
        velocity_in_world: (6,) ``[linear; angular]`` velocity of the sole frame origin, world
            axes (Pinocchio's LOCAL_WORLD_ALIGNED).
        jacobian: (6, nv) LOCAL_WORLD_ALIGNED Jacobian at the sole origin, rows
            ``[linear; angular]``: ``velocity_in_world = jacobian @ v``.
        hip_position_in_world_m: (3,) origin of the leg's first joint (the hip).
        bias_acceleration: (6,) classical acceleration of the sole frame at ``v̇ = 0`` (``J̇ v``),
            same frame and rows; the sole's classical acceleration is ``J v̇ + J̇ v``.
    """

    position_in_world_m: np.ndarray
    rotation_in_world: np.ndarray
    velocity_in_world: np.ndarray
    jacobian: np.ndarray
    bias_acceleration: np.ndarray
    hip_position_in_world_m: np.ndarray


@dataclass(frozen=True)
class DynamicsSnapshot:
    """Everything the controller needs at one state ``(q, v)`` (Pinocchio layout).

    Attributes:
        q: (nq,) configuration.
        v: (nv,) velocity.
        mass_kg: total mass.
        com_position_in_world_m: (3,) centre of mass.
        com_velocity_in_world_mps: (3,) its velocity (``l / m``).
        centroidal_momentum: (6,) ``h = [l; k] = A_G v``, about the CoM, world axes.
        centroidal_matrix: (6, nv) ``A_G``.
        centroidal_bias: (6,) ``Ȧ_G v``, so that ``ḣ = A_G v̇ + Ȧ_G v``.
        mass_matrix: (nv, nv) full symmetric joint-space inertia ``M`` (armature included).
        nonlinear_effects: (nv,) ``b = C(q, v) v + g(q)``.
        base_rotation_in_world: (3, 3) pelvis -> world.
        feet: sole-frame kinematics keyed by foot name, in the description's foot order.
    """

    q: np.ndarray
    v: np.ndarray
    mass_kg: float
    com_position_in_world_m: np.ndarray
    com_velocity_in_world_mps: np.ndarray
    centroidal_momentum: np.ndarray
    centroidal_matrix: np.ndarray
    centroidal_bias: np.ndarray
    mass_matrix: np.ndarray
    nonlinear_effects: np.ndarray
    base_rotation_in_world: np.ndarray
    feet: dict[str, FootKinematics]


def _mjcf_hinge_groups(mjcf_path: Path) -> list[tuple[str, ...]]:
    """Hinge/slide joints of each MJCF body that has any, bodies in document order."""
    root = ET.parse(mjcf_path).getroot()
    groups = []
    for body in root.iter("body"):
        names = tuple(
            j.attrib["name"]
            for j in body.findall("joint")
            if j.attrib.get("type", "hinge") in ("hinge", "slide") and "name" in j.attrib
        )
        if names:
            groups.append(names)
    return groups


def pinocchio_model_from_mjcf(mjcf_path: Path, robot: str) -> pin.Model:
    """The MJCF as a Pinocchio model whose joint 1 is a free flyer (added if the MJCF has none)."""
    path = str(mjcf_path)
    try:
        model = pin.buildModelFromMJCF(path)
        if model.njoints < 2 or model.joints[1].shortname() != "JointModelFreeFlyer":
            # No <freejoint> on the root body: let Pinocchio add the free flyer.
            model = pin.buildModelFromMJCF(path, pin.JointModelFreeFlyer(), "root")
    except (ValueError, RuntimeError) as exc:
        raise RobotDescriptionError(
            f"{robot}: Pinocchio cannot load {mjcf_path.name}: {exc}"
        ) from exc
    return model


def _load_pinocchio_model(description: RobotDescription) -> pin.Model:
    """The MJCF as a Pinocchio model whose joint 1 is a free flyer carrying the pelvis."""
    model = pinocchio_model_from_mjcf(description.mjcf_path, description.name)
    pelvis = description.pelvis_body
    if not model.existFrame(pelvis) or model.frames[model.getFrameId(pelvis)].parentJoint != 1:
        raise RobotDescriptionError(
            f"{description.name}: the free joint must sit on the pelvis body {pelvis!r} "
            f"(the MJCF's root body must be {pelvis!r})"
        )
    return model


def _check_joint_layout(model: pin.Model, description: RobotDescription) -> None:
    """Raise unless Pinocchio's joints after the free flyer are the MJCF's hinges, in order."""
    groups = _mjcf_hinge_groups(description.mjcf_path)
    flat = tuple(j for group in groups for j in group)
    if flat != description.joint_names:
        raise RobotDescriptionError(
            f"{description.name}: MJCF hinge order {flat} differs from the description's "
            f"joint_names {description.joint_names}"
        )
    pin_joints = list(range(2, model.njoints))
    if len(pin_joints) != len(groups):
        raise RobotDescriptionError(
            f"{description.name}: Pinocchio made {len(pin_joints)} joints after the free flyer "
            f"from {len(groups)} jointed MJCF bodies"
        )
    offset = 0
    for jid, group in zip(pin_joints, groups, strict=True):
        name = model.names[jid]
        allowed_names = {group[0]} if len(group) == 1 else {group[0], _COMPOSITE_PREFIX + group[0]}
        layout_ok = (
            name in allowed_names
            and model.nvs[jid] == len(group)
            and model.nqs[jid] == len(group)
            and model.idx_vs[jid] == BASE_NV + offset
            and model.idx_qs[jid] == BASE_NQ + offset
        )
        if not layout_ok:
            raise RobotDescriptionError(
                f"{description.name}: Pinocchio joint {name!r} (nv={model.nvs[jid]}, "
                f"idx_v={model.idx_vs[jid]}) does not match the MJCF body with hinges {group} "
                f"at velocity index {BASE_NV + offset}"
            )
        offset += len(group)


class RobotModel:
    """Pinocchio model of a :class:`RobotDescription`, with the quantities the controller needs.

    Attributes:
        description: the robot description.
        nq: configuration size (7 + number of joints).
        nv: velocity size (6 + number of joints).
        mass_kg: total mass.
        joint_names: actuated joints; ``q[7 + k]`` and ``v[6 + k]`` belong to ``joint_names[k]``.
        torque_limits_nm: (nv - 6,) symmetric torque limits, joint order.
        joint_position_limits_rad: ``(lower, upper)``, each (nv - 6,), joint order.
        sizes: the robot's sizes, standing (:class:`~.sizes.RobotSizes`): the units of relative
            controller settings.
    """

    def __init__(self, description: RobotDescription) -> None:
        self.description = description
        model = _load_pinocchio_model(description)
        _check_joint_layout(model, description)
        self._model = model
        self._data = model.createData()
        self.nq: int = model.nq
        self.nv: int = model.nv
        self.mass_kg: float = float(pin.computeTotalMass(model))
        self.joint_names: tuple[str, ...] = description.joint_names
        self._joint_index = {name: k for k, name in enumerate(self.joint_names)}
        self.torque_limits_nm = np.array(
            [description.torque_limits_nm[j] for j in self.joint_names], dtype=float
        )
        self.joint_position_limits_rad: tuple[np.ndarray, np.ndarray] = (
            model.lowerPositionLimit[BASE_NQ:].copy(),
            model.upperPositionLimit[BASE_NQ:].copy(),
        )
        #: (nv - 6,) joint speed limits from the description (a URDF's), inf where none.
        self.joint_velocity_limits_radps = np.array(
            [description.joint_velocity_limits_radps.get(j, np.inf) for j in self.joint_names],
            dtype=float,
        )
        self._sole_frames: list[tuple[str, int]] = []
        for foot in description.feet:
            if not model.existFrame(foot.sole_site):
                raise RobotDescriptionError(
                    f"{description.name}: foot {foot.name!r}: no site {foot.sole_site!r} in the "
                    f"MJCF (add <site name={foot.sole_site!r}> at the sole centre)"
                )
            self._sole_frames.append((foot.name, model.getFrameId(foot.sole_site)))
        self._hip_joints = {f.name: self._joint_id(f.leg_joints[0]) for f in description.feet}
        self._zero_acceleration = np.zeros(self.nv)
        self._strictly_lower = np.tri(self.nv, dtype=bool, k=-1)
        self._check_default_pose()
        self._standing_q = self._solve_standing_configuration()
        self.sizes: RobotSizes = self._measure_sizes()

    def _joint_id(self, hinge: str) -> int:
        """Pinocchio joint carrying the MJCF hinge (alone, or first of a composite)."""
        for name in (hinge, _COMPOSITE_PREFIX + hinge):
            if self._model.existJointName(name):
                return int(self._model.getJointId(name))
        raise RobotDescriptionError(f"{self.description.name}: no joint {hinge!r} in the model")

    def straight_leg_lengths_m(self) -> dict[str, float]:
        """Per foot, the hip-to-sole distance with every leg joint at zero (the leg straight)."""
        data = self._model.createData()
        q = pin.neutral(self._model)
        pin.framesForwardKinematics(self._model, data, q)
        return {
            name: float(
                np.linalg.norm(
                    data.oMf[fid].translation - data.oMi[self._hip_joints[name]].translation
                )
            )
            for name, fid in self._sole_frames
        }

    # ----------------------------------------------------------------------------------- indices
    @property
    def pinocchio_model(self) -> pin.Model:
        """The underlying Pinocchio model (read-only use: integrate, neutral, frames)."""
        return self._model

    def joint_velocity_index(self, joint: str) -> int:
        """Index of ``joint`` in ``v`` (``6 + k``); its configuration index is one more."""
        try:
            return BASE_NV + self._joint_index[joint]
        except KeyError:
            raise UnknownNameError("joint", joint, self.joint_names) from None

    def velocity_indices(self, joints: Sequence[str]) -> np.ndarray:
        """Indices in ``v`` of ``joints``, in the order given."""
        return np.array([self.joint_velocity_index(j) for j in joints], dtype=np.intp)

    # ------------------------------------------------------------------------------------ poses
    def default_joint_positions(self) -> np.ndarray:
        """The default standing pose in joint order (0 for joints it does not list)."""
        pose = self.description.default_pose_rad
        return np.array([pose.get(j, 0.0) for j in self.joint_names], dtype=float)

    def standing_configuration(self) -> np.ndarray:
        """Pinocchio ``q`` of the default pose standing: identity base orientation, both soles
        flat at z = 0 and the midpoint of the sole centres at the world origin (x = y = 0)."""
        return self._standing_q.copy()

    def _check_default_pose(self) -> None:
        lower, upper = self.joint_position_limits_rad
        pose = self.default_joint_positions()
        outside = [
            f"{j}={x:.3f} not in [{lo:.3f}, {hi:.3f}]"
            for j, x, lo, hi in zip(self.joint_names, pose, lower, upper, strict=True)
            if not lo <= x <= hi
        ]
        if outside:
            raise RobotDescriptionError(
                f"{self.description.name}: default_pose_rad outside the joint ranges: {outside}"
            )

    def _solve_standing_configuration(self) -> np.ndarray:
        model = self._model
        data = model.createData()
        q = pin.neutral(model)
        q[BASE_NQ:] = self.default_joint_positions()
        pin.framesForwardKinematics(model, data, q)
        placements = [data.oMf[fid] for _, fid in self._sole_frames]
        for (name, _), placement in zip(self._sole_frames, placements, strict=True):
            tilt = float(np.linalg.norm(placement.rotation[:, 2] - np.array([0.0, 0.0, 1.0])))
            if tilt > _FLAT_TOLERANCE:
                raise RobotDescriptionError(
                    f"{self.description.name}: the default pose tilts the {name} sole by "
                    f"{tilt:.2e} rad; choose default_pose_rad so that each sole is flat with an "
                    f"upright pelvis (e.g. hip pitch + knee + ankle pitch = 0)"
                )
        heights = np.array([p.translation[2] for p in placements])
        if np.ptp(heights) > _FLAT_TOLERANCE:
            raise RobotDescriptionError(
                f"{self.description.name}: the default pose puts the soles at different heights "
                f"{heights.round(6).tolist()} m with an upright pelvis; make the legs symmetric"
            )
        midpoint = np.mean([p.translation for p in placements], axis=0)
        q[:3] = -midpoint
        return q

    def _measure_sizes(self) -> RobotSizes:
        """The sizes of :mod:`.sizes`, in the standing configuration."""
        model = self._model
        data = model.createData()
        q = self._standing_q
        com = pin.centerOfMass(model, data, q)
        pin.updateFramePlacements(model, data)
        soles = [data.oMf[fid].translation.copy() for _, fid in self._sole_frames]
        legs = []
        for foot, sole in zip(self.description.feet, soles, strict=True):
            hip = foot.leg_joints[0]
            names = (hip, _COMPOSITE_PREFIX + hip)
            jid = next((j for j in range(model.njoints) if model.names[j] in names), None)
            if jid is None:
                raise RobotDescriptionError(
                    f"{self.description.name}: no Pinocchio joint for hip joint {hip!r}"
                )
            legs.append(float(np.linalg.norm(data.oMi[jid].translation - sole)))
        return RobotSizes(
            mass_kg=self.mass_kg,
            com_height_m=float(com[2]),
            leg_length_m=float(np.mean(legs)),
            stance_width_m=float(np.linalg.norm(soles[0] - soles[-1])),
            sole_length_m=2.0 * min(f.sole_half_length_m for f in self.description.feet),
            sole_width_m=2.0 * min(f.sole_half_width_m for f in self.description.feet),
            gravity_mps2=float(np.linalg.norm(model.gravity.linear)),
            widest_stance_m=self._widest_stance_m(),
        )

    def _widest_stance_m(self) -> float:
        """:func:`.standing.widest_stance_m` of this robot, computed once per process for each
        model file and standing pose (about a second)."""
        feet = self.description.feet
        if len(feet) != 2:
            return math.inf
        key = (
            str(self.description.mjcf_path),
            self._standing_q.tobytes(),
            tuple((f.sole_site, f.leg_joints, f.sole_half_width_m) for f in feet),
        )
        if key not in _WIDEST_STANCE_M:
            _WIDEST_STANCE_M[key] = widest_stance_m(
                self._model,
                self._standing_q,
                [f.sole_site for f in feet],
                [[BASE_NQ + self._joint_index[j] for j in f.leg_joints] for f in feet],
                [f.sole_half_width_m for f in feet],
            )
        return _WIDEST_STANCE_M[key]

    # ---------------------------------------------------------------------------------- compute
    def compute(self, q: np.ndarray, v: np.ndarray, *, hand_over: bool = False) -> DynamicsSnapshot:
        """All dynamics quantities at ``(q, v)`` (Pinocchio layout, see the module docstring).

        The snapshot owns its arrays (none aliases Pinocchio's buffers, which the next call
        overwrites), so snapshots can be kept. ``q`` and ``v`` are copied into it, unless
        ``hand_over`` says they are fresh float arrays the caller gives up (the control tick's,
        from :func:`.state.checked_to_pinocchio`).
        """
        if not hand_over:
            q = np.array(q, dtype=float)
            v = np.array(v, dtype=float)
        if q.shape != (self.nq,) or v.shape != (self.nv,):
            raise InvalidInputError(
                f"q and v must have shapes ({self.nq},) and ({self.nv},), "
                f"got {q.shape} and {v.shape}"
            )
        model, data = self._model, self._data
        # One pass: kinematics (data.v and data.a at v̇ = 0), M (upper triangle), b, joint
        # Jacobians, CoM, A_G (ccrba).
        pin.computeAllTerms(model, data, q, v)
        # dhg = Ȧ_G v from the second-order kinematics computeAllTerms left in data (v̇ = 0),
        # without a second forward pass.
        centroidal_bias = pin.computeCentroidalMomentumTimeVariation(model, data).vector.copy()
        # Pinocchio fills only the upper triangle of M; mirror it (the mask is precomputed).
        mass_matrix = np.where(self._strictly_lower, data.M.T, data.M)
        centroidal_matrix = data.Ag.copy()
        momentum = centroidal_matrix @ v
        nonlinear_effects = data.nle.copy()
        base_rotation = data.oMi[1].rotation.copy()
        feet = {}
        for name, fid in self._sole_frames:
            placement = pin.updateFramePlacement(model, data, fid)
            jacobian = pin.getFrameJacobian(model, data, fid, _LWA)  # a new array
            feet[name] = frozen_from_fields(
                FootKinematics,
                {
                    "position_in_world_m": placement.translation.copy(),
                    "rotation_in_world": placement.rotation.copy(),
                    "velocity_in_world": jacobian @ v,
                    "jacobian": jacobian,
                    "bias_acceleration": pin.getFrameClassicalAcceleration(
                        model, data, fid, _LWA
                    ).vector.copy(),
                    "hip_position_in_world_m": data.oMi[self._hip_joints[name]].translation.copy(),
                },
            )
        return frozen_from_fields(
            DynamicsSnapshot,
            {
                "q": q,
                "v": v,
                "mass_kg": self.mass_kg,
                "com_position_in_world_m": data.com[0].copy(),
                "com_velocity_in_world_mps": momentum[:3] / self.mass_kg,
                "centroidal_momentum": momentum,
                "centroidal_matrix": centroidal_matrix,
                "centroidal_bias": centroidal_bias,
                "mass_matrix": mass_matrix,
                "nonlinear_effects": nonlinear_effects,
                "base_rotation_in_world": base_rotation,
                "feet": feet,
            },
        )


@lru_cache(maxsize=16)
def robot_sizes(robot: str) -> RobotSizes:
    """The sizes of a shipped robot (by name) or of a robot TOML (by path), measured once."""
    from .description import load_robot

    return RobotModel(load_robot(robot)).sizes
