"""Robot descriptions: what the controller must know about a humanoid, kept as data.

A robot is a TOML file: shipped ones are ``robots/<name>.toml`` in this package (loaded by name),
a user's own is loaded by its path (:func:`load_robot` takes either). The TOML names the feet
(body, sole frame, sole size, force/torque sensors), the upper-body joints, the standing pose and
the pelvis and trunk bodies, and its model in one of two ways:

- ``mjcf = "file.xml"``: a hand-written MJCF beside the TOML (the paper's robot);
- an ``[urdf]`` table: a URDF, in an installed package (``package = "example-robot-data"``,
  ``path`` inside it) or by path; the MJCF is generated from it and cached
  (:mod:`.urdf` says what it holds). The feet then name a ``sole_link`` and the sole's position
  in it; their bodies, sites, sensors and leg joints follow from the generated model, and the
  upper-body joints default to every joint not in a leg.

The standing pose is either given joint by joint (``[default_pose_rad]``, soles exactly flat) or
computed: ``[standing]`` with ``knee_bend_rad``, ``stance_width_m`` and the other joints'
``pose_rad`` (each foot names its ``knee_joint``), solved by :mod:`.standing`. Torque limits are
read from the MJCF ``<motor>`` actuators (``ctrlrange``), so the simulated motors and the
controller's limits have one source. A robot file holds physical facts only, no controller
settings (those are relative to the robot's sizes, :class:`~.sizes.RobotSizes`).

Adding a robot is adding a TOML (and, for the first kind, an MJCF file); no code changes.
docs/robots.md shows how.

Frames: each foot's *sole frame* is an MJCF ``<site>`` at the centre of the sole's bottom face,
x forward along the foot, z up out of the sole. Sole corners are given in that frame.
"""

from __future__ import annotations

import os
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import RobotDescriptionError, UnknownNameError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROBOTS_DIR = Path(__file__).parent / "robots"


@dataclass(frozen=True)
class FootDescription:
    """One foot: its body, sole frame and sole rectangle.

    Attributes:
        name: short name used everywhere else ("left", "right").
        body: MJCF body of the foot (the body that carries the sole geometry).
        sole_site: MJCF site at the sole centre (bottom face); becomes a Pinocchio frame.
        sole_half_length_m: half of the sole's length along the sole frame's x axis.
        sole_half_width_m: half of the sole's width along the sole frame's y axis.
        force_sensor: MJCF force sensor (3 values) measuring the ground reaction on the sole.
        torque_sensor: MJCF torque sensor (3 values) at the same site.
        leg_joints: joint names from hip to ankle of this leg.
        knee_joint: the leg joint that flexes the knee (straight at 0, bent toward the sign of
            its standing angle), or None if the leg has no knee to name.
    """

    name: str
    body: str
    sole_site: str
    sole_half_length_m: float
    sole_half_width_m: float
    force_sensor: str
    torque_sensor: str
    leg_joints: tuple[str, ...]
    knee_joint: str | None = None

    @property
    def sole_corners_in_sole(self) -> np.ndarray:
        """The four sole corners in the sole frame, shape (4, 3), counter-clockwise from +x+y."""
        a, b = self.sole_half_length_m, self.sole_half_width_m
        return np.array([[a, b, 0.0], [-a, b, 0.0], [-a, -b, 0.0], [a, -b, 0.0]])


