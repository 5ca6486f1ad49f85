"""A simulation-ready MJCF built from a robot's URDF, cached under the user's cache directory.

MuJoCo compiles the URDF (it is used here as a URDF compiler, nothing is simulated); this module
then writes an MJCF that both MuJoCo and ``pinocchio.buildModelFromMJCF`` load, so that the
simulator and the controller's model have one source. What the generated MJCF holds (each point
is also written into the file's header comment, with this robot's particulars):

- **Bodies, joints, inertias.** The URDF's links and joints as MuJoCo reads them. Links attached
  by fixed joints are merged into their moving parent (MuJoCo's ``fusestatic``); a fixed link
  naming a sole frame keeps it as the sole site. Every body position, orientation and inertia is
  written from the compiled model with full double precision (MuJoCo's own XML writer rounds to 6
  digits), and ``<frame>`` elements are flattened into their bodies (Pinocchio's MJCF parser does
  not read frames). If MuJoCo rejects an inertia, ``balanceinertia`` is applied and the balanced
  inertia is what the file holds (the header says so).
- **Floating base.** A free joint ``root`` on the pelvis link (MuJoCo would weld the URDF's root
  link to the world).
- **Motors.** One ideal torque motor per joint (gear 1), ``ctrlrange`` = ± the URDF's effort
  limit. A joint without an effort limit is an error. Joint ranges are the URDF's (``<limit>``;
  continuous joints are unlimited); velocity limits are not simulated (the description keeps them).
- **Armature.** URDF has no rotor inertia: every joint gets the robot file's ``armature_kgm2``.
- **Joint damping and friction.** The URDF's ``<dynamics damping friction>`` become MuJoCo's
  ``damping`` and ``frictionloss`` when the robot file says ``joint_damping_and_friction =
  "simulate"``; with ``"ignore"`` they are dropped (ideal actuators, as the paper's robot). Either
  way the header lists the URDF's values.
- **Sole plates.** Under each foot, a body ``<foot>_sole_plate`` welded to the foot at the sole
  frame, carrying a box ``<foot>_sole`` of the sole's length and width (``sole_plate_thickness_m``
  thick, above the sole frame: the URDF's sole surface stays where it is) and the site
  ``<foot>_sole`` at the centre of its bottom face (x forward, z up), with the force/torque sensors
  ``<foot>_sole_force`` / ``<foot>_sole_torque`` (the foot-to-plate wrench, as on the paper's
  robot). The plate has a negligible mass (:data:`SOLE_PLATE_MASS_KG`).
- **Collision.** The bits of the paper's robot: floor 1, left leg 2, right leg 4, rest of the body
  8. Every robot geom collides with the floor (so that a knee or a hand on the ground is seen),
  except the foot links' own URDF shapes: the sole plate is the foot's contact surface. The legs
  collide with each other (a swing foot hitting the other shin is a detectable contact); there is
  no other self-collision. The URDF's collision meshes are kept (MuJoCo collides their convex
  hulls); visual elements are dropped. A collision mesh MuJoCo cannot read (anything but
  STL/OBJ/MSH, e.g. COLLADA ``.dae``) is replaced by a box of the same mass and principal inertia as
  its body, at the body's CoM (a coarse stand-in for contact detection), or dropped for a
  massless body.
- **Scene.** A floor plane, a light, the ``track`` camera on the pelvis, a 1 ms step and the
  implicitfast integrator, as in the paper's robot's MJCF.

Cache: ``$REACTIVE_STEPPING_CACHE_DIR`` or ``$XDG_CACHE_HOME/reactive-stepping`` (default
``~/.cache/reactive-stepping``), file ``robots/<name>-<hash>.xml``, the hash covering the URDF's
bytes and path, the robot file's generation settings, MuJoCo's version and this module's source;
written atomically (a temporary file renamed into place), so concurrent processes never read a
partial file. Meshes are referred to by absolute path, never copied.
"""

from __future__ import annotations

import hashlib
import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import write_atomic
from ..errors import RobotDescriptionError
from .packages import resolve_uri

