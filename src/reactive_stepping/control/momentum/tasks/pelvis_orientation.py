"""Pelvis orientation task: the pelvis level, heading with the feet.

    ω̇_pelvis = Rᵀ (K_p log(R_d Rᵀ) − K_d ω),     R_d = level, yaw = the feet's mean heading,

(K_p in ω², K_d in ω of the robot's pendulum frequency)

where ω̇_pelvis = v̇[3:6] is the free flyer's angular acceleration in the pelvis frame and
ω = R v[3:6] its angular velocity in the world. Not in the paper (whose k_d = 0 damps rotation
but restores no attitude); with the upper-body pose task it holds the trunk upright.
"""

from __future__ import annotations

import math

import numpy as np

from ..context import TickContext
from ..problem import Objective, uniform
from .swing_foot import rotation_error

#: ω̇_pelvis in x = [v̇; ρ]: the free flyer's angular acceleration.
_BASE_ANGULAR = slice(3, 6)


def level_heading_rotation(rotations: list[np.ndarray]) -> np.ndarray:
    """A level rotation (yaw only) whose heading is the mean of the given frames' x axes."""
    heading_x = sum(r[0, 0] for r in rotations)
    heading_y = sum(r[1, 0] for r in rotations)
    yaw = math.atan2(heading_y, heading_x)
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def objective(context: TickContext) -> Objective | None:
    cfg = context.config
    if cfg.pelvis_weight <= 0.0:
        return None
    dynamics = context.dynamics
    rotation = dynamics.base_rotation_in_world
    desired = level_heading_rotation([k.rotation_in_world for k in dynamics.feet.values()])
    omega_world = rotation @ dynamics.v[3:6]
    omega = context.robot.natural_frequency_radps
    target = rotation.T @ (
        cfg.pelvis_kp_omega2 * omega * omega * rotation_error(desired, rotation)
        - cfg.pelvis_kd_omega * omega * omega_world
    )
    return Objective(
        "pelvis_orientation", None, target, uniform(3, cfg.pelvis_weight), _BASE_ANGULAR
    )
