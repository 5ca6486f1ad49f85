"""Desired-CoP indicators (paper Sec. IV-A, eq. 9-10, after Wu & Zordan 2010), z up.

The desired CoP is the CoP that the momentum rate ḣ = (−d_l l, −d_k k) would produce, i.e. the
CoP of stabilising the current momenta. With f_z ≈ m g and the CoM at r (ground at z = 0):

    p_d,x = r_x + (d_l r_z l_x + d_k k_y) / f_z
    p_d,y = r_y + (d_l r_z l_y − d_k k_x) / f_z

With d_k = 0 and d_l = ω = √(g / r_z) this is the instantaneous capture point r + v / ω.
"""

from __future__ import annotations

import numpy as np

from .config import IndicatorGains

STANDARD_GRAVITY = 9.81


def desired_cop(
    com_position_in_world_m: np.ndarray,
    centroidal_momentum: np.ndarray,
    mass_kg: float,
    gains: IndicatorGains,
) -> np.ndarray:
    """Ground point (3,) of the desired CoP for ``gains`` = (d_l, d_k)."""
    # Plain floats: six numbers in, two out (numpy's per-operation cost would dominate).
    rx, ry, rz = np.asarray(com_position_in_world_m, dtype=float)[:3].tolist()
    lx, ly, _, kx, ky, _ = np.asarray(centroidal_momentum, dtype=float)[:6].tolist()
    fz = mass_kg * STANDARD_GRAVITY
    px = rx + (gains.linear * rz * lx + gains.angular * ky) / fz
    py = ry + (gains.linear * rz * ly - gains.angular * kx) / fz
    return np.array([px, py, 0.0])


def desired_cops(
    com_position_in_world_m: np.ndarray,
    centroidal_momentum: np.ndarray,
    mass_kg: float,
    gains: tuple[IndicatorGains, ...],
) -> list[np.ndarray]:
    """:func:`desired_cop` for several gains at once (the state read once)."""
    rx, ry, rz = np.asarray(com_position_in_world_m, dtype=float)[:3].tolist()
    lx, ly, _, kx, ky, _ = np.asarray(centroidal_momentum, dtype=float)[:6].tolist()
    fz = mass_kg * STANDARD_GRAVITY
    return [
        np.array(
            [
                rx + (g.linear * rz * lx + g.angular * ky) / fz,
                ry + (g.linear * rz * ly - g.angular * kx) / fz,
                0.0,
            ]
        )
        for g in gains
    ]