CACHE_DIR_ENV = "REACTIVE_STEPPING_CACHE_DIR"
#: Mass of each sole plate (kg): small against any foot, but a proper body for MuJoCo.
SOLE_PLATE_MASS_KG = 1e-3
JOINT_DYNAMICS_CHOICES = ("simulate", "ignore")
#: Mesh formats MuJoCo reads.
_READABLE_MESHES = (".stl", ".obj", ".msh")
# Collision bits (the paper robot's MJCF header explains them).
_FLOOR_BIT, _LEFT_BIT, _RIGHT_BIT, _BODY_BIT = 1, 2, 4, 8
_GEOM_FRICTION = "1.0 0.005 0.0001"
_LEG_MATERIALS = ("left_leg", "right_leg")

_SCENE = """
  <visual>
    <global offwidth="1280" offheight="720" azimuth="-140" elevation="-15"/>
    <quality shadowsize="4096"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
  </visual>
"""
_MATERIALS = """
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.7 0.9" rgb2="0.1 0.15 0.25" width="512" height="512"/>
    <texture name="checker" type="2d" builtin="checker" rgb1="0.82 0.82 0.78" rgb2="0.62 0.64 0.62" width="512" height="512" mark="edge" markrgb="0.4 0.4 0.4"/>
    <material name="floor" texture="checker" texrepeat="10 10" texuniform="true" reflectance="0.05"/>
    <material name="shell" rgba="0.3 0.45 0.7 1"/>
    <material name="left_leg" rgba="0.75 0.35 0.3 1"/>
    <material name="right_leg" rgba="0.3 0.6 0.35 1"/>
    <material name="sole" rgba="0.15 0.15 0.15 1"/>
"""  # noqa: E501


@dataclass(frozen=True)
class SoleSpec:
    """Where a foot's sole is, in URDF terms.

    Attributes:
        foot: the foot's name ("left", "right"); names the generated plate, site and sensors.
        link: URDF link the sole frame is attached to (a foot link or a fixed sole link).
        position_in_link_m: the sole centre (bottom face) in that link's frame.
        half_length_m: half the sole's length (along the link's x axis).
        half_width_m: half the sole's width (along its y axis).
    """

    foot: str
    link: str
    position_in_link_m: tuple[float, float, float]
    half_length_m: float
    half_width_m: float


@dataclass(frozen=True)
class UrdfModelSpec:
    """What the MJCF generation needs (the ``[urdf]`` table and the feet of a robot file).

    Attributes:
        name: robot name (names the MJCF model and its cache file).
        urdf_path: the URDF, absolute.
        pelvis_link: the URDF's root link (gets the free joint).
        soles: one per foot, left first.
        armature_kgm2: rotor inertia given to every joint.
        joint_damping_and_friction: "simulate" or "ignore" the URDF's ``<dynamics>``.
        sole_plate_thickness_m: thickness of the sole plates.
    """

    name: str
    urdf_path: Path
    pelvis_link: str
    soles: tuple[SoleSpec, ...]
    armature_kgm2: float = 0.01
    joint_damping_and_friction: str = "ignore"
    sole_plate_thickness_m: float = 0.01


@dataclass(frozen=True)
class UrdfJoint:
    """A movable URDF joint's limits, as the URDF states them (``None``: not given)."""

    name: str
    kind: str
    lower: float | None
    upper: float | None
    effort: float | None
    velocity: float | None
    damping: float
    friction: float


def read_urdf_joints(urdf_path: Path) -> dict[str, UrdfJoint]:
    """The URDF's movable joints (revolute, continuous, prismatic) by name, in document order."""
    root = _parse(urdf_path)
    joints = {}
    for joint in root.findall("joint"):
        kind = joint.get("type", "")
        if kind not in ("revolute", "continuous", "prismatic"):
            continue
        limit = joint.find("limit")
        dynamics = joint.find("dynamics")

        def value(element: ET.Element | None, key: str) -> float | None:
            text = None if element is None else element.get(key)
            return None if text is None else float(text)

        joints[joint.get("name", "")] = UrdfJoint(
            name=joint.get("name", ""),
            kind=kind,
            lower=value(limit, "lower"),
            upper=value(limit, "upper"),
            effort=value(limit, "effort"),
            velocity=value(limit, "velocity"),
            damping=value(dynamics, "damping") or 0.0,
            friction=value(dynamics, "friction") or 0.0,
        )
    return joints


