"""Swing-foot task (paper stage 2): J_sw v̇ + J̇_sw v = a_sw, with the PD

    a_sw = [K_p (p_d − p) + K_d (v_d − v);  K_p,R log(R_d Rᵀ) + K_d,R (ω_d − ω)]

(K_p in ω², K_d in ω of the robot's pendulum frequency; a_max in g and ω²: control/config.py)

(LOCAL_WORLD_ALIGNED: the sole origin's linear acceleration and the angular one, world axes).
Linear and angular parts are each clipped to a maximum norm a_max: a PD on a far target would
ask for hundreds of m/s², met only by flailing the rest of the body. While the PD asks the foot
to rise (a_z > 0), a_z and the horizontal part are clipped to a_max each. A norm clip alone
would scale a far target's small upward part down with the rest (a target 0.8 m ahead and
0.08 m up leaves ~10 m/s² upward of 100), and the swing foot would skim the ground, stubbing its
toe, instead of lifting. Going down, the norm clip stands: the foot travels while it descends
instead of touching down short.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ..context import TickContext
from ..problem import Objective, uniform


def clip_norm(vector: np.ndarray, limit: float) -> np.ndarray:
    """``vector`` scaled down to norm ``limit`` if longer (direction kept)."""
    norm = math.sqrt(float(vector @ vector))
    return vector if norm <= limit else vector * (limit / norm)


def clip_rise_first(vector: np.ndarray, limit: float) -> np.ndarray:
    """A linear acceleration (x, y, z) clipped to ``limit``, its upward part on its own: if
    z > 0, z ≤ limit and |(x, y)| ≤ limit apart (the rise is not scaled down by the horizontal
    distance still to go); otherwise :func:`clip_norm`."""
    x, y, z = (float(v) for v in vector)
    if z <= 0.0:
        return clip_norm(vector, limit)
    horizontal = math.hypot(x, y)
    scale = 1.0 if horizontal <= limit else limit / horizontal
    return np.array([x * scale, y * scale, min(z, limit)])


def rotation_error(desired: np.ndarray, current: np.ndarray) -> np.ndarray:
    """Rotation vector log(R_d Rᵀ), world axes: the rotation taking ``current`` to ``desired``."""
    return np.asarray(pin.log3(desired @ current.T))


def objective(context: TickContext) -> Objective | None:
    swing = context.inputs.swing
    if swing is None:
        return None
    cfg = context.config
    omega = context.robot.natural_frequency_radps
    omega2 = omega * omega
    kin = context.dynamics.feet[swing.foot]
    linear = cfg.swing_kp_omega2 * omega2 * (
        swing.position_in_world_m - kin.position_in_world_m
    ) + cfg.swing_kd_omega * omega * (swing.velocity_in_world[:3] - kin.velocity_in_world[:3])
    angular = cfg.swing_rotation_kp_omega2 * omega2 * rotation_error(
        swing.rotation_in_world, kin.rotation_in_world
    ) + cfg.swing_rotation_kd_omega * omega * (
        swing.velocity_in_world[3:] - kin.velocity_in_world[3:]
    )
    desired = np.concatenate(
        [
            clip_rise_first(linear, cfg.swing_max_acceleration_g * context.robot.gravity_mps2),
            clip_norm(angular, cfg.swing_max_angular_acceleration_omega2 * omega2),
        ]
    )
    return Objective(
        "swing_foot",
        kin.jacobian,
        desired - kin.bias_acceleration,
        uniform(6, cfg.swing_weight),
        context.variables.acceleration,
    )