@dataclass(frozen=True)
class RobotDescription:
    """Everything robot-specific the controller and simulator need, loaded from data.

    Attributes:
        name: robot name (the TOML file's stem).
        mjcf_path: the MJCF model (simulated by MuJoCo, parsed by Pinocchio).
        pelvis_body: the floating-base body (its free joint is the root).
        trunk_body: the body pushes act on by default.
        feet: the feet, in a fixed order (left first by convention).
        upper_body_joints: joints whose motion the upper-body task sets (waist, neck, arms).
        default_pose_rad: joint name -> angle of the standing pose.
        torque_limits_nm: joint name -> symmetric torque limit, from the MJCF motors.
        friction_coefficient: Coulomb friction the controller assumes at the soles.
        joint_names: every actuated joint in MJCF order.
        joint_groups: optional; anatomical joint name -> its hinges in MJCF order (e.g. "left_hip"
            -> yaw, roll, pitch), from the TOML's ``[joint_groups]`` table. Empty when not given;
            when given, the groups partition ``joint_names``.
        toml_path: the robot file.
        urdf_path: the URDF the MJCF was generated from (None for a hand-written MJCF).
        joint_velocity_limits_radps: joint name -> velocity limit, from the URDF (not simulated).
        joint_damping_nms: joint name -> viscous damping simulated in the MJCF (N·m·s/rad; joints
            without any are left out).
        joint_frictionloss_nm: joint name -> dry friction simulated in the MJCF (N·m).
    """

    name: str
    mjcf_path: Path
    pelvis_body: str
    trunk_body: str
    feet: tuple[FootDescription, ...]
    upper_body_joints: tuple[str, ...]
    default_pose_rad: dict[str, float]
    torque_limits_nm: dict[str, float]
    friction_coefficient: float
    joint_names: tuple[str, ...] = field(default=())
    joint_groups: dict[str, tuple[str, ...]] = field(default_factory=dict)
    toml_path: Path | None = None
    urdf_path: Path | None = None
    joint_velocity_limits_radps: dict[str, float] = field(default_factory=dict)
    joint_damping_nms: dict[str, float] = field(default_factory=dict)
    joint_frictionloss_nm: dict[str, float] = field(default_factory=dict)

    def foot(self, name: str) -> FootDescription:
        """The foot called ``name``; raises :class:`UnknownNameError` otherwise."""
        for foot in self.feet:
            if foot.name == name:
                return foot
        raise UnknownNameError("foot", name, [f.name for f in self.feet])

    @property
    def foot_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.feet)


def available_robots() -> list[str]:
    """Names of the robots shipped with the package."""
    return sorted(p.stem for p in ROBOTS_DIR.glob("*.toml"))


def _parse_mjcf_joints_and_motors(mjcf_path: Path) -> tuple[tuple[str, ...], dict[str, float]]:
    """Hinge/slide joints in document order and each motor's symmetric torque limit."""
    root = ET.parse(mjcf_path).getroot()
    joints = tuple(
        j.attrib["name"]
        for j in root.iter("joint")
        if j.attrib.get("type", "hinge") in ("hinge", "slide") and "name" in j.attrib
    )
    limits: dict[str, float] = {}
    # Only real actuators: a <motor> inside <default> sets class defaults and names no joint.
    motors = [m for actuator in root.iter("actuator") for m in actuator.iter("motor")]
    for motor in motors:
        joint = motor.attrib.get("joint")
        rng = motor.attrib.get("ctrlrange")
        gear = float(motor.attrib.get("gear", "1").split()[0])
        if joint is None or rng is None:
            raise RobotDescriptionError(
                f"{mjcf_path.name}: every <motor> needs joint= and ctrlrange= (got {motor.attrib})"
            )
        lo, hi = (float(x) for x in rng.split())
        if not np.isclose(-lo, hi) or hi <= 0:
            raise RobotDescriptionError(
                f"{mjcf_path.name}: motor on {joint!r} must have a symmetric ctrlrange, got {rng!r}"
            )
        limits[joint] = hi * gear
    return joints, limits


def _robot_path(name_or_path: str | os.PathLike[str]) -> Path | None:
    """The TOML of a shipped robot's name or of a path to a robot file; None if neither."""
    text = os.fspath(name_or_path)
    shipped = ROBOTS_DIR / f"{text}.toml"
    if "/" not in text and os.sep not in text and not text.endswith(".toml"):
        return shipped if shipped.is_file() else None
    path = Path(text).expanduser()
    return path.resolve() if path.is_file() else None


