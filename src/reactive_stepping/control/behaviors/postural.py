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

import math
from collections.abc import Sequence

import numpy as np

from ...frozen import frozen_from_fields
from ...model.dynamics import STANDARD_GRAVITY, DynamicsSnapshot
from ...model.sizes import RobotSizes
from ..config import PosturalConfig
from ..geometry.support_polygon import SupportPolygon
from ..inputs import MomentumInputs, RespectedMomentum, SwingFootTarget
from ..momentum.tasks.pelvis_orientation import level_heading_rotation


def feet_midpoint_xy(
    dynamics: DynamicsSnapshot, feet: tuple[str, ...] | None = None
) -> tuple[float, float]:
    """(x, y) of the midpoint of the sole centres of ``feet`` (all feet by default)."""
    # Plain floats: the sum from the first foot on, then / n, is what np.mean computes (bit for
    # bit) at a small fraction of its cost.
    names = tuple(dynamics.feet) if feet is None else feet
    if not names:
        raise ValueError("feet_midpoint_xy needs at least one foot")
    x, y, _ = dynamics.feet[names[0]].position_in_world_m.tolist()
    for name in names[1:]:
        px, py, _ = dynamics.feet[name].position_in_world_m.tolist()
        x, y = x + px, y + py
    return x / len(names), y / len(names)


def feet_midpoint(dynamics: DynamicsSnapshot, feet: tuple[str, ...] | None = None) -> np.ndarray:
    """Midpoint of the sole centres of ``feet`` (all feet by default), on the ground (z = 0)."""
    return np.array([*feet_midpoint_xy(dynamics, feet), 0.0])


def reachable_com_height_m(
    dynamics: DynamicsSnapshot,
    support_feet: tuple[str, ...],
    leg_reach_m: dict[str, float],
    com_height_m: float,
    max_drop_m: float,
) -> float:
    """The CoM height to hold: ``com_height_m``, lowered until every supporting leg reaches
    its sole with the pelvis upright (both hips at one height H), by at most ``max_drop_m``.

    Leg f, its hip a horizontal distance d_f from its sole centre at height z_f and L_f its
    reach, allows H ≤ z_f + √(L_f² − d_f²). With H̄ the mean hip height now and r_z the CoM's,
    the target is min(z₀, r_z − H̄ + min_f (z_f + √(L_f² − d_f²))), not below z₀ − max_drop: the
    CoM kept where it is relative to the hips. After a long step the robot stands in a lunge,
    where the standing height can only be held with the pelvis (and the trunk) pitched.
    """
    if not support_feet or not leg_reach_m:
        return com_height_m
    allowed = math.inf
    hips = 0.0
    for foot in support_feet:
        kin = dynamics.feet[foot]
        hip, sole = kin.hip_position_in_world_m, kin.position_in_world_m
        dx, dy = float(hip[0] - sole[0]), float(hip[1] - sole[1])
        reach = leg_reach_m.get(foot, math.inf)
        allowed = min(
            allowed, float(sole[2]) + math.sqrt(max(reach * reach - dx * dx - dy * dy, 0.0))
        )
        hips += float(hip[2])
    height = float(dynamics.com_position_in_world_m[2]) - hips / len(support_feet) + allowed
    return max(min(com_height_m, height), com_height_m - max_drop_m)


def postural_inputs(
    dynamics: DynamicsSnapshot,
    support_feet: tuple[str, ...],
    com_height_m: float,
    upper_body_accelerations: np.ndarray,
    config: PosturalConfig,
    sizes: RobotSizes,
    stance_offsets: dict[tuple[str, str], np.ndarray] | None = None,
    support_polygon: SupportPolygon | None = None,
) -> MomentumInputs:
    """Inputs that hold the CoM above the middle of the supporting feet and damp both momenta.

    ``sizes`` are the robot's, the units of the settings (:class:`PosturalConfig`).
    ``stance_offsets[(foot, support)]`` is where ``foot`` stands relative to ``support`` in the
    standing pose, in the support sole's frame; an airborne foot is put down there.
    """
    l_rate_n, k_rate_n = postural_rates(
        dynamics, support_feet, com_height_m, config, sizes.natural_frequency_radps, support_polygon
    )
    airborne = [f for f in dynamics.feet if f not in support_feet]
    swing = None
    if airborne and support_feet:
        offset = (
            None if stance_offsets is None else stance_offsets.get((airborne[0], support_feet[0]))
        )
        reach_m = config.settle_reach_leg_lengths * sizes.leg_length_m
        swing = settle_foot(dynamics, airborne[0], support_feet[0], offset, reach_m)
    return postural_momentum_inputs(
        np.asarray(l_rate_n, dtype=float),
        np.asarray(k_rate_n, dtype=float),
        upper_body_accelerations,
        support_feet,
        swing,
    )


