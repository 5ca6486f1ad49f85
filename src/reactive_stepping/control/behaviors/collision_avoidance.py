"""Foot-collision avoidance (paper Sec. III-D, Fig. 7).

An isosceles triangle in the ground plane has its apex at the swing foot's ground projection
``a``, its axis toward the support foot's centre ``c`` (unit u = (c − a)/|c − a|), height L_d and a
base of length 2 L_0 centred at a + L_d u. A target stepping point inside it would make the swing
foot cross the support leg; it is moved to the nearest point of the triangle's two equal sides,
so that the foot goes round the support foot. Points outside are returned unchanged.
"""

from __future__ import annotations

import math

import numpy as np

_Point = tuple[float, float]


def _triangle(
    swing_xy: np.ndarray, support_xy: np.ndarray, height_m: float, half_base_m: float
) -> tuple[_Point, _Point, _Point]:
    """:func:`triangle_vertices` as plain floats (the same arithmetic, element by element)."""
    ax, ay = float(swing_xy[0]), float(swing_xy[1])
    axis = np.array([float(support_xy[0]) - ax, float(support_xy[1]) - ay])
    norm = math.sqrt(axis.dot(axis))  # what np.linalg.norm computes (its dot, then sqrt)
    ex, ey = axis.tolist()
    ux, uy = (ex / norm, ey / norm) if norm > 1e-9 else (0.0, 1.0)
    nx, ny = -uy, ux
    bx, by = ax + height_m * ux, ay + height_m * uy
    return (
        (ax, ay),
        (bx + half_base_m * nx, by + half_base_m * ny),
        (bx - half_base_m * nx, by - half_base_m * ny),
    )


def triangle_vertices(
    swing_xy: np.ndarray, support_xy: np.ndarray, height_m: float, half_base_m: float
) -> np.ndarray:
    """The triangle (3, 2): apex, then the two base corners."""
    return np.array(_triangle(swing_xy, support_xy, height_m, half_base_m))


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
    # The inside test in plain floats (speed); a target inside is moved with the arrays below.
    px, py = float(target_xy[0]), float(target_xy[1])
    corners = _triangle(swing_xy, support_xy, height_m, half_base_m)
    (x0, y0), (x1, y1), (x2, y2) = corners
    # cross2(b − a, p − a) for the edges (0, 1), (1, 2), (2, 0)
    c0 = (x1 - x0) * (py - y0) - (y1 - y0) * (px - x0)
    c1 = (x2 - x1) * (py - y1) - (y2 - y1) * (px - x1)
    c2 = (x0 - x2) * (py - y2) - (y0 - y2) * (px - x2)
    inside = (c0 >= 0.0 and c1 >= 0.0 and c2 >= 0.0) or (c0 <= 0.0 and c1 <= 0.0 and c2 <= 0.0)
    p = np.array([px, py])
    if not inside:
        return p, False, side
    tri = np.array(corners)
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
    # Element-wise steps in plain floats (speed); the dot products stay NumPy's (BLAS).
    hx, hy = float(support_rotation[0, 0]), float(support_rotation[1, 0])
    heading = np.array([hx, hy])
    norm = max(math.sqrt(heading.dot(heading)), 1e-9)  # what np.linalg.norm computes
    ax, ay = hx / norm, hy / norm
    axis_x, axis_y = np.array([ax, ay]), np.array([-ay, ax])
    tx, ty = float(target_xy[0]), float(target_xy[1])
    offset = np.array([tx - float(support_xy[0]), ty - float(support_xy[1])])
    dx, dy = float(offset.dot(axis_x)), float(offset.dot(axis_y))
    reach_x = 2.0 * half_length_m + clearance_m
    reach_y = 2.0 * half_width_m + clearance_m
    if abs(dx) >= reach_x or abs(dy) >= reach_y:
        return np.array([tx, ty]), False
    dx = reach_x if dx >= 0.0 else -reach_x
    return np.asarray(support_xy, dtype=float)[:2] + dx * axis_x + dy * axis_y, True