# --------------------------------------------------------------------------------- cache
def cache_directory() -> Path:
    """Where generated models are kept (see the module docstring)."""
    explicit = os.environ.get(CACHE_DIR_ENV)
    if explicit:
        return Path(explicit)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "reactive-stepping"


def cache_key(spec: UrdfModelSpec) -> str:
    """Content hash of everything the generated MJCF depends on."""
    import mujoco

    digest = hashlib.sha256()
    for part in (
        b"reactive-stepping urdf->mjcf",
        Path(__file__).read_bytes(),
        mujoco.__version__.encode(),
        str(spec.urdf_path).encode(),
        spec.urdf_path.read_bytes(),
        repr(spec).encode(),
    ):
        digest.update(len(part).to_bytes(8, "little"))
        digest.update(part)
    return digest.hexdigest()


def cached_mjcf(spec: UrdfModelSpec) -> Path:
    """The generated MJCF of ``spec``: from the cache, or generated and cached now."""
    if not spec.urdf_path.is_file():
        raise RobotDescriptionError(f"{spec.name}: URDF not found: {spec.urdf_path}")
    path = cache_directory() / "robots" / f"{spec.name}-{cache_key(spec)[:20]}.xml"
    if path.is_file():
        return path
    text = generate_mjcf(spec)
    try:
        write_atomic(path, text)
    except OSError as exc:
        raise RobotDescriptionError(
            f"{spec.name}: cannot write the generated model to {path} ({exc}); set "
            f"{CACHE_DIR_ENV} to a writable directory"
        ) from exc
    return path


# ---------------------------------------------------------------------------- generation
def _parse(path: Path) -> ET.Element:
    try:
        return ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise RobotDescriptionError(f"cannot read {path}: {exc}") from exc


def _fmt(values: Any) -> str:
    """Numbers as MJCF text, each with the shortest repr that reads back to the same double."""
    return " ".join(repr(float(x)) for x in np.atleast_1d(values))


def _prepare_urdf(spec: UrdfModelSpec) -> tuple[str, list[str], set[str]]:
    """The URDF text MuJoCo is given, notes for the header, and links that lost their collision
    meshes: absolute mesh paths, no visuals, no ``<mujoco>`` extension, unreadable meshes out."""
    root = _parse(spec.urdf_path)
    notes: list[str] = []
    lost: set[str] = set()
    for extension in root.findall("mujoco"):
        root.remove(extension)
        notes.append("the URDF's <mujoco> extension element was ignored")
    links = {link.get("name", ""): link for link in root.findall("link")}
    children = {joint.find("child").get("link", "") for joint in root.findall("joint")}  # type: ignore[union-attr]
    roots = [name for name in links if name not in children]
    if roots != [spec.pelvis_link]:
        raise RobotDescriptionError(
            f"{spec.name}: pelvis_body must be the URDF's root link; the root links are {roots}"
        )
    for name, link in links.items():
        for visual in link.findall("visual"):
            link.remove(visual)
        for collision in link.findall("collision"):
            mesh = collision.find("geometry/mesh")
            if mesh is None:
                continue
            filename = mesh.get("filename", "")
            path = resolve_uri(filename, spec.urdf_path.parent)
            if path.suffix.lower() not in _READABLE_MESHES:
                link.remove(collision)
                lost.add(name)
                notes.append(f"link {name}: collision mesh {path.name} is not readable by MuJoCo")
            elif not path.is_file():
                raise RobotDescriptionError(f"{spec.name}: link {name}: mesh not found: {path}")
            else:
                mesh.set("filename", str(path))
    return ET.tostring(root, encoding="unicode"), notes, lost


