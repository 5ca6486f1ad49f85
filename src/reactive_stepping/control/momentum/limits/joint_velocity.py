"""Joint velocity limits as bounds on θ̈: |θ̇ + θ̈ T_a| ≤ θ̇_max (T_a = ``joint_limit_response_s``);
no bound for joints without a velocity limit."""

from __future__ import annotations

import numpy as np

from ..context import TickContext
from ..problem import Bounds


def bounds(context: TickContext) -> Bounds | None:
    limit = context.robot.joint_velocity_limits_radps
    finite = np.isfinite(limit)
    if not finite.any():
        return None
    theta_dot = context.joint_velocities_radps[finite]
    response = context.config.joint_limit_response_s
    joints = context.variables.joint_acceleration
    return Bounds(
        "joint_velocity",
        np.arange(joints.start, joints.stop)[finite],
        (-limit[finite] - theta_dot) / response,
        (limit[finite] - theta_dot) / response,
    )
