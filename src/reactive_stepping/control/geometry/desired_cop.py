"""Desired-CoP indicators (paper Sec. IV-A, eq. 9-10, after Wu & Zordan 2010), z up.

The desired CoP is the CoP that the momentum rate ḣ = (−d_l l, −d_k k) would produce, i.e. the
CoP of stabilising the current momenta. With f_z ≈ m g and the CoM at r (ground at z = 0):

    p_d,x = r_x + (d_l r_z l_x + d_k k_y) / f_z
    p_d,y = r_y + (d_l r_z l_y − d_k k_x) / f_z

The gains are given in multiples of the robot's ω = √(g / z₀) (d_l = ĝ_l ω, d_k = ĝ_k ω;
:class:`~..config.IndicatorGains`): with d_k = 0 and d_l = ω at r_z = z₀ this is the
instantaneous capture point r + v / ω.

With an estimate of an external wrench w_e = [f; τ] (about the CoM) still acting, the CoP that
produces the same ḣ lies farther by its ground moment over the weight,
Δp = ((r_z f_x + τ_y), (r_z f_y − τ_x)) / f_z (:mod:`..external_wrench`; not in the paper).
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
    omega_radps: float,
    external_wrench: np.ndarray | None = None,
) -> np.ndarray:
    """Ground point (3,) of the desired CoP for ``gains`` = (d_l, d_k) / ω, ``omega_radps``
    the robot's ω; ``external_wrench`` (6,), if given, the disturbance still acting (module
    docstring)."""
    r = np.asarray(com_position_in_world_m, dtype=float)
    h = np.asarray(centroidal_momentum, dtype=float)
    fz = mass_kg * STANDARD_GRAVITY
    d_l, d_k = gains.linear_omega * omega_radps, gains.angular_omega * omega_radps
    cop = np.array(
        [
            r[0] + (d_l * r[2] * h[0] + d_k * h[4]) / fz,
            r[1] + (d_l * r[2] * h[1] - d_k * h[3]) / fz,
            0.0,
        ]
    )
    if external_wrench is not None:
        w = external_wrench
        cop[0] += (r[2] * w[0] + w[4]) / fz
        cop[1] += (r[2] * w[1] - w[3]) / fz
    return cop


def desired_cops(
    com_position_in_world_m: np.ndarray,
    centroidal_momentum: np.ndarray,
    mass_kg: float,
    gains: tuple[IndicatorGains, ...],
    omega_radps: float,
    external_wrench: np.ndarray | None = None,
) -> list[np.ndarray]:
    """:func:`desired_cop` for several gains."""
    return [
        desired_cop(
            com_position_in_world_m, centroidal_momentum, mass_kg, g, omega_radps, external_wrench
        )
        for g in gains
    ]