def _compile_urdf(spec: UrdfModelSpec, urdf_text: str, notes: list[str]) -> tuple[Any, Any]:
    """(MjSpec, MjModel) of the URDF with the free joint and the sole sites, statics fused."""
    import mujoco

    for balance in (False, True):
        mj_spec = mujoco.MjSpec.from_string(urdf_text)
        mj_spec.compiler.discardvisual = True
        mj_spec.compiler.fusestatic = True
        mj_spec.compiler.balanceinertia = balance
        pelvis = mj_spec.body(spec.pelvis_link)
        if pelvis is None:
            raise RobotDescriptionError(f"{spec.name}: no link {spec.pelvis_link!r} in the URDF")
        pelvis.add_freejoint(name="root")
        for sole in spec.soles:
            body = mj_spec.body(sole.link)
            if body is None:
                raise RobotDescriptionError(
                    f"{spec.name}: foot {sole.foot!r}: no link {sole.link!r} in the URDF"
                )
            body.add_site(name=f"{sole.foot}_sole", pos=list(sole.position_in_link_m))
        try:
            return mj_spec, mj_spec.compile()
        except ValueError as exc:
            if balance or "inertia" not in str(exc).lower():
                raise RobotDescriptionError(
                    f"{spec.name}: MuJoCo cannot compile {spec.urdf_path.name}: {exc}"
                ) from exc
            notes.append(f"inertias balanced (balanceinertia): MuJoCo reported {exc}")
    raise AssertionError("unreachable")  # pragma: no cover


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def _quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    w, u = q[0], q[1:]
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


def _pose(element: ET.Element) -> tuple[np.ndarray, np.ndarray]:
    if any(element.get(k) for k in ("euler", "axisangle", "xyaxes", "zaxis", "fromto")):
        raise RobotDescriptionError(
            f"generated MJCF: <{element.tag}> with an orientation other than quat: {element.attrib}"
        )
    pos = np.array([float(x) for x in element.get("pos", "0 0 0").split()])
    quat = np.array([float(x) for x in element.get("quat", "1 0 0 0").split()])
    return pos, quat / np.linalg.norm(quat)


def _flatten_frames(parent: ET.Element) -> None:
    """Replace every ``<frame>`` under ``parent`` by its children, their poses composed."""
    for child in list(parent):
        if child.tag == "frame":
            _flatten_frames(child)
            frame_pos, frame_quat = _pose(child)
            index = list(parent).index(child)
            parent.remove(child)
            for offset, grandchild in enumerate(list(child)):
                pos, quat = _pose(grandchild)
                grandchild.set("pos", _fmt(frame_pos + _quat_rotate(frame_quat, pos)))
                grandchild.set("quat", _fmt(_quat_mul(frame_quat, quat)))
                parent.insert(index + offset, grandchild)
        elif child.tag == "body":
            _flatten_frames(child)


def _inertia_box(mass: float, inertia: np.ndarray) -> np.ndarray:
    """Half sizes of the solid box with this mass and principal inertia (moments clipped so that
    every side is real and at least 1 cm)."""
    i1, i2, i3 = (float(x) for x in inertia)
    sides = [6.0 * (i2 + i3 - i1) / mass, 6.0 * (i1 + i3 - i2) / mass, 6.0 * (i1 + i2 - i3) / mass]
    return np.array([max(math.sqrt(max(s, 0.0)), 0.01) / 2.0 for s in sides])


