"""The plain robot state handed to the controller, and its conversion to Pinocchio's layout.

The controller sees only what a real robot has: joint positions and velocities, the floating
base's pose and twist (from state estimation), and per-foot force sensing. No simulator type
appears here.

Conventions (one place, tested): quaternions are stored (x, y, z, w) as Pinocchio does; the base
linear velocity is expressed in the world frame and the angular velocity in the base frame, as a
MuJoCo free joint reports them. :func:`to_pinocchio` converts to Pinocchio's free-flyer velocity,
whose linear and angular parts are both in the base (local) frame: ``v_lin_local = Rᵀ v_lin_world``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import InvalidInputError


@dataclass(frozen=True)
class FootSensing:
    """A foot's six-axis force/torque reading, ground on sole, expressed in the world frame.

    Attributes:
        force_in_world_n: ground reaction force on the sole (N), world axes.
        torque_at_sole_in_world_nm: moment of that reaction about the sole-frame origin (N·m).
    """

    force_in_world_n: np.ndarray
    torque_at_sole_in_world_nm: np.ndarray

    @property
    def normal_force_n(self) -> float:
        return float(self.force_in_world_n[2])


@dataclass(frozen=True)
class RobotState:
    """One measured state of the robot.

    Attributes:
        time_s: time of the measurement.
        base_position_in_world_m: pelvis (free-joint) origin, world frame.
        base_orientation_xyzw: pelvis orientation quaternion (x, y, z, w), base -> world.
        base_linear_velocity_in_world_mps: pelvis origin velocity, world frame.
        base_angular_velocity_in_base_radps: pelvis angular velocity, pelvis frame.
        joint_positions_rad: actuated joints, in ``RobotDescription.joint_names`` order.
        joint_velocities_radps: same order.
        feet: force sensing per foot, keyed by foot name.
    """

    time_s: float
    base_position_in_world_m: np.ndarray
    base_orientation_xyzw: np.ndarray
    base_linear_velocity_in_world_mps: np.ndarray
    base_angular_velocity_in_base_radps: np.ndarray
    joint_positions_rad: np.ndarray
    joint_velocities_radps: np.ndarray
    feet: dict[str, FootSensing]

    def is_finite(self) -> bool:
        arrays = (
            self.base_position_in_world_m,
            self.base_orientation_xyzw,
            self.base_linear_velocity_in_world_mps,
            self.base_angular_velocity_in_base_radps,
            self.joint_positions_rad,
            self.joint_velocities_radps,
        )
        if not math.isfinite(self.time_s):
            return False
        try:
            # One vectorised check (once per control tick) instead of one per array.
            return bool(np.isfinite(np.concatenate(arrays)).all())
        except ValueError:  # arrays that do not concatenate (not 1-D): check them one by one
            return all(bool(np.all(np.isfinite(a))) for a in arrays)


def quaternion_xyzw_to_rotation(quat_xyzw: np.ndarray) -> np.ndarray:
    """Rotation matrix of a (x, y, z, w) quaternion (normalised first)."""
    quat = np.asarray(quat_xyzw, dtype=float)
    # A 4-vector given to pin.Quaternion is read as its coefficients (x, y, z, w).
    return np.asarray(pin.Quaternion(quat / np.linalg.norm(quat)).toRotationMatrix())


def to_pinocchio(state: RobotState) -> tuple[np.ndarray, np.ndarray]:
    """Pinocchio ``(q, v)`` of a free-flyer model whose joints follow the MJCF order.

    ``q = [p_world, quat_xyzw, joints]``; ``v = [Rᵀ v_world, ω_base, joint velocities]``.
    """
    x, y, z, w = np.asarray(state.base_orientation_xyzw, dtype=float).tolist()
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if norm == 0.0:
        raise InvalidInputError(
            "base_orientation_xyzw must be a non-zero quaternion (x, y, z, w), got all zeros"
        )
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    # Rᵀ v for the unit quaternion (x, y, z, w), in plain floats (three numbers: numpy's
    # per-operation cost would dominate): Rᵀ v = v + 2 w (v × u) + 2 u × (u × v), u = (x, y, z).
    vx, vy, vz = np.asarray(state.base_linear_velocity_in_world_mps, dtype=float).tolist()
    cx, cy, cz = y * vz - z * vy, z * vx - x * vz, x * vy - y * vx  # u × v
    local = [
        vx - 2.0 * w * cx + 2.0 * (y * cz - z * cy),
        vy - 2.0 * w * cy + 2.0 * (z * cx - x * cz),
        vz - 2.0 * w * cz + 2.0 * (x * cy - y * cx),
    ]
    q = np.concatenate(
        [state.base_position_in_world_m, [x, y, z, w], state.joint_positions_rad], dtype=float
    )
    v = np.concatenate(
        [local, state.base_angular_velocity_in_base_radps, state.joint_velocities_radps],
        dtype=float,
    )
    return q, v


def checked_to_pinocchio(state: RobotState) -> tuple[np.ndarray, np.ndarray] | None:
    """:func:`to_pinocchio` of ``state`` if :meth:`RobotState.is_finite`, else None.

    The control tick's check and conversion: with float64 arrays (what a backend reads) both are
    one compiled pass, the same arithmetic as the two functions (plain float operations, in the
    same order), about 2 µs instead of 10.

    Raises:
        InvalidInputError: the base quaternion is all zeros.
    """
    if not math.isfinite(state.time_s):
        return None
    return to_pinocchio(state) if state.is_finite() else None
