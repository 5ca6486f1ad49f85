"""Joint velocity limits as bounds on θ̈: |θ̇ + θ̈ T_a| ≤ θ̇_max (T_a = ``joint_limit_response_s``);
no bound for joints without a velocity limit."""

from __future__ import annotations

from ..context import TickContext
from ..problem import Bounds


def bounds(context: TickContext) -> Bounds | None:
    robot = context.robot
    finite = robot.velocity_limited
    if not finite.any():
        return None
    limit = robot.joint_velocity_limits_radps
    theta_dot = context.joint_velocities_radps[finite]
    response = context.config.joint_limit_response_s
    return Bounds(
        "joint_velocity",
        robot.joint_indices[finite],
        (-limit[finite] - theta_dot) / response,
        (limit[finite] - theta_dot) / response,
    )