def generate_mjcf(spec: UrdfModelSpec) -> str:
    """The MJCF text of ``spec`` (see the module docstring for what it holds)."""
    if spec.joint_damping_and_friction not in JOINT_DYNAMICS_CHOICES:
        raise RobotDescriptionError(
            f"{spec.name}: joint_damping_and_friction must be one of {JOINT_DYNAMICS_CHOICES}, "
            f"got {spec.joint_damping_and_friction!r}"
        )
    urdf_text, notes, lost_meshes = _prepare_urdf(spec)
    mj_spec, compiled = _compile_urdf(spec, urdf_text, notes)
    source = ET.fromstring(mj_spec.to_xml())
    worldbody = source.find("worldbody")
    assert worldbody is not None
    _flatten_frames(worldbody)
    pelvis = worldbody.find(f"body[@name='{spec.pelvis_link}']")
    if pelvis is None:
        raise RobotDescriptionError(f"{spec.name}: the pelvis link is not a child of the world")
    bodies = {b.get("name"): b for b in pelvis.iter("body")}
    _write_exact_poses(compiled, bodies, pelvis)
    for body_name in sorted(lost_meshes):
        _add_inertia_box(spec, compiled, bodies, body_name, notes)
    urdf_joints = read_urdf_joints(spec.urdf_path)
    joint_lines = _set_joints(spec, pelvis, urdf_joints)
    feet = _add_sole_plates(spec, pelvis)
    _set_collision(spec, pelvis, feet)
    pelvis.insert(
        0,
        ET.Element(
            "camera",
            name="track",
            mode="trackcom",
            pos="2.0 1.5 0.15",
            xyaxes="-0.6 0.8 0 -0.05 -0.0375 1",
            fovy="45",
        ),
    )
    hinges = [j for j in pelvis.iter("joint") if j.get("type", "hinge") in ("hinge", "slide")]
    motors = []
    for joint in hinges:
        name = joint.get("name", "")
        effort = urdf_joints[name].effort if name in urdf_joints else None
        if effort is None or effort <= 0.0:
            raise RobotDescriptionError(
                f"{spec.name}: joint {name!r} has no effort limit in the URDF; its motor needs one"
            )
        motors.append(
            f'    <motor name="{name}" joint="{name}" ctrlrange="{_fmt([-effort, effort])}" '
            'ctrllimited="true" gear="1"/>'
        )
    sensors = [
        f'    <force name="{foot}_sole_force" site="{foot}_sole"/>\n'
        f'    <torque name="{foot}_sole_torque" site="{foot}_sole"/>'
        for foot in (s.foot for s in spec.soles)
    ]
    asset = source.find("asset")
    meshes = (
        ""
        if asset is None
        else "".join("    " + ET.tostring(m, encoding="unicode").strip() + "\n" for m in asset)
    )
    ET.indent(pelvis, space="  ", level=2)
    robot = ET.tostring(pelvis, encoding="unicode").rstrip()
    header = _header(spec, compiled, notes, joint_lines)
    text = (
        f'<mujoco model="{spec.name}">\n<!--\n{header}\n-->\n'
        '  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>\n'
        '  <option timestep="0.001" gravity="0 0 -9.81" integrator="implicitfast"/>\n'
        f"{_SCENE}\n  <asset>{_MATERIALS}{meshes}  </asset>\n\n"
        "  <worldbody>\n"
        '    <light name="key" pos="1.5 2.0 4.0" dir="-0.3 -0.4 -1" directional="true" '
        'castshadow="true" diffuse="0.6 0.6 0.6"/>\n'
        '    <geom name="floor" type="plane" size="0 0 0.05" material="floor" contype="1" '
        f'conaffinity="1" friction="{_GEOM_FRICTION}" solref="0.01 1"/>\n'
        f"    {robot}\n  </worldbody>\n\n"
        "  <actuator>\n" + "\n".join(motors) + "\n  </actuator>\n\n"
        "  <sensor>\n" + "\n".join(sensors) + "\n  </sensor>\n</mujoco>\n"
    )
    _check_compiles(spec, text)
    return text


def _write_exact_poses(
    compiled: Any, bodies: dict[str | None, ET.Element], pelvis: ET.Element
) -> None:
    """Body poses, inertias, joint axes and site poses from the compiled model, full precision."""
    import mujoco

    for name, body in bodies.items():
        b = compiled.body(name)
        if body is not pelvis:
            body.set("pos", _fmt(b.pos))
            body.set("quat", _fmt(b.quat))
        else:
            body.attrib.pop("pos", None)
            body.attrib.pop("quat", None)
        for old in body.findall("inertial"):
            body.remove(old)
        inertial = ET.Element(
            "inertial",
            pos=_fmt(b.ipos),
            quat=_fmt(b.iquat),
            mass=_fmt(b.mass),
            diaginertia=_fmt(b.inertia),
        )
        body.insert(0, inertial)
        for joint in body.findall("joint"):
            j = compiled.joint(joint.get("name"))
            if int(j.type[0]) in (
                int(mujoco.mjtJoint.mjJNT_HINGE),
                int(mujoco.mjtJoint.mjJNT_SLIDE),
            ):
                joint.set("pos", _fmt(j.pos))
                joint.set("axis", _fmt(j.axis))
                if j.limited[0]:
                    joint.set("range", _fmt(j.range))
                if compiled.jnt_actfrclimited[j.id]:
                    joint.set("actuatorfrcrange", _fmt(compiled.jnt_actfrcrange[j.id]))
        for site in body.findall("site"):
            s = compiled.site(site.get("name"))
            site.set("pos", _fmt(s.pos))
            site.set("quat", _fmt(s.quat))


