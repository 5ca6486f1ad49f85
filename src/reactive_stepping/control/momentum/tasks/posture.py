"""Posture task (weak): θ̈ = K_p (θ₀ − θ) − K_d θ̇ for every joint, toward the standing pose.

It removes the null space the other tasks leave (mostly the legs' redundancy) and brings the
legs back to their standing bend after a step. K_p and K_d are in ω² and ω (control/config.py).
"""

from __future__ import annotations

from ..context import TickContext
from ..problem import Objective, uniform


def objective(context: TickContext) -> Objective | None:
    cfg = context.config
    if cfg.posture_weight <= 0.0:
        return None
    n_j = context.variables.nv - 6
    robot = context.robot
    omega = robot.natural_frequency_radps
    target = (
        cfg.posture_kp_omega2
        * omega
        * omega
        * (robot.default_joint_positions_rad - context.joint_positions_rad)
        - cfg.posture_kd_omega * omega * context.joint_velocities_radps
    )
    return Objective(
        "posture",
        None,  # θ̈ itself
        target,
        uniform(n_j, cfg.posture_weight),
        context.variables.joint_acceleration,
    )
