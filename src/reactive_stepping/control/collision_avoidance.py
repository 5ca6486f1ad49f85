"""Foot-collision avoidance (paper Sec. III-D, Fig. 7).

An isosceles triangle in the ground plane has its apex at the swing foot's ground projection
``a``, its axis toward the support foot's centre ``c`` (unit u = (c − a)/|c − a|), height L_d and a
base of length 2 L_0 centred at a + L_d u. A target stepping point inside it would make the swing
foot cross the support leg; it is moved to the nearest point of the triangle's two equal sides,
so that the foot goes round the support foot. Points outside are returned unchanged.
"""

from __future__ import annotations

import numpy as np


def triangle_vertices(
    swing_xy: np.ndarray, support_xy: np.ndarray, height_m: float, half_base_m: float
) -> np.ndarray:
    """The triangle (3, 2): apex, then the two base corners."""
    apex = np.asarray(swing_xy, dtype=float)[:2]
    axis = np.asarray(support_xy, dtype=float)[:2] - apex
    norm = float(np.linalg.norm(axis))
    u = axis / norm if norm > 1e-9 else np.array([0.0, 1.0])
    n = np.array([-u[1], u[0]])
    base = apex + height_m * u
    return np.array([apex, base + half_base_m * n, base - half_base_m * n])


def cross2(a: np.ndarray, b: np.ndarray) -> float:
    """z component of the cross product of two ground-plane vectors."""
    return float(a[0] * b[1] - a[1] * b[0])


def _nearest_on_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = float(np.clip(np.dot(p - a, ab) / np.dot(ab, ab), 0.0, 1.0))
    return a + t * ab


def avoid_support_foot(
    target_xy: np.ndarray,
    swing_xy: np.ndarray,
    support_xy: np.ndarray,
    height_m: float,
    half_base_m: float,
    side: int = 0,
) -> tuple[np.ndarray, bool, int]:
    """(s'_des, moved, side): ``target_xy`` moved out of the triangle if it lies inside.

    The target goes to the nearest point of one of the triangle's two equal sides, never of its
    base: the base is only where the blocked region ends, and leaving through it would send the
    foot straight across the support foot, the very motion the rule is there to prevent.

    ``side`` picks the side: +1 the one to the left of the axis (apex toward support foot), −1
    the right, 0 the nearer one. Pass back the returned side on later ticks: a target near the
    axis would otherwise flip between the two sides from one tick to the next.
    """
    p = np.asarray(target_xy, dtype=float)[:2]
    tri = triangle_vertices(swing_xy, support_xy, height_m, half_base_m)
    edges = [(tri[0], tri[1]), (tri[1], tri[2]), (tri[2], tri[0])]
    crosses = [cross2(b - a, p - a) for a, b in edges]
    inside = all(c >= 0.0 for c in crosses) or all(c <= 0.0 for c in crosses)
    if not inside:
        return p.copy(), False, side
    sides = {+1: tri[1], -1: tri[2]}  # base corners: +n (left of the axis) and −n
    if side == 0:
        side = min(
            sides, key=lambda k: float(np.linalg.norm(_nearest_on_segment(p, tri[0], sides[k]) - p))
        )
    return _nearest_on_segment(p, tri[0], sides[side]), True, side


def keep_clear_of_support(
    target_xy: np.ndarray,
    support_xy: np.ndarray,
    support_rotation: np.ndarray,
    half_length_m: float,
    half_width_m: float,
    clearance_m: float,
) -> tuple[np.ndarray, bool]:
    """(target, moved): a swing-sole centre that would overlap the support sole is moved along
    the support sole's long axis until the two soles are ``clearance_m`` apart.

    The triangle rule keeps the path off the support leg; this keeps the landing spot off the
    support foot (same-size soles at the support foot's heading). The move keeps the side the
    target is on (ahead of or behind the support sole's centre).
    """
    axis_x = support_rotation[:2, 0] / max(float(np.linalg.norm(support_rotation[:2, 0])), 1e-9)
    axis_y = np.array([-axis_x[1], axis_x[0]])
    offset = np.asarray(target_xy, dtype=float)[:2] - np.asarray(support_xy, dtype=float)[:2]
    dx, dy = float(offset @ axis_x), float(offset @ axis_y)
    reach_x = 2.0 * half_length_m + clearance_m
    reach_y = 2.0 * half_width_m + clearance_m
    if abs(dx) >= reach_x or abs(dy) >= reach_y:
        return np.asarray(target_xy, dtype=float)[:2].copy(), False
    dx = reach_x if dx >= 0.0 else -reach_x
    return np.asarray(support_xy, dtype=float)[:2] + dx * axis_x + dy * axis_y, True
