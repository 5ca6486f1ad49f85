"""Joint position limits as bounds on θ̈: each joint approaches its stop no faster than a first-
order decay and stops a margin short of it.

With d⁺ = θ_max − m − θ and d⁻ = θ − θ_min − m (m = ``joint_limit_margin_rad``), the velocity is
asked to stay below d / T_p toward each stop, reached within T_a:

    ((−d⁻ / T_p) − θ̇) / T_a  ≤  θ̈  ≤  ((d⁺ / T_p) − θ̇) / T_a,

so a joint never closes more than the fraction T_a / T_p of its remaining distance per T_a and
settles at the margin (T_p = ``joint_limit_time_constant_s``, T_a = ``joint_limit_response_s``).
The simulator's stop is never reached in a feasible tick; a joint already past the margin (an
impact) is pushed back at the same rate.
"""

from __future__ import annotations

from ..context import TickContext
from ..problem import Bounds


def bounds(context: TickContext) -> Bounds:
    cfg, robot = context.config, context.robot
    theta, theta_dot = context.joint_positions_rad, context.joint_velocities_radps
    margin = cfg.joint_limit_margin_rad
    up = (robot.joint_upper_rad - margin - theta) / cfg.joint_limit_time_constant_s
    down = (theta - robot.joint_lower_rad - margin) / cfg.joint_limit_time_constant_s
    response = cfg.joint_limit_response_s
    return Bounds(
        "joint_position",
        robot.joint_indices,
        (-down - theta_dot) / response,
        (up - theta_dot) / response,
    )
