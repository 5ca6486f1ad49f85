"""Robot descriptions: what the controller must know about a humanoid, kept as data.

A robot is a directory entry ``robots/<name>.toml`` next to its MJCF model. The TOML names the
feet (body, sole frame, sole size, force/torque sensors), the upper-body joints, the default
standing pose and the pelvis and trunk bodies. Torque limits are read from the MJCF ``<motor>``
actuators (``ctrlrange``), so the simulated motors and the controller's limits have one source.

Adding a robot is adding a TOML and an MJCF file; no code changes.

Frames: each foot's *sole frame* is an MJCF ``<site>`` at the centre of the sole's bottom face,
x forward along the foot, z up out of the sole. Sole corners are given in that frame.
"""

from __future__ import annotations

import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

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
    """

    name: str
    body: str
    sole_site: str
    sole_half_length_m: float
    sole_half_width_m: float
    force_sensor: str
    torque_sensor: str
    leg_joints: tuple[str, ...]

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


@cache
def load_robot(name: str) -> RobotDescription:
    """Load a shipped robot description by name (see :func:`available_robots`)."""
    toml_path = ROBOTS_DIR / f"{name}.toml"
    if not toml_path.is_file():
        raise UnknownNameError("robot", name, available_robots())
    return load_robot_file(toml_path)


def load_robot_file(toml_path: Path) -> RobotDescription:
    """Load a robot description from a TOML file (its MJCF path is relative to the TOML)."""
    with open(toml_path, "rb") as fh:
        raw = tomllib.load(fh)
    try:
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
            )
            for f in raw["feet"]
        )
        description = RobotDescription(
            name=toml_path.stem,
            mjcf_path=mjcf_path,
            pelvis_body=raw["pelvis_body"],
            trunk_body=raw.get("trunk_body", "trunk"),
            feet=feet,
            upper_body_joints=tuple(raw["upper_body_joints"]),
            default_pose_rad={k: float(v) for k, v in raw["default_pose_rad"].items()},
            torque_limits_nm=limits,
            friction_coefficient=float(raw.get("friction_coefficient", 1.0)),
            joint_names=joint_names,
            joint_groups={k: tuple(v) for k, v in raw.get("joint_groups", {}).items()},
        )
    except KeyError as exc:
        raise RobotDescriptionError(f"{toml_path.name}: missing key {exc}") from exc
    _validate(description)
    return description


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