def _add_inertia_box(
    spec: UrdfModelSpec,
    compiled: Any,
    bodies: dict[str | None, ET.Element],
    link: str,
    notes: list[str],
) -> None:
    """A box standing in for ``link``'s unreadable collision mesh (see the module docstring)."""
    body_name = link
    parent_of = {
        joint.find("child").get("link"): joint.find("parent").get("link")  # type: ignore[union-attr]
        for joint in _parse(spec.urdf_path).findall("joint")
    }
    while body_name not in bodies and body_name in parent_of:  # fused into a moving parent
        body_name = parent_of[body_name]  # type: ignore[assignment]
    if body_name not in bodies:
        notes.append(f"link {link}: unreadable collision mesh dropped (no body to attach a box)")
        return
    b = compiled.body(body_name)
    mass = float(b.mass[0])
    if mass <= 1e-6:
        notes.append(f"link {link}: massless body, its unreadable collision mesh is dropped")
        return
    half = _inertia_box(mass, b.inertia)
    bodies[body_name].append(
        ET.Element("geom", type="box", size=_fmt(half), pos=_fmt(b.ipos), quat=_fmt(b.iquat))
    )
    notes.append(
        f"link {link}: its collision mesh is replaced by the inertia box of body {body_name} "
        f"(half sizes {_fmt(np.round(half, 4))} m)"
    )


def _set_joints(
    spec: UrdfModelSpec, pelvis: ET.Element, urdf_joints: dict[str, UrdfJoint]
) -> list[str]:
    """Armature, and the URDF's damping and friction simulated or dropped; lines for the header."""
    lines = []
    simulate = spec.joint_damping_and_friction == "simulate"
    for joint in pelvis.iter("joint"):
        if joint.get("type") == "free":
            continue
        name = joint.get("name", "")
        if float(joint.get("armature", "0")) <= 0.0:
            joint.set("armature", _fmt(spec.armature_kgm2))
        urdf = urdf_joints.get(name)
        if urdf is not None and (urdf.damping or urdf.friction):
            lines.append(
                f"    {name}: damping {urdf.damping:g} N·m·s/rad, friction {urdf.friction:g} N·m"
            )
        if not simulate:
            joint.attrib.pop("damping", None)
            joint.attrib.pop("frictionloss", None)
    return lines


def _add_sole_plates(spec: UrdfModelSpec, pelvis: ET.Element) -> list[ET.Element]:
    """A welded plate body under each sole site; returns each foot's body (the site's body)."""
    parents = {child: parent for parent in pelvis.iter() for child in parent}
    feet = []
    half_thickness = spec.sole_plate_thickness_m / 2.0
    for sole in spec.soles:
        site = next(s for s in pelvis.iter("site") if s.get("name") == f"{sole.foot}_sole")
        foot_body = parents[site]
        foot_body.remove(site)
        plate = ET.SubElement(
            foot_body,
            "body",
            name=f"{sole.foot}_sole_plate",
            pos=site.get("pos", "0 0 0"),
            quat=site.get("quat", "1 0 0 0"),
        )
        length, width, thickness = 2 * sole.half_length_m, 2 * sole.half_width_m, 2 * half_thickness
        box_inertia = (
            SOLE_PLATE_MASS_KG
            / 12.0
            * np.array([width**2 + thickness**2, length**2 + thickness**2, length**2 + width**2])
        )
        ET.SubElement(
            plate,
            "inertial",
            pos=_fmt([0.0, 0.0, half_thickness]),
            mass=_fmt(SOLE_PLATE_MASS_KG),
            diaginertia=_fmt(box_inertia),
        )
        ET.SubElement(
            plate,
            "geom",
            name=f"{sole.foot}_sole",
            type="box",
            size=_fmt([sole.half_length_m, sole.half_width_m, half_thickness]),
            pos=_fmt([0.0, 0.0, half_thickness]),
            material="sole",
        )
        ET.SubElement(plate, "site", name=f"{sole.foot}_sole", pos="0 0 0", size="0.01", group="3")
        feet.append(foot_body)
    return feet