def postural_momentum_inputs(
    linear_rate_n: np.ndarray,
    angular_rate_nm: np.ndarray,
    upper_body_accelerations: np.ndarray,
    support_feet: tuple[str, ...],
    swing: SwingFootTarget | None = None,
) -> MomentumInputs:
    """The :class:`MomentumInputs` of postural balance: these rates, the linear momentum
    respected."""
    return frozen_from_fields(  # MomentumInputs(...) without its per-field __init__ (speed)
        MomentumInputs,
        {
            "linear_momentum_rate_n": linear_rate_n,
            "angular_momentum_rate_nm": angular_rate_nm,
            "upper_body_accelerations_radps2": upper_body_accelerations,
            "support_feet": support_feet,
            "swing": swing,
            "respected": RespectedMomentum.LINEAR,
        },
    )


def postural_rates(
    dynamics: DynamicsSnapshot,
    support_feet: tuple[str, ...],
    com_height_m: float,
    config: PosturalConfig,
    omega_radps: float,
    support_polygon: SupportPolygon | None,
) -> tuple[list[float], list[float]]:
    """(l̇_d, k̇_d) of :func:`postural_inputs`."""
    tx, ty = feet_midpoint_xy(dynamics, support_feet or None)
    mass = dynamics.mass_kg
    # Plain floats, element by element the arithmetic of the vector form (speed).
    com = dynamics.com_position_in_world_m.tolist()
    rx, ry, rz = com
    lx, ly, lz, kx, ky, kz = dynamics.centroidal_momentum.tolist()
    omega2 = omega_radps * omega_radps
    sx, sy, sz = (omega2 * s for s in config.com_stiffness_omega2)
    dx, dy, dz = (omega_radps * d for d in config.com_damping_omega)
    l_rate = [
        sx * mass * (tx - rx) - dx * lx,
        sy * mass * (ty - ry) - dy * ly,
        sz * mass * (com_height_m - rz) - dz * lz,
    ]
    if support_polygon is not None and config.clamp_to_support_polygon:
        l_rate[:2] = clamp_horizontal_rate(l_rate, com, mass, support_polygon).tolist()
    ax, ay, az = (omega_radps * a for a in config.angular_damping_omega)
    k_rate = [-ax * kx, -ay * ky, -az * kz]
    return l_rate, k_rate


def clamp_horizontal_rate(
    linear_rate_n: Sequence[float] | np.ndarray,
    com_m: Sequence[float] | np.ndarray,
    mass_kg: float,
    polygon: SupportPolygon,
) -> np.ndarray:
    """l̇_xy limited to what a CoP inside ``polygon`` gives without pitching the body.

    With k̇ = 0 the CoP is p = r_xy − r_z l̇_xy / f_z (f_z = l̇_z + m g). If that p lies outside the
    polygon it is moved back toward r_xy, along the line from r_xy, to where that line leaves the
    polygon, and l̇_xy = (r_xy − p) f_z / r_z: the rate keeps its direction and loses magnitude.
    (Moving p to the nearest boundary point instead turns the rate: in a front-to-back stance
    after a step the nearest point is a corner of the front sole, and braking toward it pushes
    the CoM sideways across the narrow polygon, which triggers a needless step.) With r_xy itself
    outside the polygon, p goes to the nearest boundary point. Asking for more, with the linear
    momentum respected, is paid for in pitch: the body leans into the braking and its angular
    momentum grows without bound.
    """
    fz = max(float(linear_rate_n[2]) + mass_kg * STANDARD_GRAVITY, 1e-6)
    # Plain floats, element by element the arithmetic of the vector form (speed).
    rx, ry, rz = float(com_m[0]), float(com_m[1]), float(com_m[2])
    height = max(rz, 1e-6)
    cop = (
        rx - height * float(linear_rate_n[0]) / fz,
        ry - height * float(linear_rate_n[1]) / fz,
    )
    cx, cy = polygon.clamp_along_ray((rx, ry), cop).tolist()
    return np.array([(rx - cx) * fz / height, (ry - cy) * fz / height])


def settle_foot(
    dynamics: DynamicsSnapshot,
    foot: str,
    support_foot: str,
    stance_offset_in_support: np.ndarray | None,
    reach_m: float,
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