def check_robot(name_or_path: str) -> str:
    """``name_or_path`` if it names a shipped robot or an existing robot TOML file.

    Raises:
        UnknownNameError: neither (the message lists the shipped robots).
    """
    if _robot_path(name_or_path) is None:
        raise UnknownNameError(
            "robot (a shipped name, or the path of a robot .toml file)",
            str(name_or_path),
            available_robots(),
        )
    return str(name_or_path)


def load_robot(name_or_path: str | os.PathLike[str]) -> RobotDescription:
    """Load a shipped robot by name (see :func:`available_robots`), or a robot TOML by path.

    Descriptions are cached per file: loading one twice returns the same object.
    """
    path = _robot_path(name_or_path)
    if path is None:
        check_robot(os.fspath(name_or_path))  # raises
        raise AssertionError("unreachable")  # pragma: no cover
    return _load_cached(path)


@cache
def _load_cached(toml_path: Path) -> RobotDescription:
    return load_robot_file(toml_path)


def load_robot_file(toml_path: Path) -> RobotDescription:
    """Load a robot description from a TOML file (relative paths are relative to the TOML)."""
    toml_path = Path(toml_path)
    try:
        with open(toml_path, "rb") as fh:
            raw = tomllib.load(fh)
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise RobotDescriptionError(f"cannot read robot file {toml_path}: {exc}") from exc
    name = str(raw.get("name", toml_path.stem))
    try:
        if ("mjcf" in raw) == ("urdf" in raw):
            raise RobotDescriptionError(
                f'{toml_path.name}: give exactly one of mjcf = "file.xml" and an [urdf] table'
            )
        if "urdf" in raw:
            description = _load_urdf_robot(name, raw, toml_path)
        else:
            description = _load_mjcf_robot(name, raw, toml_path)
    except KeyError as exc:
        raise RobotDescriptionError(f"{toml_path.name}: missing key {exc}") from exc
    _validate(description)
    return description


def _load_mjcf_robot(name: str, raw: dict[str, Any], toml_path: Path) -> RobotDescription:
    mjcf_path = (toml_path.parent / raw["mjcf"]).resolve()
    joint_names, limits = _parse_mjcf_joints_and_motors(mjcf_path)
    feet = tuple(
        FootDescription(
            name=f["name"],
            body=f["body"],
            sole_site=f["sole_site"],
            sole_half_length_m=float(f["sole_half_length_m"]),
            sole_half_width_m=float(f["sole_half_width_m"]),
            force_sensor=f["force_sensor"],
            torque_sensor=f["torque_sensor"],
            leg_joints=tuple(f["leg_joints"]),
            knee_joint=f.get("knee_joint"),
        )
        for f in raw["feet"]
    )
    upper_body = tuple(raw["upper_body_joints"])
    pose = _standing_pose(name, raw, mjcf_path, joint_names, feet)
    damping, friction = _simulated_joint_dynamics(mjcf_path)
    return RobotDescription(
        name=name,
        mjcf_path=mjcf_path,
        pelvis_body=raw["pelvis_body"],
        trunk_body=raw.get("trunk_body", "trunk"),
        feet=feet,
        upper_body_joints=upper_body,
        default_pose_rad=pose,
        torque_limits_nm=limits,
        friction_coefficient=float(raw.get("friction_coefficient", 1.0)),
        joint_names=joint_names,
        joint_groups={k: tuple(v) for k, v in raw.get("joint_groups", {}).items()},
        toml_path=toml_path,
        joint_damping_nms=damping,
        joint_frictionloss_nm=friction,
    )


