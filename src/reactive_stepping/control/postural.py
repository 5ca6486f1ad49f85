"""Postural balance inputs (paper eq. 1-2).

    l̇_d = Γ_lp m (r_Gd − r_G) + Γ_ld (l_d − l),     k̇_d = Γ_kd (k_d − k),

with l_d = k_d = 0 and r_Gd's ground projection midway between the feet on the ground, at the
standing CoM height. The linear momentum is respected: when ḣ_d is not admissible the body
leans (the angular part gives way), the behaviour of the paper's Fig. 1a.

A foot that is off the ground during postural balance (the back foot unloaded and lifted while
the body brakes on the front foot after a step) is not left to the weak posture term: it is
given a swing target below where it is (moved toward its standing-pose place beside the
support foot when it is out of reach), so that it settles back onto the ground.
"""

from __future__ import annotations

import numpy as np

from ..model.dynamics import DynamicsSnapshot
from .config import PosturalConfig
from .desired_cop import STANDARD_GRAVITY
from .inputs import MomentumInputs, RespectedMomentum, SwingFootTarget
from .joint_accelerations import level_heading_rotation
from .support_polygon import SupportPolygon

#: An airborne foot is put down where it is if within this distance of the support foot.
SETTLE_REACH_M = 0.45


def feet_midpoint(dynamics: DynamicsSnapshot, feet: tuple[str, ...] | None = None) -> np.ndarray:
    """Midpoint of the sole centres of ``feet`` (all feet by default), on the ground (z = 0)."""
    names = tuple(dynamics.feet) if feet is None else feet
    mid = np.mean([dynamics.feet[f].position_in_world_m for f in names], axis=0)
    return np.array([mid[0], mid[1], 0.0])


def postural_inputs(
    dynamics: DynamicsSnapshot,
    support_feet: tuple[str, ...],
    com_height_m: float,
    upper_body_accelerations: np.ndarray,
    config: PosturalConfig,
    stance_offsets: dict[tuple[str, str], np.ndarray] | None = None,
    support_polygon: SupportPolygon | None = None,
) -> MomentumInputs:
    """Inputs that hold the CoM above the middle of the supporting feet and damp both momenta.

    ``stance_offsets[(foot, support)]`` is where ``foot`` stands relative to ``support`` in the
    standing pose, in the support sole's frame; an airborne foot is put down there.
    """
    com_target = feet_midpoint(dynamics, support_feet or None)
    com_target[2] = com_height_m
    mass = dynamics.mass_kg
    l, k = dynamics.centroidal_momentum[:3], dynamics.centroidal_momentum[3:]
    l_rate = (
        np.asarray(config.com_stiffness) * mass * (com_target - dynamics.com_position_in_world_m)
        - np.asarray(config.com_damping) * l
    )
    if support_polygon is not None and config.clamp_to_support_polygon:
        l_rate[:2] = clamp_horizontal_rate(
            l_rate, dynamics.com_position_in_world_m, mass, support_polygon
        )
    k_rate = -np.asarray(config.angular_damping) * k
    airborne = [f for f in dynamics.feet if f not in support_feet]
    swing = None
    if airborne and support_feet:
        offset = (
            None if stance_offsets is None else stance_offsets.get((airborne[0], support_feet[0]))
        )
        swing = settle_foot(dynamics, airborne[0], support_feet[0], offset)
    return MomentumInputs(
        linear_momentum_rate_n=l_rate,
        angular_momentum_rate_nm=k_rate,
        upper_body_accelerations_radps2=upper_body_accelerations,
        support_feet=support_feet,
        swing=swing,
        respected=RespectedMomentum.LINEAR,
    )


def clamp_horizontal_rate(
    linear_rate_n: np.ndarray, com_m: np.ndarray, mass_kg: float, polygon: SupportPolygon
) -> np.ndarray:
    """l̇_xy limited to what a CoP inside ``polygon`` gives without pitching the body.

    With k̇ = 0 the CoP is p = r_xy − r_z l̇_xy / f_z (f_z = l̇_z + m g). If that p lies outside the
    polygon it is moved to the nearest boundary point and l̇_xy = (r_xy − p) f_z / r_z. Asking for
    more, with the linear momentum respected, is paid for in pitch: the body leans into the
    braking and its angular momentum grows without bound.
    """
    fz = max(float(linear_rate_n[2]) + mass_kg * STANDARD_GRAVITY, 1e-6)
    height = max(float(com_m[2]), 1e-6)
    cop = com_m[:2] - height * linear_rate_n[:2] / fz
    clamped = polygon.clamp(cop)
    return (com_m[:2] - clamped) * fz / height


def settle_foot(
    dynamics: DynamicsSnapshot,
    foot: str,
    support_foot: str,
    stance_offset_in_support: np.ndarray | None = None,
    reach_m: float = SETTLE_REACH_M,
) -> SwingFootTarget:
    """Swing target that puts ``foot`` down, level with the support foot's heading, at rest.

    Straight below where it is, if that is within ``reach_m`` of the support foot; otherwise
    moved toward its standing-pose place beside the support foot (``stance_offset_in_support``,
    or the support foot itself) until it is within reach. Putting it down where it is keeps the
    support polygon under the body; a foot left far behind cannot reach the ground and would
    hover there.
    """
    heading = level_heading_rotation([dynamics.feet[support_foot].rotation_in_world])
    support = dynamics.feet[support_foot].position_in_world_m
    position = dynamics.feet[foot].position_in_world_m.copy()
    home = support + (
        heading @ stance_offset_in_support if stance_offset_in_support is not None else 0.0
    )
    offset = position[:2] - support[:2]
    distance = float(np.linalg.norm(offset))
    if distance > reach_m:
        # Slide along the line to the home position until within reach of the support foot.
        home_offset = home[:2] - support[:2]
        for fraction in np.linspace(0.0, 1.0, 21):
            candidate = offset + fraction * (home_offset - offset)
            if float(np.linalg.norm(candidate)) <= reach_m:
                break
        position[:2] = support[:2] + candidate
    position[2] = 0.0
    return SwingFootTarget(
        foot=foot,
        position_in_world_m=position,
        rotation_in_world=heading,
        velocity_in_world=np.zeros(6),
    )
