"""An exact URDF of a robot, written from MuJoCo's compiled model of its MJCF.

Bullet loads URDF, not this project's MJCF. The URDF is generated from ``mujoco.MjModel`` (what
MuJoCo itself simulates, after its compiler has resolved defaults, classes, ``fromto`` capsules
and frames), so both engines read the same numbers:

- **Bodies.** Each MJCF body becomes a URDF link of the same name, whose frame is the MJCF
  body frame (or, for a body whose last hinge has an anchor off its origin, a frame at that anchor
  with everything in the body shifted accordingly). Mass, centre of mass and the principal
  inertia (``body_ipos``, ``body_iquat``, ``body_inertia``) are copied, the principal axes given as
  the inertial origin's rpy.
- **Joints.** A body with several hinges (a 3-DoF hip) is a chain in MJCF: MuJoCo applies the
  hinges in order, each about its axis in the frame the previous ones rotated, about its anchor.
  That is a URDF chain of single-axis joints through massless intermediate links
  ``<body>__<joint>`` (frames at the anchors), the same joint names, axes, ranges. A body without
  a joint is welded to its parent (a ``fixed`` joint; the sole plates). The root's free joint is
  left out: a URDF root link is a floating base when loaded so.
- **Geometry.** Every colliding geom (``contype`` or ``conaffinity`` non-zero) keeps its MuJoCo
  shape: box, sphere, cylinder, capsule (URDF ``<capsule>``, a Bullet extension; MuJoCo's
  ``size`` is radius and half-length, URDF's radius and length), or mesh (written as an OBJ of the
  compiled vertices). The first geom of a body is on the body's link; each further one on a
  massless link fixed to it, ``<body>__geom_<geom>``, so that the engine reports contacts geom
  by geom, as MuJoCo does.
- **Sites** that a robot description names (the sole frames) become massless fixed links of the
  site's name, so that the engine and Pinocchio see the sole frame as a link frame.
- **Limits and dynamics.** ``limit`` lower/upper from ``jnt_range`` (``continuous`` when not
  limited), effort from the joint's motor (``ctrlrange`` × gear), ``dynamics`` damping and
  friction from ``dof_damping`` / ``dof_frictionloss``. Armature (``dof_armature``) has no URDF
  field; it is returned in :attr:`UrdfExport.armature` for the engine to handle (Bullet cannot:
  ``docs/bullet.md``).

What is not in the URDF is returned beside it (:class:`UrdfExport`): the MuJoCo collision bits
and friction of each geom link, and which MuJoCo geom each link carries.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from ..errors import RobotDescriptionError

#: Below this an anchor, a position or an angle counts as zero (m, rad): keeps the URDF tidy.
_ZERO = 1e-12
_FREE = int(mujoco.mjtJoint.mjJNT_FREE)
_HINGE = int(mujoco.mjtJoint.mjJNT_HINGE)
_SLIDE = int(mujoco.mjtJoint.mjJNT_SLIDE)


@dataclass(frozen=True)
class GeomLink:
    """A URDF link carrying one MuJoCo geom.

    Attributes:
        link: the URDF link name.
        geom_id: MuJoCo geom id.
        geom_name: MuJoCo geom name (``<body>/geom<id>`` if unnamed).
        body: the MuJoCo body the geom belongs to.
        contype, conaffinity: MuJoCo's collision bits.
        friction: MuJoCo's sliding friction coefficient of the geom.
    """

    link: str
    geom_id: int
    geom_name: str
    body: str
    contype: int
    conaffinity: int
    friction: float


@dataclass(frozen=True)
class UrdfExport:
    """A generated URDF and what the engine needs beside it.

    Attributes:
        urdf: the URDF document.
        root_link: the floating base link (the MJCF root body).
        geom_links: one entry per colliding geom, in MuJoCo geom order.
        body_links: MuJoCo body name -> the URDF link of its frame (its last hinge's link).
        armature: hinge name -> MuJoCo armature (kg·m²), not representable in URDF.
        link_offsets_m: MuJoCo body name -> position of the link frame in the body frame (zero
            unless the body's last hinge has an anchor off the body origin).
        meshes: file name -> OBJ text, to be written beside the URDF.
    """

    urdf: str
    root_link: str
    geom_links: tuple[GeomLink, ...]
    body_links: dict[str, str]
    armature: dict[str, float]
    link_offsets_m: dict[str, np.ndarray]
    meshes: dict[str, str] = field(default_factory=dict)

    def write(self, directory: Path, stem: str) -> Path:
        """Write the URDF (and its meshes) into ``directory``; returns the URDF's path."""
        directory.mkdir(parents=True, exist_ok=True)
        for name, text in self.meshes.items():
            (directory / name).write_text(text)
        path = directory / f"{stem}.urdf"
        path.write_text(self.urdf)
        return path


def _fmt(values: np.ndarray | list[float] | tuple[float, ...]) -> str:
    """Space-separated floats, full precision (repr), tiny values as 0."""
    return " ".join(repr(0.0 if abs(float(v)) < _ZERO else float(v)) for v in values)


def _rotation(quat_wxyz: np.ndarray) -> np.ndarray:
    matrix = np.zeros(9)
    mujoco.mju_quat2Mat(matrix, np.asarray(quat_wxyz, dtype=float))
    return matrix.reshape(3, 3)


def _rpy(rotation: np.ndarray) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll)) of a rotation matrix."""
    r = rotation
    pitch = math.atan2(-r[2, 0], math.hypot(r[0, 0], r[1, 0]))
    if math.cos(pitch) > 1e-9:
        roll = math.atan2(r[2, 1], r[2, 2])
        yaw = math.atan2(r[1, 0], r[0, 0])
    else:  # gimbal lock: put it all in yaw
        roll = 0.0
        yaw = math.atan2(-r[0, 1], r[1, 1])
    return roll, pitch, yaw


def _origin(parent: ET.Element, position: np.ndarray, rotation: np.ndarray | None) -> None:
    rpy = (0.0, 0.0, 0.0) if rotation is None else _rpy(rotation)
    ET.SubElement(parent, "origin", xyz=_fmt(position), rpy=_fmt(rpy))


def _massless(link: ET.Element) -> None:
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
    ET.SubElement(inertial, "mass", value="0")
    ET.SubElement(inertial, "inertia", ixx="0", iyy="0", izz="0", ixy="0", ixz="0", iyz="0")


def _obj(model: mujoco.MjModel, mesh_id: int) -> str:
    """The compiled mesh (in the mesh frame MuJoCo uses for the geom) as OBJ text."""
    vert0, nvert = int(model.mesh_vertadr[mesh_id]), int(model.mesh_vertnum[mesh_id])
    face0, nface = int(model.mesh_faceadr[mesh_id]), int(model.mesh_facenum[mesh_id])
    lines = [f"v {_fmt(v)}" for v in model.mesh_vert[vert0 : vert0 + nvert]]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in model.mesh_face[face0 : face0 + nface]]
    return "\n".join(lines) + "\n"


def _geometry(model: mujoco.MjModel, g: int, meshes: dict[str, str], name: str) -> ET.Element:
    kind = mujoco.mjtGeom(int(model.geom_type[g]))
    size = model.geom_size[g]
    geometry = ET.Element("geometry")
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        ET.SubElement(geometry, "box", size=_fmt(2.0 * size))
    elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        ET.SubElement(geometry, "sphere", radius=repr(float(size[0])))
    elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        ET.SubElement(
            geometry, "capsule", radius=repr(float(size[0])), length=repr(2.0 * float(size[1]))
        )
    elif kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        ET.SubElement(
            geometry, "cylinder", radius=repr(float(size[0])), length=repr(2.0 * float(size[1]))
        )
    elif kind == mujoco.mjtGeom.mjGEOM_MESH:
        file_name = f"{name}.obj"
        meshes[file_name] = _obj(model, int(model.geom_dataid[g]))
        ET.SubElement(geometry, "mesh", filename=file_name, scale="1 1 1")
    else:
        raise RobotDescriptionError(
            f"geom {name!r}: a {kind.name} has no URDF equivalent (boxes, spheres, capsules, "
            "cylinders and meshes convert)"
        )
    return geometry


def _name(model: mujoco.MjModel, kind: mujoco.mjtObj, index: int) -> str:
    return str(mujoco.mj_id2name(model, kind, index) or "")


def mjcf_to_urdf(
    model: mujoco.MjModel,
    root_body: str,
    sites: tuple[str, ...] = (),
    robot_name: str = "robot",
) -> UrdfExport:
    """The URDF of the subtree of ``root_body`` (see the module docstring).

    Args:
        model: MuJoCo's compiled model.
        root_body: the body carrying the free joint (the floating base).
        sites: site names to add as massless fixed links (sole frames).
        robot_name: the URDF robot name.

    Raises:
        RobotDescriptionError: a joint other than hinge, slide or the root's free joint, a geom
            type URDF cannot hold, or duplicate link names.
    """
    root = int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, root_body))
    if root < 0:
        raise RobotDescriptionError(f"no body {root_body!r} in the MJCF")
    in_tree = np.zeros(model.nbody, dtype=bool)
    for b in range(model.nbody):  # parents come before children in MuJoCo
        in_tree[b] = b == root or (b > 0 and in_tree[model.body_parentid[b]])

    motor_limit: dict[int, float] = {}
    for a in range(model.nu):
        if int(model.actuator_trntype[a]) == int(mujoco.mjtTrn.mjTRN_JOINT):
            high = float(np.max(np.abs(model.actuator_ctrlrange[a]))) * abs(
                float(model.actuator_gear[a, 0])
            )
            motor_limit[int(model.actuator_trnid[a, 0])] = high

    robot = ET.Element("robot", name=robot_name)
    links: set[str] = set()
    body_links: dict[str, str] = {}
    offsets: dict[str, np.ndarray] = {}
    armature: dict[str, float] = {}
    meshes: dict[str, str] = {}
    geom_links: list[GeomLink] = []

    def new_link(name: str) -> ET.Element:
        if name in links:
            raise RobotDescriptionError(f"URDF link name {name!r} would be used twice")
        links.add(name)
        return ET.SubElement(robot, "link", name=name)

    def fixed_joint(
        name: str, parent: str, child: str, position: np.ndarray, rot: np.ndarray | None
    ):
        joint = ET.SubElement(robot, "joint", name=name, type="fixed")
        ET.SubElement(joint, "parent", link=parent)
        ET.SubElement(joint, "child", link=child)
        _origin(joint, position, rot)

    for b in range(model.nbody):
        if not in_tree[b]:
            continue
        body = _name(model, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}"
        joints = list(range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]))
        if b == root:
            free = [j for j in joints if model.jnt_type[j] == _FREE]
            if len(free) != 1 or len(joints) != 1:
                raise RobotDescriptionError(f"body {body!r} must carry exactly one free joint")
            joints = []
        for j in joints:
            if int(model.jnt_type[j]) not in (_HINGE, _SLIDE):
                raise RobotDescriptionError(
                    f"joint {_name(model, mujoco.mjtObj.mjOBJ_JOINT, j)!r} of body {body!r}: only "
                    "hinge and slide joints convert to URDF"
                )
        # --- the joint chain from the parent's link to this body's link -------------------
        if b != root:
            parent = int(model.body_parentid[b])
            parent_body = _name(model, mujoco.mjtObj.mjOBJ_BODY, parent) or f"body{parent}"
            parent_link = body_links[parent_body]
            # the body frame in the parent's link frame
            position = model.body_pos[b] - offsets[parent_body]
            rotation = _rotation(model.body_quat[b])
            previous_anchor = np.zeros(3)
            for k, j in enumerate(joints):
                jname = _name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or f"{body}_joint{k}"
                anchor = model.jnt_pos[j].copy()
                anchor[np.abs(anchor) < _ZERO] = 0.0
                last = k == len(joints) - 1
                child = body if last else f"{body}__{jname}"
                kind = "revolute" if model.jnt_type[j] == _HINGE else "prismatic"
                limited = bool(model.jnt_limited[j])
                if kind == "revolute" and not limited:
                    kind = "continuous"
                joint = ET.SubElement(robot, "joint", name=jname, type=kind)
                ET.SubElement(joint, "parent", link=parent_link)
                ET.SubElement(joint, "child", link=child)
                if k == 0:
                    _origin(joint, position + rotation @ anchor, rotation)
                else:
                    _origin(joint, anchor - previous_anchor, None)
                ET.SubElement(joint, "axis", xyz=_fmt(model.jnt_axis[j]))
                dof = int(model.jnt_dofadr[j])
                effort = motor_limit.get(j, 0.0)
                if kind != "continuous":
                    lower, upper = model.jnt_range[j] if limited else (-1e9, 1e9)
                    ET.SubElement(
                        joint,
                        "limit",
                        lower=repr(float(lower)),
                        upper=repr(float(upper)),
                        effort=repr(effort),
                        velocity="1000.0",
                    )
                else:
                    ET.SubElement(joint, "limit", effort=repr(effort), velocity="1000.0")
                ET.SubElement(
                    joint,
                    "dynamics",
                    damping=repr(float(model.dof_damping[dof])),
                    friction=repr(float(model.dof_frictionloss[dof])),
                )
                armature[jname] = float(model.dof_armature[dof])
                if not last:
                    _massless(new_link(child))
                parent_link = child
                previous_anchor = anchor
            offset = previous_anchor
            if not joints:  # welded to the parent
                fixed_joint(f"{body}__fixed", parent_link, body, position, rotation)
        else:
            offset = np.zeros(3)
        offsets[body] = offset
        body_links[body] = body

        # --- the body's own link: inertia and its first geom ------------------------------
        link = new_link(body)
        inertial = ET.SubElement(link, "inertial")
        _origin(inertial, model.body_ipos[b] - offset, _rotation(model.body_iquat[b]))
        ET.SubElement(inertial, "mass", value=repr(float(model.body_mass[b])))
        ixx, iyy, izz = (float(x) for x in model.body_inertia[b])
        ET.SubElement(
            inertial,
            "inertia",
            ixx=repr(ixx),
            iyy=repr(iyy),
            izz=repr(izz),
            ixy="0",
            ixz="0",
            iyz="0",
        )
        geoms = [
            g
            for g in range(model.body_geomadr[b], model.body_geomadr[b] + model.body_geomnum[b])
            if model.geom_contype[g] or model.geom_conaffinity[g]
        ]
        for k, g in enumerate(geoms):
            gname = _name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"{body}/geom{g}"
            safe = gname.replace("/", "_")
            position = model.geom_pos[g] - offset
            rotation = _rotation(model.geom_quat[g])
            if k == 0:
                holder, holder_name = link, body
            else:
                holder_name = f"{body}__geom_{safe}"
                holder = new_link(holder_name)
                _massless(holder)
                fixed_joint(f"{holder_name}__fixed", body, holder_name, position, rotation)
                position, rotation = np.zeros(3), np.eye(3)
            collision = ET.SubElement(holder, "collision", name=safe)
            _origin(collision, position, rotation)
            collision.append(_geometry(model, g, meshes, safe))
            geom_links.append(
                GeomLink(
                    link=holder_name,
                    geom_id=g,
                    geom_name=gname,
                    body=body,
                    contype=int(model.geom_contype[g]),
                    conaffinity=int(model.geom_conaffinity[g]),
                    friction=float(model.geom_friction[g, 0]),
                )
            )

    # --- sites ------------------------------------------------------------------------------
    for site in sites:
        s = int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site))
        if s < 0:
            raise RobotDescriptionError(f"no site {site!r} in the MJCF")
        b = int(model.site_bodyid[s])
        body = _name(model, mujoco.mjtObj.mjOBJ_BODY, b)
        if body not in body_links:
            raise RobotDescriptionError(f"site {site!r} is not on the robot")
        _massless(new_link(site))
        fixed_joint(
            f"{site}__fixed",
            body,
            site,
            model.site_pos[s] - offsets[body],
            _rotation(model.site_quat[s]),
        )

    ET.indent(robot)
    return UrdfExport(
        urdf=ET.tostring(robot, encoding="unicode") + "\n",
        root_link=root_body,
        geom_links=tuple(geom_links),
        body_links=body_links,
        armature=armature,
        link_offsets_m=offsets,
        meshes=meshes,
    )