def _load_urdf_robot(name: str, raw: dict[str, Any], toml_path: Path) -> RobotDescription:
    from .packages import package_directory
    from .urdf import SoleSpec, UrdfModelSpec, cached_mjcf, read_urdf_joints

    table = raw["urdf"]
    unknown = sorted(set(table) - _URDF_KEYS)
    if unknown:
        raise RobotDescriptionError(
            f"{toml_path.name}: unknown [urdf] keys {unknown}; allowed: {sorted(_URDF_KEYS)}"
        )
    if "package" in table:
        urdf_path = package_directory(str(table["package"])) / table["path"]
    else:
        urdf_path = (toml_path.parent / Path(table["path"]).expanduser()).resolve()
    soles = tuple(
        SoleSpec(
            foot=f["name"],
            link=f["sole_link"],
            position_in_link_m=_vector3(f.get("sole_position_in_link_m", [0.0, 0.0, 0.0])),
            half_length_m=float(f["sole_half_length_m"]),
            half_width_m=float(f["sole_half_width_m"]),
        )
        for f in raw["feet"]
    )
    spec = UrdfModelSpec(
        name=name,
        urdf_path=urdf_path,
        pelvis_link=raw["pelvis_body"],
        soles=soles,
        armature_kgm2=float(table.get("armature_kgm2", 0.01)),
        joint_damping_and_friction=str(table.get("joint_damping_and_friction", "ignore")),
        sole_plate_thickness_m=float(table.get("sole_plate_thickness_m", 0.01)),
    )
    mjcf_path = cached_mjcf(spec)
    joint_names, limits = _parse_mjcf_joints_and_motors(mjcf_path)
    root = ET.parse(mjcf_path).getroot()
    feet = []
    for f in raw["feet"]:
        foot = f["name"]
        chain = _mjcf_body_chain(root, raw["pelvis_body"], f"{foot}_sole_plate")
        derived = tuple(
            j.attrib["name"]
            for body in chain[1:]
            for j in body.findall("joint")
            if j.attrib.get("type", "hinge") in ("hinge", "slide")
        )
        feet.append(
            FootDescription(
                name=foot,
                body=chain[-2].attrib["name"],
                sole_site=f"{foot}_sole",
                sole_half_length_m=float(f["sole_half_length_m"]),
                sole_half_width_m=float(f["sole_half_width_m"]),
                force_sensor=f"{foot}_sole_force",
                torque_sensor=f"{foot}_sole_torque",
                leg_joints=tuple(f.get("leg_joints", derived)),
                knee_joint=f.get("knee_joint"),
            )
        )
    in_legs = {j for foot in feet for j in foot.leg_joints}
    upper_body = tuple(raw.get("upper_body_joints", [j for j in joint_names if j not in in_legs]))
    pose = _standing_pose(name, raw, mjcf_path, joint_names, tuple(feet))
    urdf_joints = read_urdf_joints(urdf_path)
    damping, friction = _simulated_joint_dynamics(mjcf_path)
    return RobotDescription(
        name=name,
        mjcf_path=mjcf_path,
        pelvis_body=raw["pelvis_body"],
        trunk_body=raw["trunk_body"],
        feet=tuple(feet),
        upper_body_joints=upper_body,
        default_pose_rad=pose,
        torque_limits_nm=limits,
        friction_coefficient=float(raw.get("friction_coefficient", 1.0)),
        joint_names=joint_names,
        joint_groups={k: tuple(v) for k, v in raw.get("joint_groups", {}).items()},
        toml_path=toml_path,
        urdf_path=urdf_path,
        joint_velocity_limits_radps={
            j: float(u.velocity)
            for j, u in urdf_joints.items()
            if j in joint_names and u.velocity is not None and u.velocity > 0.0
        },
        joint_damping_nms=damping,
        joint_frictionloss_nm=friction,
    )


_URDF_KEYS = {
    "package",
    "path",
    "armature_kgm2",
    "joint_damping_and_friction",
    "sole_plate_thickness_m",
}


def _vector3(value: Any) -> tuple[float, float, float]:
    x, y, z = (float(v) for v in value)
    return (x, y, z)


def _mjcf_body_chain(root: ET.Element, top: str, bottom: str) -> list[ET.Element]:
    """The MJCF bodies from ``top`` down to ``bottom``, both included."""

    def path(element: ET.Element) -> list[ET.Element] | None:
        if element.attrib.get("name") == bottom:
            return [element]
        for child in element.findall("body"):
            below = path(child)
            if below is not None:
                return [element, *below]
        return None

    start = next((b for b in root.iter("body") if b.attrib.get("name") == top), None)
    chain = None if start is None else path(start)
    if chain is None or len(chain) < 3:
        raise RobotDescriptionError(f"no body chain from {top!r} down to {bottom!r}")
    return chain


