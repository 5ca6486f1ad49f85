"""Desired-CoP indicators (paper Sec. IV-A, eq. 9-10, after Wu & Zordan 2010), z up.

The desired CoP is the CoP that the momentum rate ḣ = (−d_l l, −d_k k) would produce, i.e. the
CoP of stabilising the current momenta. With f_z ≈ m g and the CoM at r (ground at z = 0):

    p_d,x = r_x + (d_l r_z l_x + d_k k_y) / f_z
    p_d,y = r_y + (d_l r_z l_y − d_k k_x) / f_z

With d_k = 0 and d_l = ω = √(g / r_z) this is the instantaneous capture point r + v / ω.
"""

from __future__ import annotations

import numpy as np

from ...model.dynamics import STANDARD_GRAVITY
from ..config import IndicatorGains


def desired_cop(
    com_position_in_world_m: np.ndarray,
    centroidal_momentum: np.ndarray,
    mass_kg: float,
    gains: IndicatorGains,
) -> np.ndarray:
    """Ground point (3,) of the desired CoP for ``gains`` = (d_l, d_k)."""
    r = np.asarray(com_position_in_world_m, dtype=float)
    h = np.asarray(centroidal_momentum, dtype=float)
    fz = mass_kg * STANDARD_GRAVITY
    return np.array(
        [
            r[0] + (gains.linear * r[2] * h[0] + gains.angular * h[4]) / fz,
            r[1] + (gains.linear * r[2] * h[1] - gains.angular * h[3]) / fz,
            0.0,
        ]
    )


def desired_cops(
    com_position_in_world_m: np.ndarray,
    centroidal_momentum: np.ndarray,
    mass_kg: float,
    gains: tuple[IndicatorGains, ...],
) -> list[np.ndarray]:
    """:func:`desired_cop` for several gains."""
    return [desired_cop(com_position_in_world_m, centroidal_momentum, mass_kg, g) for g in gains]
