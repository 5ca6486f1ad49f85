"""Joint position limits as bounds on θ̈: each joint approaches its stop no faster than it can
still brake, and stops a margin short of it.

With d⁺ = θ_max − m − θ and d⁻ = θ − θ_min − m (m = ``joint_limit_margin_rad``), the speed
toward each stop is asked to stay below

    v_max(d) = min(d / T_p, √(2 a_b d)),        a_b = β τ_max / M_jj,

reached within T_a:

    ((−v_max(d⁻)) − θ̇) / T_a  ≤  θ̈  ≤  (v_max(d⁺) − θ̇) / T_a.

Near the stop the first-order decay d / T_p governs (the joint settles at the margin,
T_p = ``joint_limit_time_constant_s``, T_a = ``joint_limit_response_s``). Far from it the
braking term governs: a joint moving at v needs the distance v² / (2 a_b) to stop with the
deceleration a_b, which a fraction β (``joint_limit_braking_fraction``) of its motor's torque
gives to its own inertia M_jj (the diagonal of the joint-space inertia; the rest of the torque is
left for gravity and coupling). Without it, d / T_p allows 20 rad/s a radian short of the stop,
which no motor can brake in time: the QP becomes infeasible near the stop, the limit is softened
and the joint hits the stop (an arm swung out at 17 rad/s after a 120 N push did). A joint already
past the margin (an impact) is pushed back at d / T_p. A knee's range ends at straight on the
side away from its bend, where its stop lies beyond (:func:`..context.knee_ranges`).

With a bias b (``TickContext.joint_acceleration_bias``: how far the realised accelerations have
lately run from the planned ones, control/acceleration_bias.py) the bounds hold θ̈ + b̂, what the
joint is expected to do, rather than the plan θ̈, with b̂ = clip(b, −a_b, a_b): the motor can
answer a gap no larger than the braking it is counted on for. An unclipped bias (a push on the
arm itself, an impact: hundreds of rad/s²) asked for accelerations no torque gives, the QP had no
solution, every joint limit was softened and the legs ran onto their stops.
"""

from __future__ import annotations

import numpy as np

from ...config import MomentumControllerConfig
from ..context import RobotConstants, TickContext
from ..problem import Bounds


def bounds(context: TickContext) -> Bounds:
    cfg, robot = context.config, context.robot
    theta, theta_dot = context.joint_positions_rad, context.joint_velocities_radps
    margin = context.joint_margins_rad
    to_upper = robot.joint_upper_rad - margin - theta
    to_lower = theta - robot.joint_lower_rad - margin
    joint_inertia = np.diagonal(context.dynamics.mass_matrix)[6:]
    braking = cfg.joint_limit_braking_fraction * robot.torque_limits_nm / joint_inertia
    up = _speed_limit(to_upper, braking, cfg.joint_limit_time_constant_s)
    down = _speed_limit(to_lower, braking, cfg.joint_limit_time_constant_s)
    response = cfg.joint_limit_response_s
    lower = (-down - theta_dot) / response
    upper = (up - theta_dot) / response
    bias = context.joint_acceleration_bias
    if bias is not None:
        expected = np.clip(bias, -braking, braking)
        lower = lower - expected
        upper = upper - expected
    return Bounds("joint_position", robot.joint_indices, lower, upper)


def joint_margins_rad(config: MomentumControllerConfig, robot: RobotConstants) -> np.ndarray:
    """m per joint (nv − 6,): ``joint_limit_margin_rad``, and
    ``upper_body_joint_limit_margin_rad`` for the upper-body joints (once per controller)."""
    margin = np.full(robot.joint_indices.size, config.joint_limit_margin_rad)
    margin[robot.upper_body_indices - 6] = config.upper_body_joint_limit_margin_rad
    return margin


def _speed_limit(distance: np.ndarray, braking: np.ndarray, time_constant_s: float) -> np.ndarray:
    """v_max(d) = min(d / T_p, √(2 a_b d)) for d ≥ 0, and d / T_p (negative: back) for d < 0."""
    decay = distance / time_constant_s
    return np.where(
        distance > 0.0, np.minimum(decay, np.sqrt(2.0 * braking * np.maximum(distance, 0.0))), decay
    )