def _simulated_joint_dynamics(mjcf_path: Path) -> tuple[dict[str, float], dict[str, float]]:
    """Per joint, the damping and frictionloss the MJCF simulates (only the non-zero ones)."""
    damping: dict[str, float] = {}
    friction: dict[str, float] = {}
    for joint in ET.parse(mjcf_path).getroot().iter("joint"):
        name = joint.attrib.get("name", "")
        if float(joint.attrib.get("damping", "0")) > 0.0:
            damping[name] = float(joint.attrib["damping"])
        if float(joint.attrib.get("frictionloss", "0")) > 0.0:
            friction[name] = float(joint.attrib["frictionloss"])
    return damping, friction


def _standing_pose(
    name: str,
    raw: dict[str, Any],
    mjcf_path: Path,
    joint_names: tuple[str, ...],
    feet: tuple[FootDescription, ...],
) -> dict[str, float]:
    """``[default_pose_rad]`` as given, or the pose ``[standing]`` asks for, solved."""
    if ("default_pose_rad" in raw) == ("standing" in raw):
        raise RobotDescriptionError(
            f"{name}: give exactly one of [default_pose_rad] (every angle) and [standing] "
            "(knee_bend_rad, stance_width_m, pose_rad: computed)"
        )
    if "default_pose_rad" in raw:
        return {k: float(v) for k, v in raw["default_pose_rad"].items()}
    from .dynamics import pinocchio_model_from_mjcf
    from .standing import StandingLeg, solve_standing_pose

    standing = raw["standing"]
    knees = {f["name"]: f.get("knee_joint") for f in raw["feet"]}
    missing = [foot for foot, knee in knees.items() if knee is None]
    if missing:
        raise RobotDescriptionError(
            f'{name}: [standing] needs knee_joint = "..." on every foot (missing: {missing})'
        )
    legs = [StandingLeg(foot.sole_site, str(knees[foot.name]), foot.leg_joints) for foot in feet]
    return solve_standing_pose(
        pinocchio_model_from_mjcf(mjcf_path, name),
        joint_names,
        legs,
        knee_bend_rad=float(standing["knee_bend_rad"]),
        stance_width_m=float(standing["stance_width_m"]),
        pose_rad={k: float(v) for k, v in standing.get("pose_rad", {}).items()},
        robot=name,
    )


def _validate(d: RobotDescription) -> None:
    known = set(d.joint_names)
    named = list(d.upper_body_joints) + [j for f in d.feet for j in f.leg_joints]
    unknown = [j for j in named + list(d.default_pose_rad) if j not in known]
    if unknown:
        raise RobotDescriptionError(f"{d.name}: joints not in the MJCF: {sorted(set(unknown))}")
    if len(set(named)) != len(named) or set(named) != known:
        missing = sorted(known - set(named))
        raise RobotDescriptionError(
            f"{d.name}: leg joints and upper-body joints must partition the joints once each "
            f"(unassigned: {missing})"
        )
    stray_knees = [
        f.knee_joint
        for f in d.feet
        if f.knee_joint is not None and f.knee_joint not in f.leg_joints
    ]
    if stray_knees:
        raise RobotDescriptionError(
            f"{d.name}: knee_joint not in its foot's leg_joints: {stray_knees}"
        )
    no_motor = sorted(known - set(d.torque_limits_nm))
    if no_motor:
        raise RobotDescriptionError(f"{d.name}: joints without a <motor>: {no_motor}")
    if d.joint_groups:
        grouped = [j for group in d.joint_groups.values() for j in group]
        if len(set(grouped)) != len(grouped) or set(grouped) != known:
            raise RobotDescriptionError(
                f"{d.name}: [joint_groups] must list every joint exactly once "
                f"(missing: {sorted(known - set(grouped))}, "
                f"unknown: {sorted(set(grouped) - known)})"
            )