def _set_collision(spec: UrdfModelSpec, pelvis: ET.Element, feet: list[ET.Element]) -> None:
    """Collision bits and materials of every robot geom (see the module docstring)."""
    if len(feet) != 2:
        raise RobotDescriptionError(f"{spec.name}: the generated models need exactly two feet")
    paths = []
    for foot in feet:
        path = _path_to(pelvis, foot)
        if path is None or len(path) < 2:
            raise RobotDescriptionError(f"{spec.name}: a foot link must be below the pelvis")
        paths.append(path)
    leg_roots = [path[1] for path in paths]
    if leg_roots[0] is leg_roots[1]:
        raise RobotDescriptionError(f"{spec.name}: both feet hang from the same pelvis child")
    leg_bits = (_LEFT_BIT, _RIGHT_BIT)
    for geom in pelvis.iter("geom"):
        geom.attrib.pop("rgba", None)
        geom.attrib.pop("class", None)
        geom.set("contype", str(_BODY_BIT))
        geom.set("conaffinity", str(_FLOOR_BIT))
        if geom.get("material") != "sole":
            geom.set("material", "shell")
        geom.set("friction", _GEOM_FRICTION)
        geom.set("condim", "3")
    for side, (root, foot) in enumerate(zip(leg_roots, feet, strict=True)):
        other = leg_bits[1 - side]
        in_foot = set(foot.iter("geom"))
        for geom in root.iter("geom"):
            floor = 0 if geom in in_foot and geom.get("material") != "sole" else _FLOOR_BIT
            geom.set("contype", str(leg_bits[side]))
            geom.set("conaffinity", str(floor | other))
            if geom.get("material") != "sole":
                geom.set("material", _LEG_MATERIALS[side])


def _path_to(root: ET.Element, target: ET.Element) -> list[ET.Element] | None:
    if root is target:
        return [root]
    for child in root.findall("body"):
        path = _path_to(child, target)
        if path is not None:
            return [root, *path]
    return None


def _header(spec: UrdfModelSpec, compiled: Any, notes: list[str], joint_lines: list[str]) -> str:
    mass = float(compiled.body_subtreemass[compiled.body(spec.pelvis_link).id])
    mass += SOLE_PLATE_MASS_KG * len(spec.soles)
    simulated = spec.joint_damping_and_friction == "simulate"
    lines = [
        f"  Generated by reactive_stepping.model.urdf from {spec.urdf_path}",
        "  (do not edit: regenerated when the URDF, the robot file or the generator changes).",
        f"  Mass {mass:.3f} kg (sole plates included). Free joint 'root' on {spec.pelvis_link!r};",
        f"  one torque motor per joint at the URDF's effort limit; armature {spec.armature_kgm2:g}"
        " kg·m² on every joint.",
        "  Sole plates (<foot>_sole_plate, box <foot>_sole, site <foot>_sole, sensors"
        " <foot>_sole_force/_torque):",
    ]
    lines += [
        f"    {s.foot}: at {_fmt(s.position_in_link_m)} in {s.link}, "
        f"{2 * s.half_length_m:g} x {2 * s.half_width_m:g} m"
        for s in spec.soles
    ]
    lines.append(
        "  Collision bits: floor 1, left leg 2, right leg 4, rest 8; the foot links' own shapes"
        " do not touch the floor."
    )
    if joint_lines:
        verb = "simulated" if simulated else "NOT simulated (joint_damping_and_friction = 'ignore')"
        lines.append(f"  The URDF's joint damping and friction, {verb}:")
        lines += joint_lines
    if notes:
        lines.append("  Notes:")
        lines += [f"  - {n.strip()}" if not n.startswith("  ") else n for n in notes]
    return "\n".join(lines).replace("--", "- -")


def _check_compiles(spec: UrdfModelSpec, text: str) -> None:
    import mujoco

    try:
        mujoco.MjModel.from_xml_string(text)
    except ValueError as exc:  # pragma: no cover - a generator bug
        raise RobotDescriptionError(
            f"{spec.name}: the generated MJCF does not compile: {exc}"
        ) from exc
